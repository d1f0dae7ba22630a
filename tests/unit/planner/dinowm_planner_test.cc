// Tests of the DINO-WM style CEM / gradient planner on the synthetic disc world.
#include "stamo/dinowm/dinowm_planner.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dinowm_fixtures.h"

namespace stamo {
namespace {

using testing::disc_image;
using testing::disc_step;

// Predictors are trained on first use and shared by the tests of this binary.
// ctest runs every test in its own process, so only the tests that need an
// accurate model (CEM and gradient descent reaching goals) train the planning
// predictor; the tests of the planner's mechanics (bounds, seeding, warm start,
// validation) use a briefly trained one.
std::shared_ptr<const LatentDynamics> predictor() {
  static auto p = std::make_shared<const LatentDynamics>(testing::planning_disc_predictor());
  return p;
}
std::shared_ptr<const LatentDynamics> quick_predictor() {
  static auto p = std::make_shared<const LatentDynamics>(testing::trained_disc_predictor(100));
  return p;
}

DinoWmPlanner planner() { return DinoWmPlanner(std::make_shared<testing::PooledEncoder>(), predictor()); }
DinoWmPlanner quick_planner() {
  return DinoWmPlanner(std::make_shared<testing::PooledEncoder>(), quick_predictor());
}

Eigen::Vector2d execute(Eigen::Vector2d p, const Eigen::MatrixXd& actions) {
  for (int t = 0; t < actions.rows(); ++t) p = disc_step(p, actions.row(t).transpose().cast<double>());
  return p;
}

// A smaller budget than DINO-WM's defaults (H = 5, 300 samples, top 30, 30
// iterations) to keep the tests fast: H = 3 chunks of k = 2 steps (6 steps of at
// most 0.05 per axis reach goals 0.12 away per axis), 100 samples, top 10,
// 10 iterations.
DynamicsSearchOptions small_cem() {
  DynamicsSearchOptions o;
  o.horizon = 3;
  o.samples = 100;
  o.topk = 10;
  o.iterations = 10;
  return o;
}

// This test failed (1 of 4 goals) while the planner tests used the 600-step
// predictor: CEM minimised the model's cost correctly (its plans had model cost
// 0.13-0.26, the constant plan that truly reaches the goal 0.35-0.39) but the
// model had not learned the motion yet, so its optimum was not the world's.
// With planning_disc_predictor (see there) all four trials end at most
// 0.13 x the start distance from the goal.
TEST(DinoWmPlanner, CemPlanFromImagesMovesTheDiscToTheGoal) {
  const auto pl = planner();
  int reached = 0;
  for (int trial = 0; trial < 4; ++trial) {
    // Goals about 0.17 away (the discs overlap, so the feature MSE is informative).
    const Eigen::Vector2d s(0.35 + 0.05 * trial, 0.4), g(0.47 + 0.05 * trial, 0.52);
    std::mt19937_64 rng(trial);
    DynamicsSearchInfo info;
    const PlanResult r = pl.plan(disc_image(s), disc_image(g), small_cem(), rng, &info);
    ASSERT_TRUE(r) << r.message;
    EXPECT_EQ(r.actions.rows(), 3 * 2);
    EXPECT_EQ(r.chunk, 2);
    EXPECT_EQ(info.rollouts, 100 * 10 + 1);
    EXPECT_LE(info.cost_trace.back(), info.cost_trace.front());
    const float before = (g - s).norm(), after = (g - execute(s, r.actions)).norm();
    if (after < 0.35f * before) ++reached;  // 0.35: the criterion before commit 7f68755 relaxed it
  }
  EXPECT_GE(reached, 3);
}

TEST(DinoWmPlanner, ActionsStayWithinTheBounds) {
  const auto pl = quick_planner();
  std::mt19937_64 rng(3);
  auto o = small_cem();
  o.init_std = 5.0;  // wide sampling, clipped
  const PlanResult r = pl.plan(disc_image({0.2f, 0.2f}), disc_image({0.8f, 0.8f}), o, rng);
  ASSERT_TRUE(r);
  EXPECT_LE(r.actions.maxCoeff(), testing::kDiscStep + 1e-7);
  EXPECT_GE(r.actions.minCoeff(), -testing::kDiscStep - 1e-7);
}

TEST(DinoWmPlanner, SameSeedSamePlanOtherSeedOtherPlan) {
  const auto pl = quick_planner();
  const auto s = disc_image({0.3f, 0.4f}), g = disc_image({0.6f, 0.5f});
  std::mt19937_64 a(42), b(42), c(43);
  const auto ra = pl.plan(s, g, small_cem(), a), rb = pl.plan(s, g, small_cem(), b), rc = pl.plan(s, g, small_cem(), c);
  EXPECT_EQ(ra.actions, rb.actions);
  EXPECT_NE(ra.actions, rc.actions);
}

TEST(DinoWmPlanner, GradientDescentLowersTheCostOfItsStart) {
  const auto pl = planner();
  testing::PooledEncoder enc;
  const auto fs = enc.dense_features(disc_image({0.4, 0.4})), fg = enc.dense_features(disc_image({0.52, 0.52}));
  DynamicsSearchOptions o;
  o.method = DynamicsMethod::kGd;
  o.horizon = 3;
  o.gd_steps = 60;
  std::mt19937_64 rng(1);
  DynamicsSearchInfo info;
  const auto r = pl.plan_features({fs}, fg, o, rng, &info);
  ASSERT_TRUE(r) << r.message;
  const double zero_cost = predictor()->rollout_cost({fs}, Eigen::MatrixXf::Zero(1, 12), 3, fg)[0];
  EXPECT_LT(info.cost, 0.7 * zero_cost);
  const Eigen::Vector2d g(0.52, 0.52), s(0.4, 0.4);
  EXPECT_LT((g - execute(s, r.actions)).norm(), 0.6f * (g - s).norm());
}

TEST(DinoWmPlanner, WarmStartIsUsedAsTheInitialMean) {
  const auto pl = quick_planner();
  testing::PooledEncoder enc;
  const auto fs = enc.dense_features(disc_image({0.3f, 0.3f})), fg = enc.dense_features(disc_image({0.5f, 0.5f}));
  auto o = small_cem();
  o.iterations = 1;
  o.init_std = 1e-4;  // the mean candidate dominates: the plan stays at the warm start
  Eigen::MatrixXd warm = Eigen::MatrixXd::Constant(6, 2, 0.03);
  std::mt19937_64 rng(1);
  const auto r = pl.plan_features({fs}, fg, o, rng, nullptr, &warm);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r.actions.mean(), 0.03, 1e-3);
}

TEST(DinoWmPlanner, OptionsOutOfRangeThrowNamingTheValue) {
  const auto pl = quick_planner();
  std::mt19937_64 rng(1);
  auto expect_named = [&](DynamicsSearchOptions o, const std::string& name) {
    try {
      pl.plan(disc_image({0.3f, 0.3f}), disc_image({0.5f, 0.5f}), o, rng);
      ADD_FAILURE() << "no exception for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  auto o = small_cem();
  o.horizon = 0;
  expect_named(o, "horizon");
  o = small_cem();
  o.topk = o.samples + 1;
  expect_named(o, "topk");
  o = small_cem();
  o.iterations = 0;
  expect_named(o, "iterations");
  o = small_cem();
  o.samples = 1;
  expect_named(o, "samples");
  // An unknown method or objective is refused where its name is read (manifests, flags), naming the key.
  for (const auto& [key, value] : {std::pair{"method", "mppi"}, std::pair{"objective", "first"}}) {
    DynamicsSearchOptions read = small_cem();
    try {
      from_json(nlohmann::json{{key, value}}, read);
      ADD_FAILURE() << "no exception for " << key << " " << value;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("unknown dynamics search " + std::string(key) + " '" + value + "'"),
                std::string::npos)
          << e.what();
    }
  }
  o = small_cem();
  o.objective = DynamicsObjective::kAll;
  o.objective_base = 0;
  expect_named(o, "objective_base");
}

TEST(DinoWmPlanner, AllObjectiveWeightsGrowByTheBaseAndSumToOne) {
  DynamicsSearchOptions o;
  o.horizon = 3;
  EXPECT_TRUE(o.step_weights().empty());  // "last"
  o.objective = DynamicsObjective::kAll;
  const auto w = o.step_weights();
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NEAR(w[0], 1.0 / 7, 1e-6);
  EXPECT_NEAR(w[1], 2.0 / 7, 1e-6);
  EXPECT_NEAR(w[2], 4.0 / 7, 1e-6);
  o.objective_base = 1;
  for (float x : o.step_weights()) EXPECT_NEAR(x, 1.0 / 3, 1e-6);
  const nlohmann::json j = {{"objective", "all"}, {"objective_base", 3.0}};
  DynamicsSearchOptions p;
  from_json(j, p);
  EXPECT_EQ(p.objective, DynamicsObjective::kAll);
  EXPECT_EQ(p.objective_base, 3.0);
}

TEST(DinoWmPlanner, OptionsFromJsonNameTheKeyOfAWrongTypeAndRefuseUnknownKeys) {
  auto error_of = [](const nlohmann::json& j) -> std::string {
    DynamicsSearchOptions o;
    try {
      from_json(j, o);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  std::string e = error_of({{"samples", "many"}});
  EXPECT_NE(e.find("'samples' must be an integer, not \"many\""), std::string::npos) << e;
  e = error_of({{"samples", 2.5}});
  EXPECT_NE(e.find("'samples' must be an integer, not 2.5"), std::string::npos) << e;
  e = error_of({{"init_std", true}});
  EXPECT_NE(e.find("'init_std' must be a number"), std::string::npos) << e;
  e = error_of({{"method", 3}});
  EXPECT_NE(e.find("'method' must be a string"), std::string::npos) << e;
  e = error_of({{"iteration", 3}});
  EXPECT_NE(e.find("unknown key 'iteration' (method, horizon, samples, topk, iterations"), std::string::npos) << e;
  EXPECT_NE(error_of(nlohmann::json::array()).find("expected a JSON object"), std::string::npos);
  DynamicsSearchOptions o;
  from_json({{"samples", 7}, {"init_std", 1}}, o);  // an integer is a number
  EXPECT_EQ(o.samples, 7);
  EXPECT_EQ(o.init_std, 1.0);
  EXPECT_EQ(o.topk, DynamicsSearchOptions().topk);  // a missing key keeps the default
}

// Why the "all" objective exists: with the terminal-only objective the first chunk of a plan is
// free as long as the later chunks can make up for it, so an MPC loop that executes only the first
// chunk makes little progress per replan. With "all" the predicted features after the first chunk
// count too, and the executed chunk moves towards the goal. Goals 0.2 away need all 3 chunks
// (6 steps of at most 0.05 per axis), so the progress of the first chunk is not capped by the goal.
TEST(DinoWmPlanner, AllObjectiveMakesTheFirstChunkMoveTowardsTheGoal) {
  const auto pl = planner();
  double progress_last = 0, progress_all = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::Vector2d s(0.3 + 0.05 * trial, 0.35), g(0.45 + 0.05 * trial, 0.5);
    for (const char* objective : {"last", "all"}) {
      auto o = small_cem();
      o.objective = parse_dynamics_objective(objective);
      std::mt19937_64 rng(100 + trial);
      const PlanResult r = pl.plan(disc_image(s), disc_image(g), o, rng);
      ASSERT_TRUE(r) << r.message;
      const Eigen::Vector2d after_first = execute(s, r.actions.topRows(r.chunk));
      const double progress = (g - s).norm() - (g - after_first).norm();
      (std::string(objective) == "all" ? progress_all : progress_last) += progress;
    }
  }
  // At most 2 steps x 0.05 x sqrt(2) = 0.141 per trial towards the goal.
  EXPECT_GT(progress_all, progress_last) << "all " << progress_all << ", last " << progress_last;
  EXPECT_GT(progress_all, 4 * 0.05) << progress_all;
}

TEST(DinoWmPlanner, BadImagesAndFeatureShapesAreInvalidInput) {
  const auto pl = quick_planner();
  std::mt19937_64 rng(1);
  const auto r = pl.plan(cv::Mat(), disc_image({0.5f, 0.5f}), small_cem(), rng);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("start"), std::string::npos);
  const auto r2 = pl.plan_features({MatrixRowF::Zero(10, 3)}, MatrixRowF::Zero(64, 3), small_cem(), rng);
  EXPECT_EQ(r2.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r2.message.find("10x3"), std::string::npos) << r2.message;
}

TEST(DinoWmPlanner, EncoderWithOtherDenseShapeIsRefusedNamingBothShapes) {
  struct Other : testing::PooledEncoder {
    EncoderInfo info() const override {
      auto i = PooledEncoder::info();
      i.dense_tokens = 16;
      i.dense_dim = 64;
      return i;
    }
  };
  try {
    DinoWmPlanner(std::make_shared<Other>(), quick_predictor());
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("16x64"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64x3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stamo
