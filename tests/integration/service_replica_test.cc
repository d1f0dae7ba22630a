// Replicas of the planning service in one domain (docs/service.md, Replicas):
// separate server and client processes on loopback, one domain per test.
// Each request is planned once, by a replica that serves its model; a replica
// killed mid-run loses nothing.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../unit/service/test_dds_env.h"
#include "stamo/service/service_status.h"
#include "test_process.h"

namespace {
namespace fs = std::filesystem;
using namespace std::chrono_literals;
using stamo::testing::TestProcess;
using Json = nlohmann::json;

fs::path out_dir() {
  fs::path d = fs::path(STAMO_BINARY_DIR) / "test-output" / "service_replica";
  fs::create_directories(d);
  return d;
}

/// A replica `id` serving `models` (test backends with a 2 ms plan), 2 workers.
struct Replica {
  std::string id;
  std::set<std::string> models;
  fs::path stats;
  std::unique_ptr<TestProcess> proc;
};

Replica start_replica(int domain, const std::string& id, const std::set<std::string>& models, int delay_ms = 2) {
  Replica r{id, models, out_dir() / (std::to_string(domain) + "-" + id + ".stats.json"), nullptr};
  fs::remove(r.stats);
  std::vector<std::string> argv = {STAMO_TEST_SERVER, "--domain", std::to_string(domain), "--service-id", id,
                                   "--workers", "2", "--quiet", "--stats", r.stats.string()};
  for (const auto& m : models) {
    argv.push_back("--test-backend");
    argv.push_back(m + ":" + std::to_string(delay_ms));
  }
  r.proc = std::make_unique<TestProcess>(argv, out_dir() / (std::to_string(domain) + "-" + id + ".log"));
  return r;
}

/// Waits until `n` services are announced on `domain` (a server process
/// loads ~300 shared libraries: seconds on a loaded machine).
bool wait_for_replicas(int domain, size_t n) {
  for (int i = 0; i < 40; ++i) {
    if (stamo::service::discover_services(domain, 700ms).size() >= n) return true;
  }
  return false;
}

std::unique_ptr<TestProcess> start_client(int domain, int requests, const std::string& models, const std::string& name) {
  return std::make_unique<TestProcess>(
      std::vector<std::string>{STAMO_TEST_CLIENT, "--domain", std::to_string(domain), "--requests",
                               std::to_string(requests), "--models", models, "--timeout-ms", "20000"},
      out_dir() / (std::to_string(domain) + "-" + name + ".log"));
}

Json last_json_line(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '{') last = line;
  }
  return last.empty() ? Json() : Json::parse(last);
}

/// Stops a replica (SIGTERM: drain) and returns its counters.
Json stop_and_read_stats(Replica& r) {
  r.proc->signal(SIGTERM);
  EXPECT_EQ(r.proc->wait(20s), 0) << r.proc->log();
  std::ifstream f(r.stats);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str().empty() ? Json() : Json::parse(ss.str());
}

/// Checks one client's summary: all ok, and each reply from a replica that serves its model.
void expect_all_served_by_their_models(const Json& j, int requests, const std::map<std::string, Replica*>& by_id,
                                       const std::string& what) {
  ASSERT_TRUE(j.is_object()) << what;
  EXPECT_EQ(j["ok"].get<int>(), requests) << what << ": " << j.dump();
  EXPECT_EQ(j["failed"].get<int>(), 0) << what;
  EXPECT_EQ(j["wrong_header"].get<int>(), 0) << what;
  EXPECT_EQ(j["foreign"].get<int>(), 0) << what;
  int total = 0;
  for (const auto& [key, n] : j["by"].items()) {
    const auto colon = key.rfind(':');
    const std::string svc = key.substr(0, colon), model = key.substr(colon + 1);
    auto it = by_id.find(svc);
    ASSERT_NE(it, by_id.end()) << what << ": reply from unknown service '" << svc << "'";
    EXPECT_TRUE(it->second->models.count(model)) << what << ": " << svc << " answered a request for " << model
                                                 << ", which it does not serve";
    total += n.get<int>();
  }
  EXPECT_EQ(total, requests) << what;
}

class ServiceReplicaTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { stamo::service::testing::use_loopback_dds(); }
};

// Issue 20: replica A serves every model, B only "wall"; requests for A's model
// used to fail with "unknown model" when B answered first.
TEST_F(ServiceReplicaTest, RequestsForAModelOnlyOneReplicaServesNeverFailWithUnknownModel) {
  constexpr int kDomain = 160;
  Replica a = start_replica(kDomain, "A", {"reach", "wall"});
  Replica b = start_replica(kDomain, "B", {"wall"});
  ASSERT_TRUE(wait_for_replicas(kDomain, 2)) << a.proc->log() << b.proc->log();
  std::map<std::string, Replica*> ids{{"A", &a}, {"B", &b}};
  auto reach = start_client(kDomain, 30, "reach", "reach-client");
  auto mixed = start_client(kDomain, 30, "reach,wall", "mixed-client");
  ASSERT_EQ(reach->wait(60s), 0) << reach->output() << reach->log();
  ASSERT_EQ(mixed->wait(60s), 0) << mixed->output() << mixed->log();
  expect_all_served_by_their_models(last_json_line(reach->output()), 30, ids, "reach client");
  expect_all_served_by_their_models(last_json_line(mixed->output()), 30, ids, "mixed client");
  const Json sa = stop_and_read_stats(a), sb = stop_and_read_stats(b);
  EXPECT_EQ(sa["invalid"].get<int>() + sb["invalid"].get<int>(), 0);
  EXPECT_EQ(sa["planned"].get<int>() + sb["planned"].get<int>(), 60) << sa.dump() << sb.dump();
}

// 3 replicas with overlapping model sets, 8 clients x 100 requests of mixed
// models: each answered once, by a replica serving its model, planned once.
TEST_F(ServiceReplicaTest, EightClientsThreeReplicasEachRequestPlannedOnceByAReplicaServingIt) {
  constexpr int kDomain = 161;
  constexpr int kClients = 8, kRequests = 100;
  Replica a = start_replica(kDomain, "A", {"m1", "m2"});
  Replica b = start_replica(kDomain, "B", {"m2", "m3"});
  Replica c = start_replica(kDomain, "C", {"m3", "m1"});
  ASSERT_TRUE(wait_for_replicas(kDomain, 3));
  std::map<std::string, Replica*> ids{{"A", &a}, {"B", &b}, {"C", &c}};
  std::vector<std::unique_ptr<TestProcess>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(start_client(kDomain, kRequests, "m1,m2,m3", "client" + std::to_string(i)));
  }
  for (int i = 0; i < kClients; ++i) {
    ASSERT_EQ(clients[i]->wait(90s), 0) << clients[i]->output() << clients[i]->log();
    const Json j = last_json_line(clients[i]->output());
    expect_all_served_by_their_models(j, kRequests, ids, "client " + std::to_string(i));
  }
  int planned = 0, received = 0, not_served = 0;
  std::vector<int> per;
  for (Replica* r : {&a, &b, &c}) {
    const Json s = stop_and_read_stats(*r);
    ASSERT_TRUE(s.is_object()) << r->id;
    planned += s["planned"].get<int>();
    received += s["received"].get<int>();
    not_served += s["not_served"].get<int>();
    per.push_back(s["planned"].get<int>());
  }
  EXPECT_EQ(planned, kClients * kRequests) << "a request was planned twice or not at all";
  EXPECT_EQ(received, kClients * kRequests);
  EXPECT_EQ(not_served, 0);
  for (size_t i = 0; i < per.size(); ++i) EXPECT_GT(per[i], 0) << "replica " << i << " got no work";
}

// A replica SIGKILLed while clients are running: its unanswered requests are
// re-sent to another replica (its status is lost after the 1 s lease), and
// every request is answered once.
TEST_F(ServiceReplicaTest, ReplicaKilledMidRunLosesNoRequest) {
  constexpr int kDomain = 162;
  constexpr int kClients = 4, kRequests = 100;
  Replica a = start_replica(kDomain, "A", {"m1", "m2"}, 5);
  // B plans slowly (60 ms a request), so that a request is almost always in flight there when it
  // is killed (with 5 ms, a clean-clone CI run killed it between two of its requests).
  Replica b = start_replica(kDomain, "B", {"m1", "m2"}, 60);
  Replica c = start_replica(kDomain, "C", {"m1", "m2"}, 5);
  ASSERT_TRUE(wait_for_replicas(kDomain, 3));
  std::map<std::string, Replica*> ids{{"A", &a}, {"B", &b}, {"C", &c}};
  std::vector<std::unique_ptr<TestProcess>> clients;
  for (int i = 0; i < kClients; ++i) {
    clients.push_back(start_client(kDomain, kRequests, "m1,m2", "kill-client" + std::to_string(i)));
  }
  // Kill B once it is busy (its published load: at least 20 planned).
  bool busy = false;
  for (int i = 0; i < 200 && !busy; ++i) {
    for (const auto& s : stamo::service::discover_services(kDomain, 100ms)) {
      if (s.service_id == "B" && s.planned >= 20) busy = true;
    }
  }
  ASSERT_TRUE(busy) << "replica B got no work";
  b.proc->signal(SIGKILL);
  EXPECT_EQ(b.proc->wait(5s), -SIGKILL);
  uint64_t failovers = 0;
  for (int i = 0; i < kClients; ++i) {
    ASSERT_EQ(clients[i]->wait(90s), 0) << clients[i]->output() << clients[i]->log();
    const Json j = last_json_line(clients[i]->output());
    expect_all_served_by_their_models(j, kRequests, ids, "client " + std::to_string(i));
    failovers += j["failovers"].get<uint64_t>();
  }
  EXPECT_GT(failovers, 0u) << "no request was in flight at the killed replica: the test did not test failover";
  const Json sa = stop_and_read_stats(a), sc = stop_and_read_stats(c);
  EXPECT_LE(sa["planned"].get<int>() + sc["planned"].get<int>(), kClients * kRequests);
  EXPECT_EQ(sa["not_served"].get<int>() + sc["not_served"].get<int>(), 0);
}

}  // namespace
