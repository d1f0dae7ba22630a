// `stamo serve / request / status --security DIR` as a user runs them
// (test backend, loopback DDS, domain 148, credentials from
// scripts/make-security.sh): the secured plan equals the in-process plan, the
// monitor lists the service, a request without credentials finds no service,
// and a bad identity directory is a one-line error naming it.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "stamo/service/plan_backend.h"

#include "../unit/service/test_dds_env.h"
#include "test_process.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
constexpr int kDomain = 148;
const std::string kStamo = STAMO_CLI;

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y + shift) % 251);
  return m;
}

class ServiceSecurityCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    stamo::service::testing::use_loopback_dds();
    std::string tmpl = (fs::temp_directory_path() / "stamo-security-cli-XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    tmp_ = tmpl;
    ASSERT_EQ(run("bash " + std::string(STAMO_SOURCE_DIR) + "/scripts/make-security.sh " + (tmp_ / "pki").string()), 0)
        << err_;
    for (auto [name, shift] : {std::pair{"start", 0}, std::pair{"goal", 11}}) {
      cv::Mat bgr;
      cv::cvtColor(gradient(shift), bgr, cv::COLOR_RGB2BGR);
      ASSERT_TRUE(cv::imwrite((tmp_ / (std::string(name) + ".png")).string(), bgr));
    }
  }
  void TearDown() override { fs::remove_all(tmp_); }

  /// Runs a shell command; stdout in out_, stderr in err_; returns the exit code.
  int run(const std::string& cmd) {
    const int st = std::system((cmd + " > " + (tmp_ / "o").string() + " 2> " + (tmp_ / "e").string()).c_str());
    out_ = slurp(tmp_ / "o");
    err_ = slurp(tmp_ / "e");
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  std::string request(const std::string& extra) const {
    return kStamo + " request --json --model test --domain " + std::to_string(kDomain) + " --start " +
           (tmp_ / "start.png").string() + " --goal " + (tmp_ / "goal.png").string() + " " + extra;
  }
  std::string id(const std::string& who) const { return (tmp_ / "pki" / who).string(); }

  fs::path tmp_;
  std::string out_, err_;
};

TEST_F(ServiceSecurityCliTest, SecuredServeRequestAndStatusWork) {
  stamo::testing::TestProcess serve({kStamo, "serve", "--test-backend", "test", "--quiet", "--domain",
                                     std::to_string(kDomain), "--security", id("planner")},
                                    tmp_ / "serve.log");
  ASSERT_EQ(run(request("--timeout-ms 20000 --security " + id("client"))), 0) << out_ << err_ << serve.log();
  const nlohmann::json j = nlohmann::json::parse(out_);
  ASSERT_EQ(j["status"], "ok") << out_;
  PlanInput in;
  in.start_image = gradient(0);
  in.goal_image = gradient(11);
  const PlanResult want = make_test_backend()->plan(in);
  ASSERT_EQ(j["actions"].size(), static_cast<size_t>(want.actions.rows()));
  for (Eigen::Index r = 0; r < want.actions.rows(); ++r) {
    for (Eigen::Index c = 0; c < want.actions.cols(); ++c) EXPECT_EQ(j["actions"][r][c].get<double>(), want.actions(r, c));
  }

  ASSERT_EQ(run(kStamo + " status --json --domain " + std::to_string(kDomain) + " --security " +
                id("monitor")),
            0)
      << err_;
  const nlohmann::json s = nlohmann::json::parse(out_);
  ASSERT_EQ(s.size(), 1u) << out_;
  EXPECT_EQ(s[0]["models"][0]["name"], "test");
  ASSERT_EQ(run(kStamo + " status --json --wait-ms 1500 --domain " + std::to_string(kDomain)), 0) << err_;
  EXPECT_EQ(nlohmann::json::parse(out_).size(), 0u) << out_;  // not visible without credentials

  EXPECT_EQ(run(request("--timeout-ms 2000")), 1) << out_ << err_;
  EXPECT_NE(err_.find("no planning service matched"), std::string::npos) << err_;
  serve.signal(SIGTERM);
  EXPECT_EQ(serve.wait(20s), 0) << serve.log();
}

TEST_F(ServiceSecurityCliTest, BadIdentityDirectoryIsAOneLineErrorNamingTheFile) {
  EXPECT_EQ(run(request("--security " + id("nobody"))), 2);
  EXPECT_NE(err_.find("pki/nobody' does not exist"), std::string::npos) << err_;
  EXPECT_EQ(std::count(err_.begin(), err_.end(), '\n'), 1) << err_;
  fs::remove(tmp_ / "pki" / "governance.p7s");
  EXPECT_EQ(run(kStamo + " serve --test-backend test --domain " + std::to_string(kDomain) + " --security " + id("planner")),
            2);
  EXPECT_NE(err_.find("pki/governance.p7s' does not exist"), std::string::npos) << err_;
  EXPECT_EQ(std::count(err_.begin(), err_.end(), '\n'), 1) << err_;
}

}  // namespace
}  // namespace stamo::service
