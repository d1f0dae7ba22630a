// The planning service across processes on loopback DDS: a server process
// (the service_test_server, or `stamo serve` for real bundles), client
// processes and clients in this process. Each test uses its own domain id.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "stamo/service/plan_client.h"
#include "stamo/service/service_status.h"

#include "../unit/service/test_dds_env.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

using stamo::service::testing::loopback_config;  // tests/unit/service/test_dds_env.h

fs::path out_dir() {
  fs::path d = fs::path(STAMO_BINARY_DIR) / "test-output" / "service";
  fs::create_directories(d);
  return d;
}

/// A child process (fork + execv) with stdout/stderr to files; killed on destruction.
class Process {
 public:
  Process(std::vector<std::string> argv, const std::string& log_name) : log_(out_dir() / log_name) {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int out = open((log_.string() + ".out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(out, 1);
      dup2(fd, 2);
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  /// Exit code, or -signal, or -1000 on timeout.
  int wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      }
      std::this_thread::sleep_for(5ms);
    }
    return -1000;
  }
  std::string output() const {
    std::ifstream f(log_.string() + ".out");
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  std::string log() const {
    std::ifstream f(log_);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }

 private:
  fs::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

std::unique_ptr<Process> start_server(int domain, std::vector<std::string> extra, const std::string& name) {
  std::vector<std::string> argv = {STAMO_TEST_SERVER, "--domain", std::to_string(domain)};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Process>(argv, name + ".log");
}

cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}

PlanRequestData request(int shift = 0, const std::string& model = "test") {
  PlanRequestData q;
  q.model = model;
  q.start = ImageData::png(gradient(shift));
  q.goal = ImageData::png(gradient(shift + 11));
  return q;
}

std::unique_ptr<PlanClient> client(int domain, std::chrono::milliseconds timeout = 10s) {
  ClientOptions co;
  co.domain = domain;
  co.timeout = timeout;
  return std::make_unique<PlanClient>(co);
}

class ServiceProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setenv("CYCLONEDDS_URI", loopback_config().c_str(), 1); }
};

TEST_F(ServiceProcessTest, PlanOverDdsEqualsInProcessPlanBitForBit) {
  constexpr int kDomain = 71;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "equal");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s)) << server->log();
  auto local = make_test_backend();
  for (int shift = 0; shift < 5; ++shift) {
    const PlanReplyData r = c->plan(request(shift));
    ASSERT_EQ(r.status, ReplyStatus::kOk) << r.message;
    PlanInput in;
    in.start_image = gradient(shift);
    in.goal_image = gradient(shift + 11);
    const PlanResult want = local->plan(in);
    ASSERT_EQ(r.result.actions.rows(), want.actions.rows());
    EXPECT_TRUE((r.result.actions.array() == want.actions.array()).all()) << shift;
    ASSERT_EQ(r.result.waypoints.size(), want.waypoints.size());
    for (size_t i = 0; i < want.waypoints.size(); ++i) {
      EXPECT_TRUE((r.result.waypoints[i].matrix().array() == want.waypoints[i].matrix().array()).all());
    }
    EXPECT_EQ(r.result.confidence, want.confidence);
  }
  c.reset();
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0) << server->log();
}

TEST_F(ServiceProcessTest, EightConcurrentClientProcessesTimes200AreEachAnsweredOnceWithTheirOwnHeader) {
  constexpr int kDomain = 72;
  const fs::path stats = out_dir() / "concurrent_stats.json";
  fs::remove(stats);
  auto server = start_server(kDomain, {"--test-backend", "test", "--workers", "2", "--quiet", "--stats", stats.string()},
                             "concurrent");
  std::vector<std::unique_ptr<Process>> clients;
  for (int i = 0; i < 8; ++i) {
    clients.push_back(std::make_unique<Process>(
        std::vector<std::string>{STAMO_TEST_CLIENT, "--domain", std::to_string(kDomain), "--requests", "200"},
        "concurrent_client" + std::to_string(i) + ".log"));
  }
  for (auto& p : clients) {
    EXPECT_EQ(p->wait(240s), 0) << p->output() << p->log();
    EXPECT_NE(p->output().find("\"ok\":200,\"wrong_header\":0,\"mismatch\":0,\"failed\":0"), std::string::npos)
        << p->output();
  }
  server->signal(SIGINT);
  ASSERT_EQ(server->wait(10s), 0) << server->log();
  std::ifstream f(stats);
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  // Exactly 1600 distinct requests planned, all OK (re-sent duplicates are not planned again).
  EXPECT_NE(s.find("\"received\":1600,"), std::string::npos) << s;
  EXPECT_NE(s.find("\"ok\":1600,"), std::string::npos) << s;
}

TEST_F(ServiceProcessTest, MalformedRequestsGetErrorRepliesAndTheServiceKeepsServing) {
  constexpr int kDomain = 73;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "malformed");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  PlanRequestData bad = request();
  bad.goal = ImageData::encoded(std::vector<uint8_t>(1000, 0xAB));
  EXPECT_EQ(c->plan(bad).status, ReplyStatus::kInvalidRequest);
  EXPECT_EQ(c->plan(request(0, "missing")).status, ReplyStatus::kInvalidRequest);
  PlanRequestData nan;
  nan.model = "test";
  nan.start_latent = LatentState(2, 8);
  nan.goal_latent = LatentState(2, 8);
  nan.start_latent.matrix()(1, 7) = std::numeric_limits<float>::quiet_NaN();
  const PlanReplyData r = c->plan(nan);
  EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(r.message.find("start latent contains NaN"), std::string::npos) << r.message;
  PlanRequestData big = request();
  big.start = ImageData::encoded(std::vector<uint8_t>(17u << 20, 1));
  EXPECT_EQ(c->plan(big).status, ReplyStatus::kInvalidRequest);
  EXPECT_EQ(c->plan(request(3)).status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
  EXPECT_NE(server->log().find("status=invalid_request"), std::string::npos);
}

TEST_F(ServiceProcessTest, AClientKilledMidRequestDoesNotDisturbTheOthers) {
  constexpr int kDomain = 74;
  auto server = start_server(kDomain, {"--test-backend", "test", "--test-backend", "slow:300", "--workers", "2"},
                             "killed");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  Process victim({STAMO_TEST_CLIENT, "--domain", std::to_string(kDomain), "--requests", "5", "--model", "slow"},
                 "killed_victim.log");
  std::this_thread::sleep_for(700ms);  // the victim is matched and waiting on its first slow plan
  victim.signal(SIGKILL);
  EXPECT_EQ(victim.wait(5s), -SIGKILL);
  auto other = client(kDomain);
  ASSERT_TRUE(other->wait_for_service(10s));
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(c->plan(request(i)).status, ReplyStatus::kOk) << i;
    ASSERT_EQ(other->plan(request(i + 1)).status, ReplyStatus::kOk) << i;
  }
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, ClientsRecoverAfterAServiceRestart) {
  constexpr int kDomain = 75;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "restart1");
  auto c = client(kDomain, 15s);
  ASSERT_TRUE(c->wait_for_service(10s));
  ASSERT_EQ(c->plan(request(1)).status, ReplyStatus::kOk);
  server->signal(SIGKILL);
  server->wait(5s);
  // A request made while no service runs is answered once the new one is up.
  auto pending = std::async(std::launch::async, [&] { return c->plan(request(2)); });
  std::this_thread::sleep_for(300ms);
  server = start_server(kDomain, {"--test-backend", "test"}, "restart2");
  const PlanReplyData r = pending.get();
  EXPECT_EQ(r.status, ReplyStatus::kOk) << r.message;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(c->plan(request(i)).status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, SigtermDrainsInFlightRequestsRepliesAndExitsZero) {
  constexpr int kDomain = 76;
  // 1.5 s plans and SIGTERM after 0.6 s: the requests are in flight when the signal comes, even on a
  // loaded machine where delivery takes a few hundred ms (0.4 s / 0.15 s flaked at load 3 on 2 cores).
  auto server = start_server(kDomain, {"--test-backend", "slow:1500", "--workers", "2"}, "drain");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  std::vector<std::future<PlanReplyData>> fs;
  for (int i = 0; i < 2; ++i) fs.push_back(std::async(std::launch::async, [&, i] { return c->plan(request(i, "slow")); }));
  std::this_thread::sleep_for(600ms);
  server->signal(SIGTERM);
  for (auto& f : fs) EXPECT_EQ(f.get().status, ReplyStatus::kOk);
  EXPECT_EQ(server->wait(10s), 0) << server->log();
}

TEST_F(ServiceProcessTest, StatusListsTheLiveServiceAndItsModels) {
  constexpr int kDomain = 77;
  auto server = start_server(kDomain, {"--test-backend", "alpha", "--test-backend", "beta"}, "status");
  ASSERT_TRUE(client(kDomain)->wait_for_service(20s)) << server->log();  // the server is up
  std::vector<ServiceInfo> found = discover_services(kDomain, 1000ms);
  ASSERT_EQ(found.size(), 1u);
  ASSERT_EQ(found[0].models.size(), 2u);
  EXPECT_EQ(found[0].models[0].name, "alpha");
  EXPECT_EQ(found[0].models[1].name, "beta");
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
  EXPECT_TRUE(discover_services(kDomain, 500ms).empty());
}

}  // namespace
}  // namespace stamo::service
