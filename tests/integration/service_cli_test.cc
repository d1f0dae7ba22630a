// The `stamo serve` / `stamo request` / `stamo status` commands as a user
// runs them (test backend, loopback DDS, domain 79): JSON plan equal to the
// in-process plan, status listing, and the exit codes (0 / 1 / 2).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "stamo/service/plan_backend.h"
#include "stamo/service/plan_client.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
constexpr int kDomain = 79;
const std::string kStamo = STAMO_CLI;

fs::path out_dir() {
  fs::path d = fs::path(STAMO_BINARY_DIR) / "test-output" / "service";
  fs::create_directories(d);
  return d;
}

int run(const std::string& cmd, std::string* out = nullptr) {
  const fs::path o = out_dir() / "cli.out";
  const int st = std::system((cmd + " > " + o.string() + " 2>>" + (out_dir() / "cli.err").string()).c_str());
  if (out) {
    std::ifstream f(o);
    std::stringstream ss;
    ss << f.rdbuf();
    *out = ss.str();
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

class ServiceCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    setenv("CYCLONEDDS_URI",
           "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
           "</Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
           "<LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms"
           "</SPDPResponseMaxDelay></Internal></Domain></CycloneDDS>",
           1);
  }
};

TEST_F(ServiceCliTest, ServeRequestStatusRoundTripAndExitCodes) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string log = (out_dir() / "cli_serve.log").string();
    if (!freopen(log.c_str(), "w", stderr)) _exit(126);
    execl(kStamo.c_str(), kStamo.c_str(), "serve", "--test-backend", "test", "--domain",
          std::to_string(kDomain).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  {
    ClientOptions co;
    co.domain = kDomain;
    PlanClient probe(co);
    ASSERT_TRUE(probe.wait_for_service(60s)) << "stamo serve did not come up; see cli_serve.log";
  }
  cv::Mat a(64, 64, CV_8UC3), g(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      a.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 4, y * 2, 100);
      g.at<cv::Vec3b>(y, x) = cv::Vec3b(255 - x * 4, y * 3, 30);
    }
  const fs::path a_png = out_dir() / "cli_a.png", g_png = out_dir() / "cli_g.png";
  cv::Mat bgr;
  cv::cvtColor(a, bgr, cv::COLOR_RGB2BGR);
  cv::imwrite(a_png.string(), bgr);
  cv::cvtColor(g, bgr, cv::COLOR_RGB2BGR);
  cv::imwrite(g_png.string(), bgr);

  std::string out;
  const std::string req = kStamo + " request --json --domain " + std::to_string(kDomain) + " --start " +
                          a_png.string() + " --goal " + g_png.string();
  ASSERT_EQ(run(req + " --model test", &out), 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["status"], "ok");
  PlanInput in;
  in.start_image = a;
  in.goal_image = g;
  const PlanResult want = make_test_backend()->plan(in);
  ASSERT_EQ(j["actions"].size(), static_cast<size_t>(want.actions.rows()));
  for (Eigen::Index i = 0; i < want.actions.rows(); ++i)
    for (Eigen::Index k = 0; k < want.actions.cols(); ++k) EXPECT_EQ(j["actions"][i][k].get<double>(), want.actions(i, k));

  EXPECT_EQ(run(req + " --model nope"), 2);  // INVALID_REQUEST: unknown model

  ASSERT_EQ(run(kStamo + " status --json --wait-ms 1000 --domain " + std::to_string(kDomain), &out), 0);
  const auto js = nlohmann::json::parse(out);
  ASSERT_EQ(js.size(), 1u) << out;
  EXPECT_EQ(js[0]["models"][0]["name"], "test");
  EXPECT_EQ(js[0]["limits"]["max_waypoints"], 256);
  EXPECT_EQ(js[0]["limits"]["max_plan_ms"], 5000.0);

  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);

  EXPECT_EQ(run(req + " --model test --timeout-ms 500"), 1);  // no service any more
  EXPECT_EQ(run(kStamo + " serve --models /nonexistent/dir"), 2);
  EXPECT_EQ(run(kStamo + " serve --test-backend bad:xyz"), 2);
  EXPECT_EQ(run(kStamo + " request --model x --start /nonexistent.png --goal /nonexistent.png"), 2);
  EXPECT_EQ(run(kStamo + " serve --help", &out), 0);
  // Every limit is documented with its flag in --help (docs/service.md has the rest).
  for (const char* flag : {"--max-plan-ms", "--max-request-bytes", "--max-sample-bytes", "--max-image-side",
                           "--max-waypoints", "--max-string-bytes", "--max-latent-abs", "--max-path-checks", "--max-clients"}) {
    EXPECT_NE(out.find(flag), std::string::npos) << flag;
  }
  EXPECT_EQ(run(kStamo + " serve --test-backend t --max-waypoints 0"), 2);
  EXPECT_EQ(run(kStamo + " serve --test-backend t --max-path-checks 0"), 2);
  const fs::path bad_cfg = out_dir() / "cli_bad_config.json";
  std::ofstream(bad_cfg) << R"({"max_plan_ms": -5})";
  EXPECT_EQ(run(kStamo + " serve --test-backend t --config " + bad_cfg.string()), 2);
  std::ofstream(bad_cfg) << R"({"max_waypionts": 5})";
  EXPECT_EQ(run(kStamo + " serve --test-backend t --config " + bad_cfg.string()), 2);
  EXPECT_EQ(run(kStamo + " request --help"), 0);
  EXPECT_EQ(run(kStamo + " status --help"), 0);
}

/// Standard error of `cmd` (run with the suite's loopback CYCLONEDDS_URI, on which Cyclone warns
/// that lo is not multicast-capable), and its exit code.
int run_stderr(const std::string& cmd, std::string& err) {
  const fs::path e = out_dir() / "cli_quiet.err";
  const int st = std::system((cmd + " > /dev/null 2> " + e.string()).c_str());
  std::ifstream f(e);
  std::stringstream ss;
  ss << f.rdbuf();
  err = ss.str();
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST_F(ServiceCliTest, DdsCommandsWriteNoCycloneChatterOnStderrUnlessVerbose) {
  // Domain 202: nothing serves there.
  std::string err;
  ASSERT_EQ(run_stderr(kStamo + " status --wait-ms 300 --domain 202", err), 0);
  EXPECT_EQ(err, "");
  const fs::path png = out_dir() / "cli_quiet.png";
  cv::imwrite(png.string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 20, 30)));
  const std::string req = kStamo + " request --model m --timeout-ms 300 --domain 202 --start " + png.string() +
                          " --goal " + png.string();
  ASSERT_EQ(run_stderr(req, err), 1);
  // Exactly the command's own one-line message.
  EXPECT_EQ(err.rfind("stamo: ", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_EQ(err.find("multicast"), std::string::npos) << err;
  // -v shows Cyclone's own lines again.
  ASSERT_EQ(run_stderr(kStamo + " -v status --wait-ms 300 --domain 202", err), 0);
  EXPECT_NE(err.find("not multicast-capable"), std::string::npos) << err;
}

}  // namespace
}  // namespace stamo::service
