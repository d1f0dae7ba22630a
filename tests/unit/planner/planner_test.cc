#include "stamo/planner/planner.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>
#include <limits>
#include <thread>

#include "planner_world.h"
#include "stamo/path/manifold.h"

namespace stamo {
namespace {

using namespace stamo::testing;

PlannerParts world_parts(bool with_manifold = true) {
  const Embedding e;
  PlannerParts p;
  p.encoder = std::make_shared<DotEncoder>(e);
  p.linear_head = std::make_shared<PlaneHead>(e, 2);
  if (with_manifold) {
    std::mt19937_64 rng(3);
    p.manifold = std::make_shared<LatentManifold>(
        LatentManifold::build(wall_latents(e), ManifoldOptions{}, rng, 2, 0.05));
  }
  p.action_low = Eigen::Vector2d::Constant(-0.03);
  p.action_high = Eigen::Vector2d::Constant(0.03);
  p.chunk = 2;
  p.motion_length = 0.05;
  p.path.time_limit_s = 5;
  p.name = "test";
  return p;
}

/// Integrates actions in the point world from `start`; false if a step hits a wall.
bool execute(Eigen::Vector2d* s, const Eigen::MatrixXd& actions) {
  for (long t = 0; t < actions.rows(); ++t) {
    const Eigen::Vector2d n = *s + actions.row(t).transpose();
    if (!physically_free(n.x(), n.y())) return false;
    *s = n;
  }
  return true;
}

TEST(Planner, StraightPlanDecodesEachSegmentAndReachesTheGoal) {
  const Embedding e;
  const Planner planner(world_parts());
  PlanOptions o;
  o.refine = false;
  const PlanResult r = planner.plan_latent(e(0.1, 0.1), e(0.1, 0.7), o);
  ASSERT_TRUE(r) << r.message;
  EXPECT_EQ(r.mode, PathMode::kStraight);
  EXPECT_EQ(r.chunk, 2);
  ASSERT_EQ(r.waypoints.size(), 13u);  // K = ceil(0.6 / 0.05)
  EXPECT_EQ(r.actions.rows(), 12 * 2);
  EXPECT_EQ(r.actions.cols(), 2);
  Eigen::Vector2d s(0.1, 0.1);
  ASSERT_TRUE(execute(&s, r.actions));
  EXPECT_LT((s - Eigen::Vector2d(0.1, 0.7)).norm(), 1e-4);
  EXPECT_DOUBLE_EQ(r.confidence, 1.0);
  EXPECT_GE(r.timings.total_ms, r.timings.path_ms);
}

TEST(Planner, WallDetourIsCollisionFreeAndTheStraightPlanIsNot) {
  const Embedding e;
  const Planner planner(world_parts());
  PlanOptions o;
  o.max_waypoints = 64;
  o.refine = false;  // without a forward model, refinement only smooths (it may round corners)
  o.path_planner = PathPlanner::kRrtConnect;  // an OMPL detour (the roadmap's: latent_path_test WallDetour)
  const PlanResult r = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
  if (!r.message.empty()) ADD_FAILURE() << r.message;
  ASSERT_TRUE(r) << r.message;
  EXPECT_EQ(r.mode, PathMode::kOmpl);
  Eigen::Vector2d s(0.2, 0.3);
  EXPECT_TRUE(execute(&s, r.actions)) << "the detour's actions enter the wall";
  EXPECT_LT((s - Eigen::Vector2d(0.8, 0.3)).norm(), 0.03);
  for (long t = 0; t < r.actions.rows(); ++t)
    EXPECT_LE(r.actions.row(t).cwiseAbs().maxCoeff(), 0.03 + 1e-12) << "step " << t;

  o.path_planner = PathPlanner::kNone;
  const PlanResult straight = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
  ASSERT_TRUE(straight);
  EXPECT_EQ(straight.mode, PathMode::kStraight);
  EXPECT_LT(straight.confidence, r.confidence);
  Eigen::Vector2d s2(0.2, 0.3);
  EXPECT_FALSE(execute(&s2, straight.actions));
}

TEST(Planner, PlansFromImagesThroughTheEncoder) {
  const Planner planner(world_parts());
  const PlanResult r = planner.plan(draw_world(0.1, 0.1), draw_world(0.3, 0.5), PlanOptions{});
  ASSERT_TRUE(r) << r.message;
  EXPECT_GT(r.timings.encode_ms, 0);
  Eigen::Vector2d s(0.1, 0.1);
  ASSERT_TRUE(execute(&s, r.actions));
  EXPECT_LT((s - Eigen::Vector2d(0.3, 0.5)).norm(), 0.02);
}

TEST(Planner, RefinedActionsStayWithinTheBounds) {
  PlannerParts p = world_parts(false);
  p.action_low = Eigen::Vector2d::Constant(-0.01);
  p.action_high = Eigen::Vector2d::Constant(0.01);
  const Planner planner(p);
  const Embedding e;
  const PlanResult r = planner.plan_latent(e(0.1, 0.1), e(0.9, 0.9), PlanOptions{});
  ASSERT_TRUE(r) << r.message;
  EXPECT_LE(r.actions.cwiseAbs().maxCoeff(), 0.01 + 1e-12);
}

TEST(Planner, BadInputIsAnInvalidInputStatusNotACrash) {
  const Embedding e;
  const Planner planner(world_parts());
  LatentState nan = e(0.1, 0.1);
  nan.matrix()(1, 2) = std::numeric_limits<float>::quiet_NaN();
  PlanResult r = planner.plan_latent(nan, e(0.2, 0.2));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("NaN"), std::string::npos) << r.message;
  r = planner.plan_latent(e(0.1, 0.1), LatentState(2, 5));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("2x5"), std::string::npos) << r.message;
  r = planner.plan(cv::Mat(), draw_world(0.2, 0.2));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("empty"), std::string::npos) << r.message;
  r = planner.plan(cv::Mat(32, 48, CV_8UC3, cv::Scalar(0, 0, 0)), draw_world(0.2, 0.2));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("48x32"), std::string::npos) << r.message;
  r = planner.plan(cv::Mat(64, 64, CV_8UC1, cv::Scalar(0)), draw_world(0.2, 0.2));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  PlanOptions o;
  o.head = "mlp";  // not in this model
  r = planner.plan_latent(e(0.1, 0.1), e(0.2, 0.2), o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("mlp"), std::string::npos) << r.message;
  EXPECT_THROW(parse_path_planner("dijkstra"), std::invalid_argument);  // refused where the name is read
}

TEST(Planner, PathBudgetsOutOfRangeAreRefusedNamingThem) {
  for (const double bad : {-1.0, std::numeric_limits<double>::quiet_NaN()}) {
    PlannerParts p = world_parts();
    p.path.fallback_time_limit_s = bad;
    try {
      const Planner planner(std::move(p));
      ADD_FAILURE() << "fallback time limit " << bad << " accepted";
    } catch (const std::invalid_argument& ex) {
      EXPECT_NE(std::string(ex.what()).find("fallback time limit"), std::string::npos) << ex.what();
    }
    p = world_parts();
    p.path.time_limit_s = bad;
    EXPECT_THROW(Planner{std::move(p)}, std::invalid_argument);
  }
}

TEST(Planner, HeadTrainedForAnotherEncoderIsRefusedNamingBothHashes) {
  PlannerParts p = world_parts(false);
  p.linear_head = std::make_shared<PlaneHead>(Embedding(), 2, "1111111111111111");
  try {
    Planner planner(p);
    FAIL() << "accepted a head for another encoder";
  } catch (const std::invalid_argument& err) {
    const std::string m = err.what();
    EXPECT_NE(m.find("1111111111111111"), std::string::npos) << m;
    EXPECT_NE(m.find("00000000000000d0"), std::string::npos) << m;
  }
}

TEST(Planner, DeadlineExceededIsAStatus) {
  const Embedding e;
  const Planner planner(world_parts());
  PlanOptions o;
  o.deadline_ms = 1e-6;
  const PlanResult r = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
  EXPECT_EQ(r.status, PlanStatus::kDeadlineExceeded);
}

// Limits before work (issue 19): a request's options are refused before anything is encoded.
TEST(Planner, WaypointBoundsBeyondTheCapAreInvalidInputBeforeAnyEncode) {
  const Embedding e;
  const Planner planner(world_parts());
  PlanOptions o;
  o.max_waypoints = 100000;
  PlanResult r = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("max 100000"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("<= " + std::to_string(kMaxSegments)), std::string::npos) << r.message;
  EXPECT_TRUE(r.waypoints.empty());
  r = planner.plan(draw_world(0.2, 0.3), draw_world(0.8, 0.3), o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("<= " + std::to_string(kMaxSegments)), std::string::npos) << r.message;
  EXPECT_EQ(r.timings.encode_ms, 0) << "encoded before refusing";
  o.max_waypoints = kMaxSegments;
  o.min_waypoints = kMaxSegments;
  o.refine = false;
  r = planner.plan_latent(e(0.2, 0.9), e(0.8, 0.9), o);
  ASSERT_TRUE(r) << r.message;
  EXPECT_EQ(r.waypoints.size(), static_cast<size_t>(kMaxSegments) + 1);
}

TEST(Planner, BadDeadlinesAndOverlongNamesAreInvalidInputWithPrintableMessages) {
  const Embedding e;
  const Planner planner(world_parts());
  for (const double bad : {-1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    PlanOptions o;
    o.deadline_ms = bad;
    const PlanResult r = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
    EXPECT_EQ(r.status, PlanStatus::kInvalidInput) << bad;
    EXPECT_NE(r.message.find("deadline_ms"), std::string::npos) << r.message;
  }
  const std::string huge = std::string(1 << 20, 'x') + "\n\x1b[2J";
  PlanOptions o;
  o.head = huge;
  const PlanResult r = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_LT(r.message.size(), 300u) << "a 1 MB name came back in the message";
  EXPECT_EQ(r.message.find('\x1b'), std::string::npos) << "control characters echoed";
  try {  // the names parsed where they are read (flags, manifests, the wire) are cut and escaped the same way
    (void)parse_path_planner(huge);
    ADD_FAILURE() << "a 1 MB path planner name parsed";
  } catch (const std::invalid_argument& x) {
    EXPECT_LT(std::string(x.what()).size(), 300u) << "a 1 MB name came back in the message";
    EXPECT_EQ(std::string(x.what()).find('\x1b'), std::string::npos) << "control characters echoed";
  }
  EXPECT_EQ(printable("a\nb\x7f"), "a\\x0ab\\x7f");
}

TEST(Planner, NonFiniteAndHugeLatentsAreInvalidInputNamingTheLimit) {
  const Embedding e;
  const Planner planner(world_parts());
  LatentState inf = e(0.2, 0.3), huge = e(0.2, 0.3);
  inf.matrix()(0, 1) = std::numeric_limits<float>::infinity();
  huge.matrix()(1, 3) = 2 * static_cast<float>(kMaxLatentAbs);
  PlanResult r = planner.plan_latent(e(0.2, 0.3), inf);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("goal latent has a NaN or infinite value"), std::string::npos) << r.message;
  r = planner.plan_latent(huge, e(0.2, 0.3));
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("beyond the limit 1000"), std::string::npos) << r.message;
}

long peak_rss_kb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// Latents 1e6 apart ran 13.7 s in the chord check and ended in std::bad_alloc at 6.2 GB.
TEST(Planner, LatentsAMillionApartAreRefusedWithoutABigAllocation) {
  const Embedding e;
  const Planner planner(world_parts());
  const long before = peak_rss_kb();
  for (const float apart : {1e6f, 500.f, 50.f}) {  // beyond kMaxLatentAbs; within it but far off the data
    LatentState far = e(0.2, 0.3);
    far.matrix()(0, 0) += apart;
    for (const std::string path : {"roadmap", "rrtconnect", "none"}) {
      PlanOptions o;
      o.path_planner = parse_path_planner(path);
      const PlanResult r = planner.plan_latent(e(0.2, 0.3), far, o);
      EXPECT_EQ(r.status, PlanStatus::kInvalidInput) << apart << " " << path << ": " << r.message;
      EXPECT_NE(r.message.find("beyond the limit"), std::string::npos) << r.message;
    }
  }
  EXPECT_LT(peak_rss_kb() - before, 100 * 1024) << "peak memory grew by more than 100 MB";
}

TEST(Planner, AGenerousDeadlineLeavesThePlanBitIdentical) {
  const Embedding e;
  const Planner planner(world_parts());
  for (const std::string path : {"roadmap", "rrtconnect"}) {
    PlanOptions o;
    o.path_planner = parse_path_planner(path);
    const PlanResult a = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
    o.deadline_ms = 600e3;
    const PlanResult b = planner.plan_latent(e(0.2, 0.3), e(0.8, 0.3), o);
    ASSERT_TRUE(a && b) << a.message << " / " << b.message;
    EXPECT_TRUE(a.actions == b.actions) << path;
    ASSERT_EQ(a.waypoints.size(), b.waypoints.size()) << path;
    for (size_t i = 0; i < a.waypoints.size(); ++i)
      EXPECT_TRUE(a.waypoints[i].matrix() == b.waypoints[i].matrix()) << path << " waypoint " << i;
  }
}

TEST(Planner, ConcurrentPlansEqualSequentialOnes) {
  const Embedding e;
  const Planner planner(world_parts());
  PlanOptions o;
  o.refine = false;
  const PlanResult ref = planner.plan(draw_world(0.1, 0.2), draw_world(0.3, 0.9), o);
  ASSERT_TRUE(ref);
  std::vector<std::thread> threads;
  std::vector<PlanResult> out(4);
  for (int i = 0; i < 4; ++i)
    threads.emplace_back([&, i] { out[i] = planner.plan(draw_world(0.1, 0.2), draw_world(0.3, 0.9), o); });
  for (auto& t : threads) t.join();
  for (const auto& r : out) {
    ASSERT_TRUE(r) << r.message;
    EXPECT_TRUE(r.actions.isApprox(ref.actions)) << "a concurrent plan differs";
  }
}

}  // namespace
}  // namespace stamo
