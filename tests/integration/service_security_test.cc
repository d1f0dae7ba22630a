// DDS Security of the planning service across processes on loopback: the
// service_test_server and service_test_client with identities made by
// scripts/make-security.sh, and service_security_probe as the participant
// without credentials, the forger and the monitor. Each test has its own
// domain id (140-147). Credentials: build/test-output/security/credentials.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "../unit/service/test_dds_env.h"
#include "test_process.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using stamo::testing::TestProcess;

fs::path out_dir() {
  fs::path d = fs::path(STAMO_BINARY_DIR) / "test-output" / "security";
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// The integer value of "key": in a one-line JSON object, or -1.
long json_int(const std::string& s, const std::string& key) {
  std::smatch m;
  if (std::regex_search(s, m, std::regex("\"" + key + "\":(-?[0-9]+)"))) return std::stol(m[1]);
  return -1;
}

class ServiceSecurityTest : public ::testing::Test {
 protected:
  static inline fs::path root;  ///< pki/ (the domain's CA) and other/ (a foreign CA)

  static void SetUpTestSuite() {
    stamo::service::testing::use_loopback_dds();
    // One set per build tree, shared by the tests (each runs in its own process): the script
    // keeps a complete set as it is; a set older than an hour is remade (its validity is 2 days).
    root = out_dir() / "credentials";
    for (const char* name : {"pki", "other"}) {
      const fs::path dir = root / name;
      std::error_code ec;
      const auto made = fs::last_write_time(dir / "ca.pem", ec);
      const bool stale = ec || fs::file_time_type::clock::now() - made > std::chrono::hours(1);
      const std::string cmd = "bash " + std::string(STAMO_SOURCE_DIR) + "/scripts/make-security.sh " + dir.string() +
                              " --days 2" + (stale ? " --force" : "") + " > " + dir.string() + ".log 2>&1";
      fs::create_directories(root);
      ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(root / (std::string(name) + ".log"));
    }
  }

  static std::string id(const std::string& who, const char* set = "pki") { return (root / set / who).string(); }

  std::unique_ptr<TestProcess> server(int domain, std::vector<std::string> extra, const std::string& name) {
    std::vector<std::string> argv = {STAMO_TEST_SERVER, "--domain", std::to_string(domain)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<TestProcess>(argv, out_dir() / (name + ".log"));
  }
  std::unique_ptr<TestProcess> client(int domain, std::vector<std::string> extra, const std::string& name) {
    std::vector<std::string> argv = {STAMO_TEST_CLIENT, "--domain", std::to_string(domain)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<TestProcess>(argv, out_dir() / (name + ".log"));
  }
  std::unique_ptr<TestProcess> probe(int domain, std::vector<std::string> extra, const std::string& name) {
    std::vector<std::string> argv = {STAMO_TEST_PROBE, "--domain", std::to_string(domain)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<TestProcess>(argv, out_dir() / (name + ".log"));
  }
  /// SIGTERM, exit 0, and the stats file it wrote.
  static std::string stop(TestProcess& s, const fs::path& stats) {
    s.signal(SIGTERM);
    EXPECT_EQ(s.wait(20s), 0) << s.log();
    return slurp(stats);
  }
};

TEST_F(ServiceSecurityTest, AuthorisedClientGetsPlansBitIdenticalToThoseWithoutSecurity) {
  const fs::path stats = out_dir() / "authorised_stats.json";
  fs::remove(stats);
  auto secure = server(140, {"--test-backend", "test", "--security", id("planner"), "--stats", stats.string()},
                       "authorised_server");
  auto plain = server(141, {"--test-backend", "test"}, "plain_server");
  auto c1 = client(140, {"--requests", "20", "--digest", "--security", id("client")}, "authorised_client");
  auto c2 = client(141, {"--requests", "20", "--digest"}, "plain_client");
  ASSERT_EQ(c1->wait(60s), 0) << c1->output() << c1->log() << secure->log();
  ASSERT_EQ(c2->wait(60s), 0) << c2->output() << c2->log();
  // Both equal the in-process plan bit for bit (the client checks), and each other.
  EXPECT_NE(c1->output().find("\"ok\":20,\"wrong_header\":0,\"mismatch\":0,\"failed\":0"), std::string::npos)
      << c1->output();
  std::smatch d1, d2;
  const std::string o1 = c1->output(), o2 = c2->output();
  ASSERT_TRUE(std::regex_search(o1, d1, std::regex("\"digest\":\"([0-9a-f]+)\""))) << o1;
  ASSERT_TRUE(std::regex_search(o2, d2, std::regex("\"digest\":\"([0-9a-f]+)\""))) << o2;
  EXPECT_EQ(d1[1], d2[1]);
  const std::string s = stop(*secure, stats);
  EXPECT_EQ(json_int(s, "received"), 20) << s;
  EXPECT_NE(secure->log().find("DDS security on: identity"), std::string::npos) << secure->log();
  plain->signal(SIGTERM);
  EXPECT_EQ(plain->wait(20s), 0);
}

TEST_F(ServiceSecurityTest, ParticipantsWithoutCredentialsOrFromAnotherCaNeverReachThePlanner) {
  const fs::path stats = out_dir() / "outsider_stats.json";
  fs::remove(stats);
  auto secure = server(142, {"--test-backend", "test", "--security", id("planner"), "--stats", stats.string()},
                       "outsider_server");
  // A client without credentials, a client whose certificate and permissions come from another
  // CA, and a participant that writes requests without waiting for a match.
  auto bare = client(142, {"--requests", "1", "--timeout-ms", "3000"}, "outsider_bare_client");
  auto foreign = client(142, {"--requests", "1", "--timeout-ms", "3000", "--security", id("client", "other")},
                        "outsider_foreign_client");
  auto blind = probe(142, {"--mode", "request", "--duration-ms", "3000"}, "outsider_blind");
  EXPECT_EQ(bare->wait(30s), 1) << bare->output() << bare->log();
  EXPECT_EQ(json_int(bare->output(), "failed"), 1) << bare->output();
  EXPECT_EQ(foreign->wait(30s), 1) << foreign->output() << foreign->log();
  EXPECT_EQ(json_int(foreign->output(), "failed"), 1) << foreign->output();
  ASSERT_EQ(blind->wait(30s), 0) << blind->output() << blind->log();
  EXPECT_GT(json_int(blind->output(), "written"), 100) << blind->output();
  EXPECT_EQ(json_int(blind->output(), "request_readers_matched"), 0) << blind->output();
  // The service is up and serving authorised clients all along.
  auto member = client(142, {"--requests", "2", "--security", id("client")}, "outsider_member");
  ASSERT_EQ(member->wait(60s), 0) << member->output() << member->log();
  const std::string s = stop(*secure, stats);
  EXPECT_EQ(json_int(s, "received"), 2) << s;  // only the member's: the others never reached the planner
}

TEST_F(ServiceSecurityTest, ForgerWithoutCredentialsCannotMakeAClientAcceptAForgedReply) {
  // A slow plan (300 ms) gives the forger every chance to answer first.
  const fs::path stats = out_dir() / "forger_stats.json";
  fs::remove(stats);
  auto secure = server(143, {"--test-backend", "test:300", "--security", id("planner"), "--stats", stats.string()},
                       "forger_server");
  auto forger = probe(143, {"--mode", "forge", "--guid", "0xfeed", "--duration-ms", "60000"}, "forger_probe");
  auto victim = client(143, {"--requests", "10", "--guid", "0xfeed", "--security", id("client")}, "forger_victim");
  ASSERT_EQ(victim->wait(60s), 0) << victim->output() << victim->log();
  EXPECT_NE(victim->output().find("\"ok\":10,\"wrong_header\":0,\"mismatch\":0,\"failed\":0"), std::string::npos)
      << victim->output();
  forger->signal(SIGTERM);  // it forged all along; stop it now
  ASSERT_EQ(forger->wait(30s), 0) << forger->output() << forger->log();
  EXPECT_GT(json_int(forger->output(), "forged"), 1000) << forger->output();
  EXPECT_EQ(json_int(forger->output(), "reply_readers_matched"), 0) << forger->output();
  EXPECT_EQ(json_int(forger->output(), "requests_seen"), 0) << forger->output();  // requests stay private
  const std::string s = stop(*secure, stats);
  EXPECT_EQ(json_int(s, "received"), 10) << s;
}

TEST_F(ServiceSecurityTest, WithoutSecurityTheSameForgerMakesTheClientAcceptForgedReplies) {
  // The control for the test above: the forger is able to win when the domain is not secured.
  auto plain = server(144, {"--test-backend", "test:300"}, "forger_plain_server");
  auto forger = probe(144, {"--mode", "forge", "--guid", "0xfeed", "--duration-ms", "60000"}, "forger_plain_probe");
  auto victim = client(144, {"--requests", "5", "--guid", "0xfeed"}, "forger_plain_victim");
  EXPECT_EQ(victim->wait(60s), 1) << victim->output() << victim->log();
  EXPECT_GE(json_int(victim->output(), "mismatch"), 1) << victim->output();
  forger->signal(SIGTERM);
  ASSERT_EQ(forger->wait(30s), 0) << forger->output();
  EXPECT_GE(json_int(forger->output(), "reply_readers_matched"), 1) << forger->output();
  EXPECT_GE(json_int(forger->output(), "requests_seen"), 1) << forger->output();
  plain->signal(SIGTERM);
  EXPECT_EQ(plain->wait(20s), 0);
}

TEST_F(ServiceSecurityTest, AuthorisedClientCannotPublishReplies) {
  // A client identity may send requests, not answer them: its reply writer is refused.
  auto forger = probe(145, {"--mode", "forge", "--security", id("client"), "--duration-ms", "500"}, "client_forger");
  EXPECT_EQ(forger->wait(30s), 3) << forger->output() << forger->log();
  EXPECT_NE(forger->output().find("Not Allowed By Security"), std::string::npos) << forger->output();
}

TEST_F(ServiceSecurityTest, MonitorSeesStatusButIsRefusedOnTheRequestTopic) {
  const fs::path stats = out_dir() / "monitor_stats.json";
  fs::remove(stats);
  auto secure = server(146, {"--test-backend", "test", "--security", id("planner"), "--stats", stats.string()},
                       "monitor_server");
  auto member = client(146, {"--requests", "1", "--security", id("client")}, "monitor_member");
  ASSERT_EQ(member->wait(60s), 0) << member->output() << member->log();  // the service is up
  auto status = probe(146, {"--mode", "status", "--security", id("monitor"), "--duration-ms", "3000"}, "monitor_status");
  ASSERT_EQ(status->wait(30s), 0) << status->output() << status->log();
  EXPECT_EQ(json_int(status->output(), "services"), 1) << status->output();
  auto outsider = probe(146, {"--mode", "status", "--duration-ms", "3000"}, "monitor_outsider_status");
  ASSERT_EQ(outsider->wait(30s), 0) << outsider->output();
  EXPECT_EQ(json_int(outsider->output(), "services"), 0) << outsider->output();  // status is not public
  auto writer = probe(146, {"--mode", "request", "--security", id("monitor"), "--duration-ms", "1000"}, "monitor_request");
  EXPECT_EQ(writer->wait(30s), 3) << writer->output() << writer->log();
  EXPECT_NE(writer->output().find("rq/stamo/planRequest"), std::string::npos) << writer->output();
  EXPECT_NE(writer->output().find("Not Allowed By Security"), std::string::npos) << writer->output();
  auto as_client = client(146, {"--requests", "1", "--timeout-ms", "3000", "--security", id("monitor")},
                          "monitor_as_client");
  EXPECT_EQ(as_client->wait(30s), 3) << as_client->output() << as_client->log();
  const std::string s = stop(*secure, stats);
  EXPECT_EQ(json_int(s, "received"), 1) << s;  // the member's only
}

TEST_F(ServiceSecurityTest, MissingCredentialFileIsAOneLineErrorNamingIt) {
  const fs::path broken = out_dir() / "broken-set";
  fs::remove_all(broken);
  fs::copy(root / "pki", broken, fs::copy_options::recursive);
  fs::remove(broken / "client" / "key.pem");
  auto c = client(147, {"--requests", "1", "--security", (broken / "client").string()}, "missing_key_client");
  EXPECT_EQ(c->wait(30s), 3) << c->output() << c->log();
  const std::string err = c->log();
  EXPECT_NE(err.find("broken-set/client/key.pem' does not exist"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

}  // namespace
}  // namespace stamo::service
