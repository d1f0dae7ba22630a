// The planning service across processes on loopback DDS: a server process
// (the service_test_server, or `stamo serve` for real bundles), client
// processes and clients in this process. Each test uses its own domain id.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <zlib.h>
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

#include <opencv2/imgcodecs.hpp>

#include "stamo/service/plan_client.h"
#include "stamo/service/service_status.h"

#include "../unit/service/raw_peer.h"
#include "../unit/service/test_dds_env.h"
#include "test_timing.h"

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
  pid_t pid() const { return pid_; }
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

/// Peak resident memory (VmHWM) of process `pid` in KiB, -1 if unreadable.
long peak_rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

void put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<uint8_t>(v >> (24 - 8 * i)));
}

void png_chunk(std::vector<uint8_t>& png, const char* type, const std::vector<uint8_t>& data) {
  put32(png, static_cast<uint32_t>(data.size()));
  const size_t at = png.size();
  png.insert(png.end(), type, type + 4);
  png.insert(png.end(), data.begin(), data.end());
  put32(png, static_cast<uint32_t>(crc32(0, png.data() + at, static_cast<uInt>(png.size() - at))));
}

/// A valid w x h 1-bit greyscale PNG of zeros: tiny on the wire (zlib packs its
/// rows ~1000:1), w*h*3 bytes once decoded to RGB (the "decompression bomb").
std::vector<uint8_t> png_bomb(uint32_t w, uint32_t h) {
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  std::vector<uint8_t> ihdr;
  put32(ihdr, w);
  put32(ihdr, h);
  ihdr.insert(ihdr.end(), {1, 0, 0, 0, 0});  // 1 bit, grey, deflate, no filter, no interlace
  png_chunk(png, "IHDR", ihdr);
  z_stream z{};
  EXPECT_EQ(deflateInit(&z, 9), Z_OK);
  std::vector<uint8_t> row(1 + (w + 7) / 8, 0), idat, buf(1 << 16);
  for (uint32_t y = 0; y < h; ++y) {
    z.next_in = row.data();
    z.avail_in = static_cast<uInt>(row.size());
    const int flush = y + 1 == h ? Z_FINISH : Z_NO_FLUSH;
    do {
      z.next_out = buf.data();
      z.avail_out = static_cast<uInt>(buf.size());
      deflate(&z, flush);
      idat.insert(idat.end(), buf.data(), buf.data() + (buf.size() - z.avail_out));
    } while (z.avail_out == 0 || (flush == Z_FINISH && z.avail_in > 0));
  }
  deflateEnd(&z);
  png_chunk(png, "IDAT", idat);
  png_chunk(png, "IEND", {});
  return png;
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

TEST_F(ServiceProcessTest, APngBombIsRefusedFromItsHeaderWithoutMemoryGrowth) {
  constexpr int kDomain = 81;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "bomb");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s)) << server->log();
  ASSERT_EQ(c->plan(request(1)).status, ReplyStatus::kOk);  // warm: buffers, threads, the PNG decoder
  const long before = peak_rss_kib(server->pid());
  ASSERT_GT(before, 0);
  const std::vector<uint8_t> bomb = png_bomb(30000, 30000);  // 2.7 GB as RGB
  ASSERT_LT(bomb.size(), 200000u);
  PlanRequestData q = request(2);
  q.start = ImageData::encoded(bomb);
  PlanReplyData r = c->plan(q);
  EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(r.message.find("start image is 30000x30000 (PNG header), larger than the limit of 4096 (max_image_side)"),
            std::string::npos)
      << r.message;
  std::printf("30000x30000 PNG bomb (%zu bytes): %s in %.2f ms round trip, %.3f ms in the service\n", bomb.size(),
              to_string(r.status), r.round_trip_ms, r.service_ms);
  // Within the side limit but not the model's size: also refused from the header (decoded: 48 MB).
  q.start = ImageData::encoded(png_bomb(4000, 4000));
  r = c->plan(q);
  EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(r.message.find("start image is 4000x4000 but model 'test' expects 64x64"), std::string::npos) << r.message;
  const long after = peak_rss_kib(server->pid());
  std::printf("service peak RSS %ld KiB before the bombs, %ld KiB after\n", before, after);
  EXPECT_LT(after - before, 32 * 1024) << "the service decoded a bomb";
  EXPECT_EQ(c->plan(request(3)).status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, EveryLimitViolationIsInvalidRequestNamingTheLimitWithEscapedEchoes) {
  constexpr int kDomain = 82;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "limits");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s)) << server->log();
  auto expect_invalid = [&](const PlanRequestData& q, const std::string& needle) {
    const PlanReplyData r = c->plan(q);
    EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest) << needle << ": " << r.message;
    EXPECT_NE(r.message.find(needle), std::string::npos) << r.message;
    EXPECT_LT(r.message.size(), 400u) << needle;
    for (char ch : r.message) EXPECT_TRUE(ch >= 0x20 && ch < 0x7f) << needle;
    return r;
  };
  PlanRequestData q = request();
  q.goal.bytes.resize(24);
  expect_invalid(q, "goal image: cannot decode 24 bytes as PNG or JPEG: PNG truncated");
  std::vector<uint8_t> jpg;
  cv::imencode(".jpg", gradient(0), jpg);
  jpg.resize(12);
  q = request();
  q.start = ImageData::encoded(jpg);
  expect_invalid(q, "JPEG truncated");
  std::vector<uint8_t> bmp;
  cv::imencode(".bmp", gradient(0), bmp);
  q = request();
  q.start = ImageData::encoded(bmp);
  expect_invalid(q, "not PNG or JPEG (first bytes 42 4d");
  q = request();
  q.options.max_waypoints = 100000;
  expect_invalid(q, "max_waypoints 100000 is over the limit of 256 (max_waypoints)");
  q = request(0, std::string(1 << 20, 'm'));
  q.model[2] = '\n';
  q.model[3] = '\x1b';
  expect_invalid(q, "model name is 1048576 bytes, over the limit of 256 (max_string_bytes): 'mm\\x0a\\x1bmmm");
  q = request(0, "bad\nname\x1b[31m");
  expect_invalid(q, "unknown model 'bad\\x0aname\\x1b[31m'");
  PlanRequestData l;
  l.model = "test";
  l.start_latent = LatentState(2, 8);
  l.goal_latent = LatentState(2, 8);
  l.goal_latent.matrix()(1, 1) = std::numeric_limits<float>::quiet_NaN();
  expect_invalid(l, "goal latent contains NaN or Inf");
  l.goal_latent.matrix().setConstant(1e6f);
  expect_invalid(l, "goal latent value 1e+06 (entry 0) is outside +-100 (max_latent_abs)");
  EXPECT_EQ(c->plan(request(4)).status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  ASSERT_EQ(server->wait(10s), 0);
  // Log lines stay short and hold no raw control character.
  std::istringstream log(server->log());
  std::string line;
  size_t longest = 0, lines = 0;
  while (std::getline(log, line)) {
    ++lines;
    longest = std::max(longest, line.size());
    EXPECT_EQ(line.find('\x1b'), std::string::npos) << line.substr(0, 200);
  }
  EXPECT_GT(lines, 8u);
  EXPECT_LT(longest, 1200u);
}

TEST_F(ServiceProcessTest, AReusedHeaderWithOtherContentGetsInvalidRequestNotTheCachedPlan) {
  constexpr int kDomain = 83;
  auto server = start_server(kDomain, {"--test-backend", "test"}, "reused");
  testing::RawPeer peer(kDomain, 0xabc);
  ASSERT_TRUE(peer.matched()) << server->log();
  peer.send(request(1), 0xabc, 1);
  auto r = peer.take(1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, ReplyStatus::kOk);
  peer.send(request(2), 0xabc, 1);  // same header, other images
  r = peer.take(1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(r[0].message.find("already used for a request with other content"), std::string::npos) << r[0].message;
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, RepliesAreDeliveredOnlyToTheirRequestersReader) {
  constexpr int kDomain = 84;
  auto server = start_server(kDomain, {"--test-backend", "test", "--workers", "2", "--quiet"}, "routing");
  // Two spies: a reader in the default partition (a client that ignores the
  // routing) and one in a third client's partition; neither may see a reply.
  testing::RawPeer default_spy(kDomain, 0, "", /*wait=*/false);
  testing::RawPeer other_spy(kDomain, 0x123456789);
  std::vector<std::unique_ptr<Process>> clients;
  for (int i = 0; i < 2; ++i) {
    clients.push_back(std::make_unique<Process>(
        std::vector<std::string>{STAMO_TEST_CLIENT, "--domain", std::to_string(kDomain), "--requests", "100"},
        "routing_client" + std::to_string(i) + ".log"));
  }
  for (auto& p : clients) {
    EXPECT_EQ(p->wait(120s), 0) << p->output() << p->log();
    EXPECT_NE(p->output().find("\"ok\":100,"), std::string::npos) << p->output();
    EXPECT_NE(p->output().find("\"foreign\":0}"), std::string::npos) << p->output();
  }
  EXPECT_EQ(default_spy.take(1, 200ms).size(), 0u);
  EXPECT_EQ(other_spy.take(1, 200ms).size(), 0u);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, ASlowBackendDoesNotBlockIntake) {
  constexpr int kDomain = 85;
  auto server = start_server(kDomain, {"--test-backend", "test", "--test-backend", "slow:2000", "--workers", "1"},
                             "intake");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  auto slow = std::async(std::launch::async, [&] { return c->plan(request(0, "slow")); });
  std::this_thread::sleep_for(300ms);
  auto other = client(kDomain);
  ASSERT_TRUE(other->wait_for_service(10s));
  for (int i = 0; i < 10; ++i) {
    PlanRequestData q = request(i);
    q.options.max_waypoints = 100000;  // refused by the receive thread
    EXPECT_EQ(other->plan(q).status, ReplyStatus::kInvalidRequest);
  }
  EXPECT_EQ(slow.wait_for(0ms), std::future_status::timeout) << "the refusals waited for the slow plan";
  EXPECT_EQ(slow.get().status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  EXPECT_EQ(server->wait(10s), 0);
}

TEST_F(ServiceProcessTest, ARequestWithADeadlineIsAnsweredWithin20PercentOfIt) {
  constexpr int kDomain = 86;
  // "slow" wakes at its deadline (as the planner does); "late" ignores it (the service answers for it).
  auto server = start_server(
      kDomain, {"--test-backend", "slow:5000", "--test-backend", "late:5000:stubborn", "--workers", "2"}, "deadline");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  for (const char* model : {"slow", "late"}) {
    PlanRequestData q = request(0, model);
    q.options.deadline_ms = 400;
    const PlanReplyData r = c->plan(q);
    EXPECT_EQ(r.status, ReplyStatus::kDeadlineExceeded) << model << ": " << r.message;
    EXPECT_GE(r.round_trip_ms, 400.0) << model;
    EXPECT_LE(r.service_ms, latest_reply_ms(400)) << model;  // the service's promise
    EXPECT_LE(r.round_trip_ms, latest_round_trip_ms(400)) << model;
    std::printf("%s: deadline 400 ms, answered %s after %.1f ms (service %.1f ms)\n", model, to_string(r.status),
                r.round_trip_ms, r.service_ms);
  }
  server->signal(SIGKILL);  // "late" would keep its worker 5 s
}

TEST_F(ServiceProcessTest, SigtermAnswersEveryAcceptedRequestWithinTheMaximumPlanningTimeThenExitsZero) {
  constexpr int kDomain = 87;
  auto server = start_server(
      kDomain, {"--test-backend", "late:2500:stubborn", "--workers", "1", "--queue", "16", "--max-plan-ms", "800"},
      "drain_all");
  auto c = client(kDomain);
  ASSERT_TRUE(c->wait_for_service(10s));
  std::vector<std::future<PlanReplyData>> fs;
  for (int i = 0; i < 6; ++i) fs.push_back(std::async(std::launch::async, [&, i] { return c->plan(request(i, "late")); }));
  std::this_thread::sleep_for(300ms);  // one planning, five queued
  const auto t_term = std::chrono::steady_clock::now();
  server->signal(SIGTERM);
  std::this_thread::sleep_for(100ms);
  const PlanReplyData during = c->plan(request(9, "late"));  // arrives while draining
  EXPECT_EQ(during.status, ReplyStatus::kBusy) << during.message;
  EXPECT_NE(during.message.find("shutting down"), std::string::npos) << during.message;
  for (auto& f : fs) {
    const PlanReplyData r = f.get();
    EXPECT_EQ(r.status, ReplyStatus::kDeadlineExceeded) << r.message;  // none lost, none timed out
    EXPECT_LE(r.service_ms, latest_reply_ms(800));
    EXPECT_LE(r.round_trip_ms, latest_round_trip_ms(800));
  }
  EXPECT_EQ(server->wait(15s), 0) << server->log();
  std::printf("SIGTERM to exit: %.0f ms (the stubborn plan holds its worker 2.5 s)\n",
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_term).count());
}

TEST_F(ServiceProcessTest, ASampleOverTheDdsLevelCapIsDroppedBeforeReassemblyAndServingContinues) {
  constexpr int kDomain = 88;
  auto server = start_server(
      kDomain, {"--test-backend", "test", "--max-request-bytes", "100000", "--max-sample-bytes", "200000"}, "dds_cap");
  auto c = client(kDomain, 10s);
  ASSERT_TRUE(c->wait_for_service(10s)) << server->log();
  PlanRequestData q = request();
  q.start = ImageData::encoded(std::vector<uint8_t>(150000, 7));  // over max_request_bytes: a reply naming it
  PlanReplyData r = c->plan(q);
  EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(r.message.find("over the limit of 100000 (max_request_bytes)"), std::string::npos) << r.message;
  q.start = ImageData::encoded(std::vector<uint8_t>(300000, 7));  // over the DDS cap: never delivered
  r = c->plan(q, 1500ms);
  EXPECT_EQ(r.status, ReplyStatus::kTimeout) << r.message;
  EXPECT_EQ(c->plan(request(5)).status, ReplyStatus::kOk);
  server->signal(SIGTERM);
  ASSERT_EQ(server->wait(10s), 0);
  EXPECT_NE(server->log().find("dropping oversize"), std::string::npos) << server->log();  // Cyclone's warning
  EXPECT_NE(server->log().find("1 invalid"), std::string::npos) << server->log();  // the big one never arrived
}

}  // namespace
}  // namespace stamo::service
