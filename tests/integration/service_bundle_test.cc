// Serving real model bundles (PlanServer + load_bundle_backends, the code of
// `stamo serve --models DIR`): a plan over DDS equals the in-process Planner's
// plan for the same PNGs, bit for bit, with and without an OMPL path query.
//
// Bundles: every models/<env>/ if all are complete (manifest and a head), else
// a small bundle the test writes (untrained encoder, fitted ridge head).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "stamo/latent/bundle.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/models/action_head.h"
#include "stamo/models/tuples.h"
#include "stamo/planner/planner.h"
#include "stamo/service/plan_client.h"
#include "stamo/service/service_status.h"

#include "../unit/service/test_dds_env.h"
#include "test_timing.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
constexpr int kDomain = 78;
const std::string kServer = STAMO_TEST_SERVER;  // PlanServer + bundle backends, as `stamo serve`

using stamo::service::testing::loopback_config;  // tests/unit/service/test_dds_env.h

fs::path out_dir() {
  fs::path d = fs::path(STAMO_BINARY_DIR) / "test-output" / "service";
  fs::create_directories(d);
  return d;
}

bool usable_bundle(const fs::path& d) {
  if (!fs::exists(d / kManifestFileName)) return false;
  try {
    const Manifest m = read_manifest(d);
    for (const auto& [name, part] : m.parts)
      if (name.rfind("head", 0) == 0) return true;
  } catch (const std::exception&) {
  }
  return false;
}

/// A small real bundle, written with the public APIs (no training run): an
/// untrained built-in encoder (2 x 8) and a ridge head fitted on synthetic
/// motions. Planning with it runs the real encoder, head, refiner and path code.
void write_fixture_bundle(const fs::path& dir) {
  fs::create_directories(dir);
  StamoEncoderOptions eo;
  eo.dim = 8;
  const StamoEncoder enc(eo, 7);
  enc.save(dir);
  Manifest m;
  m.env = "synthetic";
  m.action.dim = 2;
  m.action.low = {-0.05, -0.05};
  m.action.high = {0.05, 0.05};
  m.action.meaning = "test fixture";
  m.chunk = 4;
  m.extra = R"({"planner": {"motion_length": 0.02}})";
  set_encoder(dir, m, enc.info(), "encoder.pt");
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::MatrixXd w = Eigen::MatrixXd::NullaryExpr(16, 8, [&] { return 0.3 * n01(rng); });
  auto tuples = [&](int rows) {
    Tuples t;
    t.inputs = Eigen::MatrixXd::NullaryExpr(rows, 16, [&] { return 0.05 * n01(rng); });
    t.targets = t.inputs * w;
    t.episode.assign(rows, 0);
    t.start.resize(rows);
    for (int i = 0; i < rows; ++i) t.start[i] = i;
    return t;
  };
  HeadSpec spec;
  spec.tokens = 2;
  spec.dim = 8;
  spec.input_dim = 16;
  spec.chunk = 4;
  spec.action_dim = 2;
  spec.encoder_hash = m.encoder.hash;
  auto head = LinearHead::fit(tuples(200), tuples(50), spec);
  head->save(dir / "head_linear.json");
  add_part(dir, m, "head_linear", "head_linear.json", R"({"kind": "linear", "default": true})");
  write_manifest(dir, m);
}

/// The directory of bundles to serve: the shipped models/ if every bundle
/// there is complete, else a fixture directory with one written bundle.
fs::path bundles_dir() {
  static fs::path dir = [] {
    const fs::path shipped = fs::path(STAMO_SOURCE_DIR) / "models";
    bool all = fs::is_directory(shipped), any = false;
    if (all) {
      for (const auto& e : fs::directory_iterator(shipped)) {
        if (!e.is_directory()) continue;
        any = true;
        all = all && usable_bundle(e.path());
      }
    }
    if (all && any) return shipped;
    const fs::path fx = out_dir() / "fixture";
    fs::remove_all(fx);
    write_fixture_bundle(fx / "synthetic");
    return fx;
  }();
  return dir;
}

cv::Mat picture(int w, int h, int shift) {
  cv::Mat m(h, w, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::circle(m, cv::Point(w / 4 + shift, h / 2), std::max(2, w / 10), cv::Scalar(30, 60, 220), cv::FILLED);
  cv::rectangle(m, cv::Point(w / 2, h / 4 + shift / 2), cv::Point(w / 2 + w / 8, h / 4 + shift / 2 + h / 8),
                cv::Scalar(220, 60, 30), cv::FILLED);
  return m;
}

/// examples/data/<name>_<which>.png, the shipped bundle <name>'s example frame.
fs::path example_png(const std::string& name, const char* which) {
  return fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / (name + "_" + which + ".png");
}

/// An image file as RGB (the planner's input).
cv::Mat read_rgb(const fs::path& file) {
  cv::Mat rgb;
  cv::cvtColor(cv::imread(file.string(), cv::IMREAD_COLOR), rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

/// The test's client: its domain, a 60 s timeout.
ClientOptions client_options() {
  ClientOptions co;
  co.domain = kDomain;
  co.timeout = 60s;
  return co;
}

class Server {
 public:
  explicit Server(const fs::path& models, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {kServer, "--models", models.string(), "--domain", std::to_string(kDomain),
                                     "--workers", "2"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = fork();
    if (pid_ == 0) {
      const std::string log = (out_dir() / "bundle_serve.log").string();
      freopen(log.c_str(), "w", stderr);
      std::vector<char*> argv;
      for (auto& s : args) argv.push_back(s.data());
      argv.push_back(nullptr);
      execv(kServer.c_str(), argv.data());
      _exit(127);
    }
  }
  int stop() {
    ::kill(pid_, SIGTERM);
    int st = 0;
    waitpid(pid_, &st, 0);
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  ~Server() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }

 private:
  pid_t pid_ = -1;
};

class ServiceBundleTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setenv("CYCLONEDDS_URI", loopback_config().c_str(), 1); }
};

TEST_F(ServiceBundleTest, PlanOverDdsEqualsTheInProcessPlannerBitForBit) {
  const fs::path dir = bundles_dir();
  std::vector<fs::path> bundles;
  for (const auto& e : fs::directory_iterator(dir))
    if (usable_bundle(e.path())) bundles.push_back(e.path());
  ASSERT_FALSE(bundles.empty()) << "no usable bundle in " << dir;

  Server server(dir);
  PlanClient client(client_options());
  ASSERT_TRUE(client.wait_for_service(60s)) << "stamo serve did not come up; see bundle_serve.log";

  int ok_plans = 0;
  for (const fs::path& b : bundles) {
    const std::string name = b.filename().string();
    auto planner = Planner::load(b);
    const Manifest m = read_manifest(b);
    // A shipped bundle plans its example pair (frames of its environment: a synthetic picture lies
    // far off its data and is refused before planning); the fixture bundle, which has no manifold,
    // plans synthetic pictures.
    fs::path a_png = example_png(name, "start"), g_png = example_png(name, "goal");
    cv::Mat a_rgb, g_rgb, bgr;
    if (fs::exists(a_png) && fs::exists(g_png)) {
      a_rgb = read_rgb(a_png);
      g_rgb = read_rgb(g_png);
    } else {
      a_png = out_dir() / (name + "_start.png");
      g_png = out_dir() / (name + "_goal.png");
      a_rgb = picture(m.image.width, m.image.height, 0);
      g_rgb = picture(m.image.width, m.image.height, 12);
      cv::cvtColor(a_rgb, bgr, cv::COLOR_RGB2BGR);
      ASSERT_TRUE(cv::imwrite(a_png.string(), bgr));
      cv::cvtColor(g_rgb, bgr, cv::COLOR_RGB2BGR);
      ASSERT_TRUE(cv::imwrite(g_png.string(), bgr));
    }
    ASSERT_EQ(a_rgb.cols, m.image.width) << a_png;
    ASSERT_EQ(a_rgb.rows, m.image.height) << a_png;

    // The bundle's default search (push_cube: "cem"), and the search switched off over the wire.
    std::vector<Eigen::MatrixXd> served;
    for (const auto& [path_planner, search] : std::vector<std::pair<std::string, std::string>>{
             {"none", ""}, {"rrtconnect", ""}, {"none", "none"}}) {
      PlanRequestData q;
      q.model = name;
      q.start = ImageData::from_file(a_png.string());
      q.goal = ImageData::from_file(g_png.string());
      q.options.path_planner = parse_path_planner(path_planner);
      if (!search.empty()) q.options.search = parse_plan_search(search);
      const PlanReplyData r = client.plan(q);
      const PlanResult want = planner->plan(a_rgb, g_rgb, q.options);
      ASSERT_EQ(static_cast<int>(r.result.status), static_cast<int>(want.status)) << name << ": " << r.message
                                                                                  << " / " << want.message;
      if (!want) continue;
      ++ok_plans;
      if (path_planner == "none") served.push_back(r.result.actions);
      ASSERT_EQ(r.result.actions.rows(), want.actions.rows()) << name;
      ASSERT_EQ(r.result.actions.cols(), want.actions.cols()) << name;
      EXPECT_TRUE((r.result.actions.array() == want.actions.array()).all())
          << name << " " << path_planner << " search '" << search << "': max difference "
          << (r.result.actions - want.actions).cwiseAbs().maxCoeff();
      ASSERT_EQ(r.result.waypoints.size(), want.waypoints.size());
      for (size_t i = 0; i < want.waypoints.size(); ++i) {
        EXPECT_TRUE((r.result.waypoints[i].matrix().array() == want.waypoints[i].matrix().array()).all()) << i;
      }
      EXPECT_EQ(r.result.confidence, want.confidence);
      EXPECT_EQ(r.result.chunk, want.chunk);
      EXPECT_EQ(r.model_hash, file_hash(b / kManifestFileName));
    }
    {  // The default planner (the client sends its name; "" on the wire, the IDL's promise for other
       // clients, is read as the same planner: codec_test, fastdds_interop_test).
      PlanRequestData q;
      q.model = name;
      q.start = ImageData::from_file(a_png.string());
      q.goal = ImageData::from_file(g_png.string());
      const PlanReplyData r = client.plan(q);
      PlanOptions o = q.options;
      o.path_planner = kDefaultPathPlanner;
      const PlanResult want = planner->plan(a_rgb, g_rgb, o);
      ASSERT_EQ(static_cast<int>(r.result.status), static_cast<int>(want.status)) << name << ": " << r.message;
      if (want) {
        EXPECT_TRUE((r.result.actions.array() == want.actions.array()).all()) << name << " default planner";
      }
    }
    // push_cube searches by default: the plan without it differs, so the option crossed the wire.
    if (name == "push_cube" && served.size() == 2) {
      EXPECT_FALSE(served[0].isApprox(served[1])) << name << ": search none served the default plan";
    }
  }
  EXPECT_GT(ok_plans, 0) << "no bundle produced an OK plan: nothing was compared";
  EXPECT_EQ(server.stop(), 0);
}

// The service's work cap on the latent path search (ServiceLimits::max_path_checks) reaches the
// planner: a search that needs more is answered NO_PATH naming the cap, as the in-process planner
// answers the same request with the same cap.
TEST_F(ServiceBundleTest, APathSearchPastTheServiceWorkCapIsNoPathNamingTheCap) {
  const fs::path dir = bundles_dir(), b = dir / "wall";
  const fs::path a_png = example_png("wall", "start"), g_png = example_png("wall", "goal");
  if (!usable_bundle(b) || !fs::exists(a_png)) GTEST_SKIP() << "no shipped wall bundle in " << dir;
  Server server(dir, {"--max-path-checks", "40"});
  PlanClient client(client_options());
  ASSERT_TRUE(client.wait_for_service(60s)) << "the server did not come up; see bundle_serve.log";
  PlanRequestData q;
  q.model = "wall";
  q.start = ImageData::from_file(a_png.string());
  q.goal = ImageData::from_file(g_png.string());
  q.options.path_planner = PathPlanner::kRrtConnect;
  const PlanReplyData r = client.plan(q);
  EXPECT_EQ(static_cast<int>(r.status), static_cast<int>(ReplyStatus::kNoPath)) << r.message;
  EXPECT_NE(r.message.find("max_path_checks"), std::string::npos) << r.message;

  auto planner = Planner::load(b);
  const cv::Mat a_rgb = read_rgb(a_png), g_rgb = read_rgb(g_png);
  PlanOptions o = q.options;
  o.max_path_checks = 40;
  const PlanResult want = planner->plan(a_rgb, g_rgb, o);
  EXPECT_EQ(want.status, PlanStatus::kNoPath);
  EXPECT_EQ(r.message, want.message);
  o.max_path_checks = 0;  // without the cap the same request is planned
  EXPECT_TRUE(planner->plan(a_rgb, g_rgb, o)) << "the request needs no more than 40 checks: not a test of the cap";
  EXPECT_EQ(server.stop(), 0);
}

// A deadline much shorter than the plan, through the service with a real bundle: push_cube's
// default plan (mostly its CEM search) given 30% of its in-process time is answered, OK or
// DEADLINE_EXCEEDED, within 20% of the deadline as the client measures the round trip.
TEST_F(ServiceBundleTest, AShortDeadlineOnARealBundleIsAnsweredWithinTwentyPercentOfIt) {
  const fs::path dir = bundles_dir(), b = dir / "push_cube";
  const fs::path a_png = example_png("push_cube", "start"), g_png = example_png("push_cube", "goal");
  if (!usable_bundle(b) || !fs::exists(a_png)) GTEST_SKIP() << "no shipped push_cube bundle in " << dir;
  auto planner = Planner::load(b);
  const cv::Mat a_rgb = read_rgb(a_png), g_rgb = read_rgb(g_png);
  const PlanResult full = planner->plan(a_rgb, g_rgb, PlanOptions{});
  ASSERT_TRUE(full) << full.message;
  Server server(dir);
  PlanClient client(client_options());
  ASSERT_TRUE(client.wait_for_service(60s)) << "the server did not come up; see bundle_serve.log";
  PlanRequestData q;
  q.model = "push_cube";
  q.start = ImageData::from_file(a_png.string());
  q.goal = ImageData::from_file(g_png.string());
  ASSERT_EQ(client.plan(q).status, ReplyStatus::kOk);  // warm: the service's first plan loads lazily
  q.options.deadline_ms = std::max(40.0, 0.3 * full.timings.total_ms);
  for (int i = 0; i < 3; ++i) {
    q.options.seed = 1 + static_cast<unsigned long long>(i);
    const PlanReplyData r = client.plan(q);
    std::printf("push_cube, deadline %.1f ms (plan %.1f ms in process): %s after %.1f ms (service %.1f ms)\n",
                q.options.deadline_ms, full.timings.total_ms, to_string(r.status), r.round_trip_ms, r.service_ms);
    EXPECT_TRUE(r.status == ReplyStatus::kOk || r.status == ReplyStatus::kDeadlineExceeded)
        << to_string(r.status) << ": " << r.message;
    EXPECT_LE(r.service_ms, latest_reply_ms(q.options.deadline_ms))  // the service's promise
        << "deadline " << q.options.deadline_ms << " ms (plan in process " << full.timings.total_ms << " ms)";
    EXPECT_LE(r.round_trip_ms, latest_round_trip_ms(q.options.deadline_ms));
  }
  EXPECT_EQ(server.stop(), 0);
}

}  // namespace
}  // namespace stamo::service
