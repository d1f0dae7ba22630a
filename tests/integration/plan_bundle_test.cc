// The planner on the shipped bundles (models/<env>/): the wall detour and the
// closed loop on reach (issue 4, section 9). Each test is skipped, saying so,
// while its bundle does not exist yet.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stamo/path/latent_path.h"
#include "stamo/path/manifold.h"
#include "stamo/planner/planner.h"
#include "stamo/eval/runner.h"
#include "stamo/sim/environment.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

fs::path bundle(const std::string& env) { return fs::path(STAMO_SOURCE_DIR) / "models" / env; }

bool has_bundle(const std::string& env) { return fs::exists(bundle(env) / "manifest.json"); }

/// A copy of bundle `env` in a fresh temp folder of the running test (named by the test, `name` and the
/// process id), its manifest changed by `edit`.
fs::path bundle_copy(const std::string& env, const std::string& name,
                     const std::function<void(nlohmann::json&)>& edit) {
  const fs::path dir = test_temp_dir(name) / "bundle";
  fs::copy(bundle(env), dir, fs::copy_options::recursive);
  nlohmann::json m = nlohmann::json::parse(std::ifstream(dir / "manifest.json"));
  edit(m);
  std::ofstream(dir / "manifest.json") << m.dump(2);
  return dir;
}

/// Planner::load's error for a copy of bundle `env` whose manifest's "planner" object is `planner_cfg`
/// ("" when it loads); the copy is removed.
std::string load_error_with_planner(const std::string& env, const nlohmann::json& planner_cfg) {
  const fs::path dir = bundle_copy(env, "stamo_plan_bundle_planner_cfg_test",
                                   [&](nlohmann::json& m) { m["planner"] = planner_cfg; });
  std::string error;
  try {
    Planner::load(dir);
  } catch (const std::runtime_error& e) {
    error = e.what();
  }
  fs::remove_all(dir.parent_path());
  return error;
}

sim::RenderOptions render_for(const Planner& p) {
  sim::RenderOptions r;
  r.width = p.encoder()->info().width;
  r.height = p.encoder()->info().height;
  return r;
}

TEST(PlanWall, OppositeSidesStraightLineInvalidOmplPathValidAndExecutionSucceeds) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  configure_ompl(1, false);
  const auto planner = Planner::load(bundle("wall"));
  ASSERT_NE(planner->manifold(), nullptr) << "the wall bundle has no 'latents' part (stamo build-manifold)";
  auto env = sim::make_environment("wall");
  const auto render = render_for(*planner);
  env->reset(1);
  Eigen::VectorXd start = env->state(), goal = env->state();
  start.setZero();
  goal.setZero();
  start.head<2>() << -0.3, -0.3;  // below the door (y in [0.12, 0.38]), left of the divider
  goal.head<2>() << 0.3, -0.3;    // the same height on the right
  env->set_state(start);
  env->set_goal(goal);
  const cv::Mat goal_img = render_state(*env, goal, render);
  const cv::Mat start_img = env->render(render).clone();

  const LatentState z0 = planner->encoder()->encode(start_img), zg = planner->encoder()->encode(goal_img);
  EXPECT_FALSE(planner->manifold()->segment_valid(z0.flat(), zg.flat()))
      << "the straight latent line through the wall stays on the data manifold";
  const PlanResult r = planner->plan(start_img, goal_img, PlanOptions{});
  ASSERT_TRUE(r) << to_string(r.status) << ": " << r.message;
  EXPECT_EQ(r.mode, PathMode::kRoadmap) << r.message;  // the default path planner
  for (size_t i = 1; i + 1 < r.waypoints.size(); ++i)
    EXPECT_TRUE(planner->manifold()->valid(r.waypoints[i].flat())) << "waypoint " << i;

  RunOptions o;
  o.mode = RunMode::kMpc;
  const RunResult run = run_episode(*planner, *env, goal_img, o, render);
  EXPECT_TRUE(run.success) << run.message << ", final distance " << run.final_distance;
  EXPECT_GT(run.ompl_plans, 0);
}

/// examples/data/<env>_<which>.png as RGB (the images `stamo plan` is shown with in the docs).
cv::Mat example_image(const std::string& env, const std::string& which) {
  const auto file = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / (env + "_" + which + ".png");
  cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR), rgb;
  if (bgr.empty()) return bgr;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// `stamo plan --model models/wall --path prm` on the example images returned a path that left the
// data manifold ("the subdivided path grazes the edge of the manifold"): OMPL's PRM joined
// milestones however far apart. Every OMPL planner's path must keep every chord on the manifold.
TEST(PlanWall, EveryOmplPlannerDetoursOnTheManifoldFromTheExampleImages) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const auto planner = Planner::load(bundle("wall"));
  const cv::Mat start = example_image("wall", "start"), goal = example_image("wall", "goal");
  ASSERT_FALSE(start.empty() || goal.empty()) << "no examples/data/wall_{start,goal}.png";
  for (const std::string name : {"rrtconnect", "prm", "bitstar"}) {
    PlanOptions o;
    o.path_planner = parse_path_planner(name);
    const PlanResult r = planner->plan(start, goal, o);
    ASSERT_EQ(r.status, PlanStatus::kOk) << name << ": " << r.message;
    EXPECT_EQ(r.mode, PathMode::kOmpl) << name;
    EXPECT_EQ(r.message, "") << name;  // the planner's own check: "... grazes the edge of the manifold"
    // The chords between interior waypoints, checked strictly (the end chords may enter an end that
    // lies off the data, which the planner's check allows for).
    for (size_t i = 2; i + 1 < r.waypoints.size(); ++i)
      EXPECT_TRUE(planner->manifold()->segment_valid(r.waypoints[i - 1].flat(), r.waypoints[i].flat()))
          << name << ": chord " << i << " of " << r.waypoints.size() - 1 << " leaves the manifold";
  }
}

TEST(PlanWall, AStartOffTheDataFailsOverToRrtConnectOrJoinsTheNearestRoadmapNodes) {
  // Episode 5 of `stamo compare --env wall --seed 1000`: its start has no valid chord to any nearby
  // roadmap node. By default RRTConnect tries from there, for the bundle's fallback budget, and finds
  // nothing; with planner.path_roadmap_join_nearest the start joins its nearest nodes and the roadmap
  // gives a plan, saying so.
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const fs::path dir = bundle_copy("wall", "stamo_plan_bundle_join_test",
                                   [](nlohmann::json& m) { m["planner"]["path_roadmap_join_nearest"] = true; });
  const auto plain = Planner::load(bundle("wall")), joining = Planner::load(dir);
  fs::remove_all(dir.parent_path());

  auto env = sim::make_environment("wall");
  const auto render = render_for(*plain);
  const uint64_t seed = 1000ull * 1000003ull + 5;
  const Eigen::VectorXd goal = make_episode_goal(*env, seed, GoalOptions{});
  const cv::Mat start_img = env->render(render).clone(), goal_img = render_state(*env, goal, render);
  const PlanResult r0 = plain->plan(start_img, goal_img, PlanOptions{});
  EXPECT_EQ(r0.status, PlanStatus::kNoPath) << r0.message;
  EXPECT_NE(r0.message.find("the start joins no roadmap node"), std::string::npos) << r0.message;
  EXPECT_NE(r0.message.find("RRTConnect instead"), std::string::npos) << r0.message;

  const PlanResult r = joining->plan(start_img, goal_img, PlanOptions{});
  ASSERT_TRUE(r) << to_string(r.status) << ": " << r.message;
  EXPECT_EQ(r.mode, PathMode::kRoadmap) << r.message;
  EXPECT_NE(r.message.find("the start joins no roadmap node by a valid chord"), std::string::npos) << r.message;
  EXPECT_EQ(r.message.find("RRTConnect"), std::string::npos) << r.message;
  EXPECT_GE(r.waypoints.size(), 3u);  // start, through the joined node, ..., goal
}

TEST(PlanReach, ClosedLoopSucceedsInAtLeast90PercentOf50SeededEpisodes) {
  if (!has_bundle("reach")) GTEST_SKIP() << "no bundle at " << bundle("reach");
  configure_ompl(1, false);
  const auto planner = Planner::load(bundle("reach"));
  auto env = sim::make_environment("reach");
  const auto render = render_for(*planner);
  RunOptions o;
  o.mode = RunMode::kMpc;
  GoalOptions g;
  g.kind = GoalKind::kDset;
  int ok = 0;
  for (int i = 0; i < 50; ++i) {
    const uint64_t seed = 7 * 1000003ull + static_cast<uint64_t>(i);
    const Eigen::VectorXd goal = make_episode_goal(*env, seed, g);
    const RunResult r = run_episode(*planner, *env, render_state(*env, goal, render), o, render);
    ok += r.success;
  }
  EXPECT_GE(ok, 45) << ok << "/50 episodes reached the goal";
}

/// Closed-loop (MPC) successes of `planner` on push_cube's 12 seeded episodes of seed 7 (dset goals),
/// every plan with `plan`'s options.
int push_cube_seed7_successes(const Planner& planner, const PlanOptions& plan) {
  auto env = sim::make_environment("push_cube");
  const auto render = render_for(planner);
  GoalOptions g;
  g.kind = GoalKind::kDset;
  RunOptions o;
  o.mode = RunMode::kMpc;
  o.plan = plan;
  int ok = 0;
  for (int i = 0; i < 12; ++i) {
    const uint64_t seed = 7 * 1000003ull + static_cast<uint64_t>(i);
    const Eigen::VectorXd goal = make_episode_goal(*env, seed, g);
    ok += run_episode(planner, *env, render_state(*env, goal, render), o, render).success;
  }
  return ok;
}

// push_cube: the straight latent line moves effector and cube together and fails; the bundle's
// default CEM search through its learned latent dynamics finds pushes. Measured on these 12
// episodes (seed 7): CEM 7/12 (from the graph seed; 3/12 from the line), straight line 0/12
// (`stamo eval --env push_cube --seed 7 --episodes 12 [--search none]`).
TEST(PlanPushCube, CemSearchThroughLatentDynamicsBeatsTheStraightLineClosedLoop) {
  if (!has_bundle("push_cube")) GTEST_SKIP() << "no bundle at " << bundle("push_cube");
  configure_ompl(1, false);
  const auto planner = Planner::load(bundle("push_cube"));
  ASSERT_NE(planner->latent_predictor(), nullptr) << "the push_cube bundle has no latent_predictor part";
  ASSERT_EQ(planner->default_search(), PlanSearch::kCem);
  PlanOptions cem, none;
  cem.search = PlanSearch::kCem;
  none.search = PlanSearch::kNone;
  const int ok_cem = push_cube_seed7_successes(*planner, cem), ok_none = push_cube_seed7_successes(*planner, none);
  EXPECT_GE(ok_cem, 2) << "cem " << ok_cem << "/12";
  EXPECT_GT(ok_cem, ok_none) << "cem " << ok_cem << "/12, straight line " << ok_none << "/12";
}

// push_cube: the bundle's CEM search starts from the head's actions along the data's transition graph
// (planner.search_seed "graph"): the effector goes round the cube as the recorded pushes did, where
// the latent line moves the cube without a push. Measured on these 12 episodes (seed 7):
// graph 7/12, line 3/12 (`stamo eval --env push_cube --seed 7 --episodes 12
// --search-seed graph|line`).
TEST(PlanPushCube, GraphSeededSearchSucceedsInAtLeast5Of12ClosedLoopEpisodesAndBeatsTheLineSeed) {
  if (!has_bundle("push_cube")) GTEST_SKIP() << "no bundle at " << bundle("push_cube");
  configure_ompl(1, false);
  const auto planner = Planner::load(bundle("push_cube"));
  ASSERT_NE(planner->transitions(), nullptr) << "the push_cube bundle has no transitions part";
  ASSERT_EQ(planner->default_search_seed(), SearchSeed::kGraph);
  PlanOptions graph, line;
  graph.search_seed = SearchSeed::kGraph;
  line.search_seed = SearchSeed::kLine;
  const int ok_graph = push_cube_seed7_successes(*planner, graph), ok_line = push_cube_seed7_successes(*planner, line);
  EXPECT_GE(ok_graph, 5) << "graph " << ok_graph << "/12";
  EXPECT_GT(ok_graph, ok_line) << "graph " << ok_graph << "/12, line " << ok_line << "/12";
}

TEST(PlanBundle, HeadForAnotherEncoderIsRefusedNamingBothHashes) {
  if (!has_bundle("reach")) GTEST_SKIP() << "no bundle at " << bundle("reach");
  // Copy the bundle and change the encoder hash a head part was trained for.
  const fs::path dir = test_temp_dir() / "bundle";
  fs::copy(bundle("reach"), dir, fs::copy_options::recursive);
  std::ifstream in(dir / "manifest.json");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  in.close();
  const std::string key = "\"encoder_hash\": \"";
  const auto pos = text.find(key);
  ASSERT_NE(pos, std::string::npos) << "no part with an encoder_hash in " << dir / "manifest.json";
  text.replace(pos + key.size(), 16, "ffffffffffffffff");
  std::ofstream(dir / "manifest.json") << text;
  try {
    Planner::load(dir);
    ADD_FAILURE() << "a part for another encoder was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ffffffffffffffff"), std::string::npos) << e.what();
  }
  fs::remove_all(dir.parent_path());
}

TEST(PlanBundle, BadSearchSettingsInTheManifestAreRefusedNamingThem) {
  if (!has_bundle("push_cube")) GTEST_SKIP() << "no bundle at " << bundle("push_cube");
  auto load_with = [](const nlohmann::json& cfg) { return load_error_with_planner("push_cube", cfg); };
  std::string e = load_with({{"search", "cem"}, {"search_options", {{"sample", 5}}}});
  EXPECT_NE(e.find("unknown key 'sample'"), std::string::npos) << e;
  e = load_with({{"search", "cem"}, {"search_options", {{"horizon", 0}}}});
  EXPECT_NE(e.find("horizon"), std::string::npos) << e;
  e = load_with({{"search", "cem"}, {"search_options", {{"samples", "many"}}}});
  EXPECT_NE(e.find("search_options: DynamicsSearchOptions: 'samples' must be an integer"), std::string::npos) << e;
  e = load_with({{"search", "mppi"}});
  EXPECT_NE(e.find("unknown search 'mppi'"), std::string::npos) << e;
  EXPECT_EQ(load_with({{"search", "none"}}), "");  // a valid setting loads
}

// The manifest's refiner settings are checked when the bundle loads (RefinerOptions::validate), not
// when a plan's refinement would have been skipped for them.
TEST(PlanBundle, BadRefinerSettingsInTheManifestAreRefusedNamingThem) {
  if (!has_bundle("reach")) GTEST_SKIP() << "no bundle at " << bundle("reach");
  auto load_with = [](const nlohmann::json& cfg) { return load_error_with_planner("reach", cfg); };
  std::string e = load_with({{"refiner", {{"w_head", -1}}}});
  EXPECT_NE(e.find("refiner options: RefinerOptions: w_head must be finite and >= 0, got -1"), std::string::npos) << e;
  e = load_with({{"refiner", {{"algorithm", "cobyla"}}}});
  EXPECT_NE(e.find("unknown algorithm 'cobyla' (slsqp, mma, lbfgs)"), std::string::npos) << e;
  EXPECT_EQ(load_with({{"refiner", {{"algorithm", "slsqp"}}}}), "");  // a valid setting loads
}

// The manifest's top-level "planner" object: a key of the wrong type is named, a key nothing reads
// (here a typo of path_time_limit_s) is refused instead of silently planning with the default.
TEST(PlanBundle, BadPlannerKeysInTheManifestAreRefusedNamingThem) {
  if (!has_bundle("reach")) GTEST_SKIP() << "no bundle at " << bundle("reach");
  auto load_with = [](const nlohmann::json& cfg) { return load_error_with_planner("reach", cfg); };
  std::string e = load_with({{"path_fallback_time_limit_s", "x"}});
  EXPECT_NE(e.find("planner: 'path_fallback_time_limit_s' must be a number, not \"x\""), std::string::npos) << e;
  e = load_with({{"path_time_limit", 2}});
  EXPECT_NE(e.find("planner: unknown key 'path_time_limit' (path_time_limit_s,"), std::string::npos) << e;
  e = load_with({{"refiner", {{"w_gaol", 1}}}});
  EXPECT_NE(e.find("unknown key 'w_gaol'"), std::string::npos) << e;
  e = load_with({{"path_roadmap_join_nearest", 1}});
  EXPECT_NE(e.find("'path_roadmap_join_nearest' must be true or false"), std::string::npos) << e;
  e = load_with(nlohmann::json::array());
  EXPECT_NE(e.find("planner: expected a JSON object"), std::string::npos) << e;
  EXPECT_EQ(load_with({{"path_time_limit_s", 2}, {"refiner", {{"w_goal", 0}}}}), "");  // valid keys load
}

/// Start and goal images of episode `seed` of `env` (dset goals).
std::pair<cv::Mat, cv::Mat> episode_images(const Planner& planner, const std::string& env_name, uint64_t seed) {
  auto env = sim::make_environment(env_name);
  const auto render = render_for(planner);
  GoalOptions g;
  g.kind = GoalKind::kDset;
  const Eigen::VectorXd goal = make_episode_goal(*env, seed, g);
  return {env->render(render).clone(), render_state(*env, goal, render)};
}

// Bounded work whatever the request (issue 19 section 1), on a shipped bundle.
TEST(PlanLimits, FarApartHugeAndNonFiniteLatentsAndHugeWaypointCountsAreRefusedNamingTheLimit) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const auto planner = Planner::load(bundle("wall"));
  const auto [start, goal] = episode_images(*planner, "wall", 100 * 1000003ull);
  const LatentState z0 = planner->encoder()->encode(start), zg = planner->encoder()->encode(goal);
  LatentState far = zg, nan = zg;
  far.matrix().array() += 1e6f;
  nan.matrix()(0, 0) = std::numeric_limits<float>::quiet_NaN();
  PlanResult r = planner->plan_latent(z0, far);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("beyond the limit"), std::string::npos) << r.message;
  far = zg;
  far.matrix()(1, 0) += 100.f;  // within kMaxLatentAbs, far off the data
  r = planner->plan_latent(z0, far);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("from the nearest data latent, beyond the limit"), std::string::npos) << r.message;
  EXPECT_EQ(planner->plan_latent(z0, nan).status, PlanStatus::kInvalidInput);
  PlanOptions o;
  o.max_waypoints = 100000;
  r = planner->plan(start, goal, o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find(std::to_string(kMaxSegments)), std::string::npos) << r.message;
}

/// The wall example's plan by `path_planner` with `seed`, as bytes (status, actions, waypoints).
std::string example_plan_bytes(const Planner& planner, const std::string& path_planner, unsigned long long seed) {
  PlanOptions o;
  o.path_planner = parse_path_planner(path_planner);
  o.seed = seed;
  const PlanResult r = planner.plan(example_image("wall", "start"), example_image("wall", "goal"), o);
  std::string out = std::string(to_string(r.status)) + " " + r.message + "\n";
  out.append(reinterpret_cast<const char*>(r.actions.data()), sizeof(double) * static_cast<size_t>(r.actions.size()));
  for (const auto& w : r.waypoints)
    out.append(reinterpret_cast<const char*>(w.matrix().data()), sizeof(float) * static_cast<size_t>(w.size()));
  return out;
}

constexpr const char* kPlanSeedChildEnv = "STAMO_PLAN_SEED_CHILD_OUT";

// Issue 23 section 3: a plan depends only on its request. Two processes with different histories
// (this one planned other rrtconnect and bitstar requests first, on another OMPL global seed; the
// child plans the request first) give the same rrtconnect and bitstar plans, byte for byte.
TEST(PlanSeeding, TheSameRequestGivesTheSamePlanInTwoProcessesWithDifferentHistories) {
  if (!has_bundle("wall")) GTEST_SKIP() << "no bundle at " << bundle("wall");
  const auto planner = Planner::load(bundle("wall"));
  for (const unsigned long long s : {3ull, 4ull}) example_plan_bytes(*planner, "bitstar", s);
  for (const unsigned long long s : {5ull, 6ull}) example_plan_bytes(*planner, "rrtconnect", s);
  const std::string here = example_plan_bytes(*planner, "rrtconnect", 11) + example_plan_bytes(*planner, "bitstar", 11);
  ASSERT_EQ(here.rfind("ok ", 0), 0u) << here.substr(0, here.find('\n'));
  const fs::path file = test_temp_dir() / "child.bin";
  const std::string cmd = std::string(kPlanSeedChildEnv) + "=" + file.string() + " " +
                          fs::read_symlink("/proc/self/exe").string() +
                          " --gtest_also_run_disabled_tests"
                          " --gtest_filter=PlanSeeding.DISABLED_ChildPlansTheRequestFirst > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(file, std::ios::binary);
  const std::string there((std::istreambuf_iterator<char>(in)), {});
  ASSERT_FALSE(there.empty()) << "the child wrote nothing";
  EXPECT_TRUE(there == here) << "the other process planned another path";
  // The seed is what decides: another seed, another rrtconnect plan.
  EXPECT_NE(example_plan_bytes(*planner, "rrtconnect", 12), example_plan_bytes(*planner, "rrtconnect", 11));
}

// Not a test of its own: the child process of PlanSeeding.TheSameRequestGivesTheSamePlanInTwoProcesses...
// (a fresh process, another OMPL global seed, the request first). DISABLED_ so that neither gtest nor
// ctest runs it alone; run alone anyway, it skips.
TEST(PlanSeeding, DISABLED_ChildPlansTheRequestFirst) {
  const char* out = std::getenv(kPlanSeedChildEnv);
  if (!out) GTEST_SKIP() << "run by PlanSeeding.TheSameRequestGivesTheSamePlanInTwoProcessesWithDifferentHistories";
  configure_ompl(987654321, false);
  const auto planner = Planner::load(bundle("wall"));
  std::ofstream(out, std::ios::binary) << example_plan_bytes(*planner, "rrtconnect", 11)
                                       << example_plan_bytes(*planner, "bitstar", 11);
}

}  // namespace
}  // namespace stamo
