#include "stamo/eval/runner.h"
#include "stamo/eval/episode_planner.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "planner_world.h"
#include "stamo/path/manifold.h"
#include "stamo/planner/planner.h"

namespace stamo {
namespace {

using namespace stamo::testing;

std::unique_ptr<Planner> world_planner() {
  const Embedding e;
  PlannerParts p;
  p.encoder = std::make_shared<DotEncoder>(e);
  p.linear_head = std::make_shared<PlaneHead>(e, 2);
  std::mt19937_64 rng(3);
  p.manifold = std::make_shared<LatentManifold>(
      LatentManifold::build(wall_latents(e), ManifoldOptions{}, rng, 2, 0.05));
  p.action_low = Eigen::Vector2d::Constant(-0.03);
  p.action_high = Eigen::Vector2d::Constant(0.03);
  p.chunk = 2;
  p.motion_length = 0.05;
  p.path.time_limit_s = 5;
  return std::make_unique<Planner>(p);
}

TEST(Runner, ClosedLoopWithOmplCrossesTheWallAndStraightLineDoesNot) {
  const auto planner = world_planner();
  PointWorld env;
  env.reset(0);
  env.set_goal(Eigen::Vector2d(0.8, 0.3));
  const cv::Mat goal = draw_world(0.8, 0.3);
  RunOptions o;
  o.mode = RunMode::kMpc;
  o.replan_every = 2;
  o.plan.max_waypoints = 64;
  o.plan.refine = false;
  const RunResult ok = run_episode(*planner, env, goal, o);
  EXPECT_TRUE(ok.success) << ok.message << " final distance " << ok.final_distance;
  EXPECT_GT(ok.plans, 1);
  EXPECT_GT(ok.ompl_plans, 0);

  env.reset(0);
  o.plan.path_planner = PathPlanner::kNone;
  const RunResult blocked = run_episode(*planner, env, goal, o);
  EXPECT_FALSE(blocked.success);
  EXPECT_EQ(blocked.steps, env.max_episode_steps());
}

TEST(Runner, OpenLoopPlansOnceAndExecutesThePlan) {
  const auto planner = world_planner();
  PointWorld env;
  env.reset(0);
  env.set_goal(Eigen::Vector2d(0.3, 0.7));
  RunOptions o;
  o.mode = RunMode::kOpen;
  const RunResult r = run_episode(*planner, env, draw_world(0.3, 0.7), o);
  EXPECT_EQ(r.plans, 1);
  EXPECT_TRUE(r.success) << r.message << " final distance " << r.final_distance;
}

TEST(Runner, BadModeThrows) {
  const auto planner = world_planner();
  PointWorld env;
  env.reset(0);
  RunOptions o;
  o.mode = static_cast<RunMode>(7);
  EXPECT_THROW(run_episode(*planner, env, draw_world(0.3, 0.7), o), std::invalid_argument);
}

TEST(Runner, ModeAndGoalNamesParseOnlyTheirNames) {
  const auto message = [](auto parse, const char* name) {
    try {
      (void)parse(name);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(message(parse_run_mode, "closed"), "unknown mode 'closed' (open, mpc)");
  EXPECT_EQ(message(parse_goal_kind, "uniform"), "unknown goals 'uniform' (dset, random)");
  for (const RunMode m : {RunMode::kOpen, RunMode::kMpc}) EXPECT_EQ(parse_run_mode(to_string(m)), m);
  for (const GoalKind k : {GoalKind::kDset, GoalKind::kRandom}) EXPECT_EQ(parse_goal_kind(to_string(k)), k);
  EXPECT_EQ(nlohmann::json(RunMode::kOpen), "open") << "reports spell the mode by name";
  EXPECT_EQ(nlohmann::json("mpc").get<RunMode>(), RunMode::kMpc);
  EXPECT_THROW((void)nlohmann::json(1).get<RunMode>(), std::invalid_argument);
}

TEST(RunOptions, ValidateRefusesBadBudgetsGoalsAndPlanOptions) {
  EXPECT_NO_THROW(RunOptions{}.validate());
  RunOptions r;
  r.max_steps = -1;
  EXPECT_THROW(r.validate(), std::invalid_argument);
  r = {};
  r.plan.min_waypoints = 0;
  EXPECT_THROW(r.validate(), std::invalid_argument);
  StamoEpisodeOptions se;
  se.plan = r.plan;
  EXPECT_THROW(se.validate(), std::invalid_argument);
  EXPECT_NO_THROW(GoalOptions{}.validate());
  GoalOptions g;
  g.expert_noise = -0.5;
  EXPECT_THROW(g.validate(), std::invalid_argument);
  g = {};
  g.segment_steps = -3;
  EXPECT_THROW(g.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
