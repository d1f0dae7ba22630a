// Benchmark of replicas (issue 20): throughput and round-trip p50/p99 with 1,
// 2 and 4 `stamo serve` replicas (one worker each) and C client participants
// (one thread each, PlanClient), on loopback. The total of plans computed is
// read from the services' own counters (their ServiceStatus) and must equal
// the requests sent (no duplicated work). Usage:
//   replica_bench [--models DIR] [--model NAME] [--replicas 1,2,4] [--clients 8]
//                 [--requests 50] [--domain 92]
// Default: DIR = models/reach of the source tree, NAME = reach, images
// examples/data/NAME_start.png and NAME_goal.png (PNG-encoded as a client sends
// them), default PlanOptions. One line per configuration on stdout.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../unit/service/test_dds_env.h"
#include "stamo/service/plan_client.h"
#include "stamo/service/service_status.h"

namespace {
using namespace stamo::service;
using Clock = std::chrono::steady_clock;

ImageData shipped_png(const std::string& name, const char* which) {
  const std::filesystem::path file =
      std::filesystem::path(STAMO_SOURCE_DIR) / "examples" / "data" / (name + "_" + which + ".png");
  const cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::invalid_argument("cannot read image '" + file.string() + "'");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return ImageData::png(rgb);
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

pid_t spawn(std::vector<std::string> argv) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  return pid;
}

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, ',');) v.push_back(std::stoi(x));
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  std::string models = std::string(STAMO_SOURCE_DIR) + "/models/reach", model = "reach";
  std::vector<int> replica_counts = {1, 2, 4};
  int clients = 8, requests = 50, domain = 92;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help") {
      std::printf("replica_bench [--models DIR] [--model NAME] [--replicas 1,2,4] [--clients 8] [--requests 50] "
                  "[--domain 92]\n");
      return 0;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "replica_bench: %s needs a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--models") models = v;
    else if (a == "--model") model = v;
    else if (a == "--replicas") replica_counts = parse_list(v);
    else if (a == "--clients") clients = std::stoi(v);
    else if (a == "--requests") requests = std::stoi(v);
    else if (a == "--domain") domain = std::stoi(v);
    else {
      std::fprintf(stderr, "replica_bench: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  stamo::service::testing::use_loopback_dds();
  PlanRequestData q;
  q.model = model;
  q.start = shipped_png(model, "start");
  q.goal = shipped_png(model, "goal");
  int failures = 0;
  for (size_t cfg = 0; cfg < replica_counts.size(); ++cfg) {
    const int n = replica_counts[cfg];
    const int dom = domain + static_cast<int>(cfg);
    std::vector<pid_t> pids;
    for (int r = 0; r < n; ++r) {
      pids.push_back(spawn({STAMO_CLI, "serve", "--models", models, "--domain", std::to_string(dom), "--workers", "1",
                            "--quiet"}));
    }
    for (int t = 0; t < 40 && discover_services(dom, std::chrono::milliseconds(500)).size() < static_cast<size_t>(n); ++t) {
    }
    std::vector<std::unique_ptr<PlanClient>> cl;
    for (int c = 0; c < clients; ++c) {
      ClientOptions co;
      co.domain = dom;
      co.timeout = std::chrono::milliseconds(30000);
      cl.push_back(std::make_unique<PlanClient>(co));
    }
    for (auto& c : cl) c->wait_for_service(std::chrono::milliseconds(10000));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // every replica's status in every client
    constexpr int kWarmup = 2;
    std::vector<std::vector<double>> ms(clients);
    std::vector<int> bad(clients, 0);
    auto run = [&](int reqs, bool record) {
      std::vector<std::thread> th;
      for (int c = 0; c < clients; ++c) {
        th.emplace_back([&, c] {
          for (int i = 0; i < reqs; ++i) {
            const PlanReplyData r = cl[c]->plan(q);
            if (r.status != ReplyStatus::kOk) ++bad[c];
            if (record) ms[c].push_back(r.round_trip_ms);
          }
        });
      }
      for (auto& t : th) t.join();
    };
    run(kWarmup, false);
    const auto t0 = Clock::now();
    run(requests, true);
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    std::vector<double> all;
    int failed = 0;
    for (int c = 0; c < clients; ++c) {
      all.insert(all.end(), ms[c].begin(), ms[c].end());
      failed += bad[c];
    }
    cl.clear();
    std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the last load published (5 Hz)
    const auto services = discover_services(dom, std::chrono::milliseconds(1500));
    uint64_t planned = 0;
    std::string per;
    for (const auto& s : services) {
      planned += s.planned;
      per += (per.empty() ? "" : "+") + std::to_string(s.planned);
    }
    const int sent = clients * (requests + kWarmup);
    std::printf("replicas %d (1 worker each), clients %d, requests %d: %.1f plans/s, round trip p50 %.2f ms p99 %.2f ms, "
                "failed %d, plans computed %llu (%s) for %d requests%s\n",
                n, clients, clients * requests, clients * requests / secs, percentile(all, 0.5), percentile(all, 0.99),
                failed, static_cast<unsigned long long>(planned), per.c_str(), sent,
                planned == static_cast<uint64_t>(sent) ? "" : "  <- MISMATCH");
    std::fflush(stdout);
    if (failed || planned != static_cast<uint64_t>(sent) || services.size() != static_cast<size_t>(n)) ++failures;
    for (pid_t p : pids) kill(p, SIGTERM);
    for (pid_t p : pids) waitpid(p, nullptr, 0);
  }
  return failures ? 1 : 0;
}
