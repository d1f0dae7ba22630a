// Deadlines that hold (issue 19 section 2): a call whose deadline is much shorter than its work ends
// with kDeadlineExceeded within 1.2 x the deadline + kDeadlineSlackMs, whichever stage is running
// (refiner, OMPL search, CEM search), and a deadline longer than the work changes nothing.
//
// Wall-clock tests: ctest runs this binary's tests alone (SERIAL). A machine's load can still delay a
// process past any deadline, so each check makes up to kTries calls and passes once a call ends in
// time; every call must report kDeadlineExceeded, and a planner that overruns its deadline (a stage
// that does not check it) overruns every try.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "planner_fixtures.h"
#include "stamo/path/latent_path.h"
#include "stamo/models/plan.h"
#include "stamo/planner/planner.h"
#include "stamo/optimize/refiner.h"
#include "stamo/eval/runner.h"
#include "stamo/models/tuples.h"
#include "stamo/sim/environment.h"
#include "stamo/common/timing.h"
#include "synthetic.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kTries = 3;

/// Calls `call(deadline_ms)` (which checks the result itself and returns its wall-clock ms) until one
/// ends within 1.2 x deadline_ms + kDeadlineSlackMs, at most kTries times.
void expect_in_time(const std::function<double(double)>& call, double deadline_ms, const std::string& what) {
  const double bound = 1.2 * deadline_ms + kDeadlineSlackMs;
  std::string times;
  for (int i = 0; i < kTries; ++i) {
    const double ms = call(deadline_ms);
    times += (times.empty() ? "" : ", ") + std::to_string(ms);
    if (ms <= bound) {
      std::printf("%s: deadline %.1f ms, ended after %s ms\n", what.c_str(), deadline_ms, times.c_str());
      return;
    }
  }
  ADD_FAILURE() << what << ": deadline " << deadline_ms << " ms (bound " << bound << " ms), " << kTries
                << " calls took " << times << " ms";
}

// --- The refiner ---------------------------------------------------------------------------------

// A 4-step plan of kMaxSegments chunks in the synthetic world, with a ridge head and forward model.
RefineProblem long_problem(std::shared_ptr<ForwardModel>* model) {
  testing::SyntheticWorld world(2, 8, 1e-3, 21);
  TupleOptions o;
  o.horizon = 4;
  o.with_state = true;
  const Tuples fit = make_tuples(world.episodes(30, 30, 1), o), val = make_tuples(world.episodes(8, 30, 2), o);
  ForwardModelSpec fs;
  fs.tokens = 2;
  fs.dim = 8;
  fs.chunk = 4;
  fs.action_dim = 2;
  *model = ForwardModel::fit(fit, val, fs);
  auto latent = [&](const Eigen::Vector2d& s) {
    return LatentState::from_flat((world.map * s + world.offset).cast<float>(), 2, 8);
  };
  RefineProblem p;
  p.waypoints = interpolate(latent({0.1, -0.2}), latent({0.5, 0.3}), kMaxSegments);
  p.chunk = 4;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  p.head_actions = Eigen::MatrixXd::NullaryExpr(kMaxSegments * 4, 2, [&] { return u(rng); });
  p.action_low = Eigen::Vector2d(-0.05, -0.05);
  p.action_high = Eigen::Vector2d(0.05, 0.05);
  return p;
}

TEST(Deadline, ALongRefinementStopsWithinTwentyPercentOfItsDeadline) {
  std::shared_ptr<ForwardModel> model;
  const RefineProblem problem = long_problem(&model);
  RefinerOptions o;
  o.max_eval = 100000000;  // an evaluation budget it cannot spend in time
  o.ftol_rel = 0;
  o.xtol_rel = 0;
  o.max_time_ms = 300;
  const RefineResult timed = Refiner(model, o).refine(problem);
  ASSERT_EQ(timed.termination, "maxtime_reached") << "the refinement ends too soon to test a deadline";
  o.max_time_ms = 0;
  const Refiner refiner(model, o);
  for (const double deadline_ms : {20.0, 80.0})
    expect_in_time(
        [&](double d) {
          const auto t0 = Clock::now();
          const RefineResult r = refiner.refine(problem, Deadline::after_ms(d, t0));
          const double ms = ms_since(t0);
          EXPECT_TRUE(r.deadline_exceeded);
          EXPECT_EQ(r.termination, "deadline");
          EXPECT_LE(r.actions.cwiseAbs().maxCoeff(), 0.05) << "out of bounds";
          return ms;
        },
        deadline_ms, "refiner");
}

// --- The OMPL search -----------------------------------------------------------------------------

/// The two halves of the wall world without its gap: no path from one to the other.
std::shared_ptr<const LatentManifold> split_manifold(const testing::Embedding& e) {
  std::vector<LatentState> zs;
  for (int i = 0; i <= 50; ++i)
    for (int j = 0; j <= 50; ++j)
      if (i * 0.02 < 0.4 || i * 0.02 > 0.6) zs.push_back(e(i * 0.02, j * 0.02));
  std::mt19937_64 rng(3);
  return std::make_shared<LatentManifold>(LatentManifold::build(zs, ManifoldOptions{}, rng, 4, 0.05));
}

TEST(Deadline, AnOmplSearchThatFindsNothingEndsWithinTwentyPercentOfItsDeadline) {
  const testing::Embedding e;
  const LatentPathPlanner planner(split_manifold(e));
  PathOptions o;
  o.planner = PathPlanner::kRrtConnect;
  o.time_limit_s = 0.2;
  auto r = planner.plan(e(0.2, 0.5), e(0.8, 0.5), o);
  ASSERT_FALSE(r.found);
  EXPECT_FALSE(r.deadline_exceeded) << "the time limit, not a deadline, ended the search";
  EXPECT_NE(r.message.find("no valid latent path"), std::string::npos) << r.message;
  o.time_limit_s = 30;
  for (const std::string name : {"rrtconnect", "bitstar"}) {
    o.planner = parse_path_planner(name);
    for (const double deadline_ms : {30.0, 150.0})
      expect_in_time(
          [&](double d) {
            const auto t0 = Clock::now();
            o.deadline = Deadline::after_ms(d, t0);
            const auto res = planner.plan(e(0.2, 0.5), e(0.8, 0.5), o);
            const double ms = ms_since(t0);
            EXPECT_FALSE(res.found);
            EXPECT_TRUE(res.deadline_exceeded) << res.message;
            EXPECT_NE(res.message.find("OMPL solve"), std::string::npos) << res.message;
            return ms;
          },
          deadline_ms, name + " search");
  }
}

// --- The shipped bundles -------------------------------------------------------------------------

fs::path bundle(const std::string& env) { return fs::path(STAMO_SOURCE_DIR) / "models" / env; }
bool has_bundle(const std::string& env) { return fs::exists(bundle(env) / "manifest.json"); }

struct Scene {
  cv::Mat start, goal;
};

sim::RenderOptions render_for(const Planner& p) {
  sim::RenderOptions r;
  r.width = p.encoder()->info().width;
  r.height = p.encoder()->info().height;
  return r;
}

/// Start and goal images of episode `seed` of `env` (dset goals).
Scene episode_scene(const Planner& planner, const std::string& env_name, uint64_t seed) {
  auto env = sim::make_environment(env_name);
  const auto render = render_for(planner);
  GoalOptions g;
  g.kind = GoalKind::kDset;
  const Eigen::VectorXd goal = make_episode_goal(*env, seed, g);
  return {env->render(render).clone(), render_state(*env, goal, render)};
}

/// An RGB image of examples/data/.
cv::Mat example_image(const std::string& name) {
  const fs::path file = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / name;
  const cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(bgr.empty()) << "cannot read " << file;
  cv::Mat rgb;
  if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

/// Plans `scene` with `o` and a deadline of `deadline_ms`, expecting kDeadlineExceeded; returns the ms taken.
double plan_past_deadline(const Planner& planner, const Scene& scene, PlanOptions o, double deadline_ms,
                          const std::string& what) {
  o.deadline_ms = deadline_ms;
  const auto t0 = Clock::now();
  const PlanResult r = planner.plan(scene.start, scene.goal, o);
  const double ms = ms_since(t0);
  EXPECT_EQ(r.status, PlanStatus::kDeadlineExceeded) << what << ": " << to_string(r.status) << " " << r.message;
  EXPECT_NE(r.message.find("deadline of"), std::string::npos) << what << ": " << r.message;
  return ms;
}

void expect_plan_in_time(const Planner& planner, const Scene& scene, const PlanOptions& o, double deadline_ms,
                         const std::string& what) {
  expect_in_time([&](double d) { return plan_past_deadline(planner, scene, o, d, what); }, deadline_ms, what);
}

/// The shorter of two runs' times of a plan without a deadline (the first also warms the caches).
double plan_ms(const Planner& planner, const Scene& scene, const PlanOptions& o, PlanResult* out) {
  double best = 1e300;
  for (int i = 0; i < 2; ++i) {
    const auto t0 = Clock::now();
    *out = planner.plan(scene.start, scene.goal, o);
    best = std::min(best, ms_since(t0));
  }
  return best;
}

void expect_same_plan(const PlanResult& a, const PlanResult& b, const std::string& what) {
  ASSERT_EQ(a.status, b.status) << what << ": " << a.message << " / " << b.message;
  EXPECT_TRUE(a.actions == b.actions) << what;
  ASSERT_EQ(a.waypoints.size(), b.waypoints.size()) << what;
  for (size_t i = 0; i < a.waypoints.size(); ++i)
    EXPECT_TRUE(a.waypoints[i].matrix() == b.waypoints[i].matrix()) << what << " waypoint " << i;
}

TEST(Deadline, PushCubeCemSearchEndsWithinTwentyPercentOfADeadlineOf30PercentOfThePlan) {
  if (!has_bundle("push_cube")) GTEST_SKIP() << "no bundle at " << bundle("push_cube");
  const auto planner = Planner::load(bundle("push_cube"));
  ASSERT_EQ(planner->default_search(), PlanSearch::kCem);
  const Scene scene = episode_scene(*planner, "push_cube", 7 * 1000003ull);
  PlanResult full;
  const double ms = plan_ms(*planner, scene, PlanOptions{}, &full);
  ASSERT_TRUE(full) << full.message;
  ASSERT_GT(full.timings.search_ms, 0.5 * full.timings.total_ms) << "the CEM search is not most of the plan";
  std::printf("push_cube plan %.1f ms (search %.1f ms)\n", ms, full.timings.search_ms);
  expect_plan_in_time(*planner, scene, PlanOptions{}, 0.3 * ms, "push_cube at 30%");
  expect_plan_in_time(*planner, scene, PlanOptions{}, 0.7 * ms, "push_cube at 70%");
  PlanOptions generous;
  generous.deadline_ms = 600e3;
  expect_same_plan(full, planner->plan(scene.start, scene.goal, generous), "push_cube with a generous deadline");
}

TEST(Deadline, WallRrtConnectSearchesEndWithinTwentyPercentOfAShortDeadline) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const auto planner = Planner::load(bundle("wall"));
  PlanOptions o;
  o.path_planner = PathPlanner::kRrtConnect;
  // Episode 5 of seed 1000: from its start RRTConnect finds nothing for the bundle's 5 s.
  auto env = sim::make_environment("wall");
  const auto render = render_for(*planner);
  const Eigen::VectorXd goal = make_episode_goal(*env, 1000ull * 1000003ull + 5, GoalOptions{});
  const Scene lost{env->render(render).clone(), render_state(*env, goal, render)};
  for (const double deadline_ms : {50.0, 300.0}) expect_plan_in_time(*planner, lost, o, deadline_ms, "wall, lost start");
  // The example detour through the door (examples/data/wall_{start,goal}.png).
  const Scene detour{example_image("wall_start.png"), example_image("wall_goal.png")};
  PlanResult full;
  const double ms = plan_ms(*planner, detour, o, &full);
  ASSERT_TRUE(full) << full.message;
  EXPECT_EQ(full.mode, PathMode::kOmpl);
  std::printf("wall rrtconnect detour %.1f ms (path %.1f ms)\n", ms, full.timings.path_ms);
  expect_plan_in_time(*planner, detour, o, 0.3 * ms, "wall detour at 30%");
  o.deadline_ms = 600e3;
  expect_same_plan(full, planner->plan(detour.start, detour.goal, o), "wall detour with a generous deadline");
}

TEST(Deadline, WallPlanOfKMaxSegmentsEndsWithinTwentyPercentOfADeadlineOf30PercentOfThePlan) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const auto planner = Planner::load(bundle("wall"));
  const Scene scene = episode_scene(*planner, "wall", 100 * 1000003ull);
  PlanOptions o;
  o.min_waypoints = o.max_waypoints = kMaxSegments;  // a refinement over 256 x 4 x 2 actions
  PlanResult full;
  const double ms = plan_ms(*planner, scene, o, &full);
  ASSERT_TRUE(full) << full.message;
  ASSERT_EQ(full.waypoints.size(), static_cast<size_t>(kMaxSegments) + 1);
  std::printf("wall plan of %d segments %.1f ms (path %.1f, head %.1f, refine %.1f ms)\n", kMaxSegments, ms,
              full.timings.path_ms, full.timings.head_ms, full.timings.refine_ms);
  expect_plan_in_time(*planner, scene, o, 0.3 * ms, "wall, 256 segments, at 30%");
  o.deadline_ms = 600e3;
  expect_same_plan(full, planner->plan(scene.start, scene.goal, o), "wall, 256 segments, generous deadline");
}

}  // namespace
}  // namespace stamo
