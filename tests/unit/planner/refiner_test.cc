#include "stamo/optimize/refiner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <nlohmann/json.hpp>

#include "stamo/models/action_head.h"
#include "synthetic.h"

namespace stamo {
namespace {

// A 4-chunk x 4-step plan in a synthetic world, with a ridge head and a ridge
// forward model fitted on the same data.
struct Fixture {
  std::shared_ptr<ForwardModel> model;
  std::unique_ptr<LinearHead> head;
  RefineProblem problem;

  explicit Fixture(double head_scale = 3.0, int chunks = 4, int k = 4) {
    testing::SyntheticWorld world(2, 8, 1e-3, 21);
    TupleOptions o;
    o.horizon = k;
    o.with_state = true;
    const Tuples fit = make_tuples(world.episodes(30, 30, 1), o), val = make_tuples(world.episodes(8, 30, 2), o);
    ForwardModelSpec fs;
    fs.tokens = 2;
    fs.dim = 8;
    fs.chunk = k;
    fs.action_dim = 2;
    model = ForwardModel::fit(fit, val, fs);
    HeadSpec hs;
    hs.tokens = 2;
    hs.dim = 8;
    hs.input_dim = 32;
    hs.chunk = k;
    hs.action_dim = 2;
    hs.with_state = true;
    head = LinearHead::fit(fit, val, hs);

    const Eigen::Vector2d s0(0.1, -0.2), sg(0.5, 0.3);
    auto latent = [&](const Eigen::Vector2d& s) {
      return LatentState::from_flat((world.map * s + world.offset).cast<float>(), 2, 8);
    };
    problem.waypoints = interpolate(latent(s0), latent(sg), chunks);
    problem.chunk = k;
    problem.head_actions.resize(chunks * k, 2);
    for (int i = 0; i < chunks; ++i)
      problem.head_actions.middleRows(i * k, k) =
          head_scale * head->predict(problem.waypoints[i], problem.waypoints[i + 1] - problem.waypoints[i]);
    problem.action_low = Eigen::Vector2d(-0.05, -0.05);
    problem.action_high = Eigen::Vector2d(0.05, 0.05);
  }
};

bool within(const Eigen::MatrixXd& a, const RefineProblem& p) {
  for (Eigen::Index t = 0; t < a.rows(); ++t)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      if (a(t, j) < p.action_low[j] || a(t, j) > p.action_high[j]) return false;
  return true;
}

TEST(RefinerTest, RefinedActionsAreWithinBoundsAndLowerTheObjectiveForEveryAlgorithm) {
  Fixture f;
  for (const std::string algo : {"slsqp", "mma", "lbfgs"}) {
    RefinerOptions o;
    o.algorithm = parse_refiner_algorithm(algo);
    o.max_time_ms = 0;
    o.max_eval = 500;
    Refiner refiner(f.model, o);
    const RefineResult r = refiner.refine(f.problem);
    ASSERT_EQ(r.actions.rows(), 16) << algo;
    EXPECT_TRUE(within(r.actions, f.problem)) << algo;
    EXPECT_TRUE(r.actions.allFinite()) << algo;
    EXPECT_LT(r.objective, 0.9 * r.initial_objective) << algo << " " << r.termination;
    EXPECT_LT(r.goal_term, r.initial_goal_term) << algo;
    EXPECT_NEAR(r.objective, refiner.objective(f.problem, r.actions), 1e-12) << algo;
    // The head's actions (clipped into the bounds) are the starting point: never worse than that.
    Eigen::MatrixXd clipped = f.problem.head_actions;
    for (Eigen::Index t = 0; t < clipped.rows(); ++t)
      for (int j = 0; j < 2; ++j) clipped(t, j) = std::clamp(clipped(t, j), -0.05, 0.05);
    EXPECT_NEAR(r.initial_objective, refiner.objective(f.problem, clipped), 1e-12) << algo;
  }
}

TEST(RefinerTest, PerStepNormLimitHolds) {
  Fixture f;
  for (const std::string algo : {"slsqp", "mma"}) {
    RefinerOptions o;
    o.algorithm = parse_refiner_algorithm(algo);
    o.max_step_norm = 0.03;
    o.max_time_ms = 0;
    const RefineResult r = Refiner(f.model, o).refine(f.problem);
    EXPECT_TRUE(r.feasible) << algo;
    EXPECT_TRUE(within(r.actions, f.problem)) << algo;
    EXPECT_LE(r.actions.rowwise().norm().maxCoeff(), 0.03 * (1 + 1e-6)) << algo;
    EXPECT_LE(r.objective, r.initial_objective) << algo;
  }
  RefinerOptions lb;
  lb.algorithm = RefinerAlgorithm::kLbfgs;
  lb.max_step_norm = 0.03;
  EXPECT_THROW(Refiner(f.model, lb).refine(f.problem), std::invalid_argument);
}

TEST(RefinerTest, AnalyticGradientMatchesFiniteDifferences) {
  Fixture f;
  RefinerOptions o;
  o.w_smooth = 0.7;
  o.w_goal = 2.0;
  Refiner refiner(f.model, o);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Eigen::MatrixXd a(16, 2);
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] = u(rng);
  Eigen::MatrixXd g;
  refiner.objective(f.problem, a, &g);
  const double h = 1e-7;
  double worst = 0, scale = g.cwiseAbs().maxCoeff();
  for (Eigen::Index t = 0; t < a.rows(); ++t)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      Eigen::MatrixXd ap = a, am = a;
      ap(t, j) += h;
      am(t, j) -= h;
      const double fd = (refiner.objective(f.problem, ap) - refiner.objective(f.problem, am)) / (2 * h);
      worst = std::max(worst, std::abs(fd - g(t, j)));
    }
  EXPECT_LT(worst, 1e-5 * std::max(1.0, scale)) << "max |fd - analytic| " << worst << ", |g| " << scale;
}

TEST(RefinerTest, WithoutAForwardModelTheResultSmoothsTheHeadActions) {
  Fixture f(1.0);
  RefinerOptions o;
  o.w_smooth = 5.0;
  const RefineResult r = Refiner(nullptr, o).refine(f.problem);
  EXPECT_EQ(r.goal_term, 0.0);
  EXPECT_LT(r.smooth_term, r.initial_objective);
  EXPECT_LE(r.objective, r.initial_objective);
}

TEST(RefinerTest, BadInputThrowsInvalidArgument) {
  Fixture f;
  Refiner refiner(f.model);
  RefineProblem p = f.problem;
  p.waypoints[1].matrix()(0, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(refiner.refine(p), std::invalid_argument);
  p = f.problem;
  p.head_actions.conservativeResize(15, 2);
  EXPECT_THROW(refiner.refine(p), std::invalid_argument);
  p = f.problem;
  p.head_actions(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(refiner.refine(p), std::invalid_argument);
  p = f.problem;
  p.waypoints = std::vector<LatentState>(5, LatentState(2, 7));
  EXPECT_THROW(refiner.refine(p), std::invalid_argument);  // forward model expects 2 x 8
  p = f.problem;
  p.action_low[0] = 1.0;  // low > high
  EXPECT_THROW(refiner.refine(p), std::invalid_argument);
  EXPECT_THROW(parse_refiner_algorithm("cobyla"), std::invalid_argument);
  EXPECT_THROW(nlohmann::json::parse(R"({"algorithm": "cobyla"})").get<RefinerOptions>(), std::invalid_argument);
  RefinerOptions bad;
  bad.w_head = -1;
  EXPECT_THROW(Refiner(f.model, bad).refine(f.problem), std::invalid_argument);
}

TEST(RefinerTest, OptionsRoundTripThroughJsonAndUnknownKeysAreRefused) {
  RefinerOptions o;
  o.algorithm = RefinerAlgorithm::kSlsqp;
  o.w_goal = 3.5;
  o.max_step_norm = 0.2;
  o.max_eval = 42;
  const nlohmann::json j = o;
  const RefinerOptions back = j.get<RefinerOptions>();
  EXPECT_EQ(back.algorithm, RefinerAlgorithm::kSlsqp);
  EXPECT_EQ(j["algorithm"], "slsqp");  // by name, never by number
  EXPECT_DOUBLE_EQ(back.w_goal, 3.5);
  EXPECT_DOUBLE_EQ(back.max_step_norm, 0.2);
  EXPECT_EQ(back.max_eval, 42);
  EXPECT_THROW(nlohmann::json({{"w_gaol", 1.0}}).get<RefinerOptions>(), std::invalid_argument);
  EXPECT_THROW(nlohmann::json({{"w_goal", "high"}}).get<RefinerOptions>(), std::invalid_argument);
}

TEST(RefinerTest, EveryAlgorithmLowersTheObjectiveOfATypicalPlan) {
  // 4 chunks x 4 steps x 2 dims, default options (MMA, evaluation budget). Times are printed
  // for information only: speed is measured by tests/bench/planner_bench, not asserted here.
  Fixture f;
  RefinerOptions o;
  Refiner refiner(f.model, o);
  std::vector<double> ms;
  int evals = 0;
  const std::clock_t c0 = std::clock();
  for (int i = 0; i < 30; ++i) {
    const RefineResult r = refiner.refine(f.problem);
    ms.push_back(r.time_ms);
    evals = r.evaluations;
    if (i == 0) std::printf("%s objective %.4f (initial %.4f)\n", std::string(to_string(o.algorithm)).c_str(), r.objective, r.initial_objective);
    ASSERT_LT(r.objective, r.initial_objective) << r.termination << " after " << r.evaluations << " evaluations, " << r.time_ms << " ms";
  }
  const double cpu_ms = 1000.0 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC / 30;
  std::sort(ms.begin(), ms.end());
  std::printf("refine 16x2, %s: mean CPU time %.3f ms per refine\n", std::string(to_string(o.algorithm)).c_str(), cpu_ms);
  std::printf("refine 16x2, %s: p50 %.3f ms, max %.3f ms, %d evaluations\n", std::string(to_string(o.algorithm)).c_str(), ms[ms.size() / 2],
              ms.back(), evals);
  for (const std::string algo : {"slsqp", "lbfgs"}) {
    RefinerOptions oa = o;
    oa.algorithm = parse_refiner_algorithm(algo);
    Refiner ra(f.model, oa);
    const std::clock_t c1 = std::clock();
    RefineResult r;
    for (int i = 0; i < 30; ++i) r = ra.refine(f.problem);
    std::printf("refine 16x2, %s: mean CPU time %.3f ms, %d evaluations, objective %.4f (the default run above)\n",
                algo.c_str(), 1000.0 * static_cast<double>(std::clock() - c1) / CLOCKS_PER_SEC / 30,
                r.evaluations, r.objective);
    EXPECT_LT(r.objective, r.initial_objective) << algo << ": " << r.termination;
  }
}

TEST(RefinerTest, AGenerousDeadlineLeavesTheResultBitIdentical) {
  Fixture f(3.0, 64, 4);
  const Refiner refiner(f.model, RefinerOptions{});
  const RefineResult a = refiner.refine(f.problem), b = refiner.refine(f.problem, Deadline::after_ms(600e3));
  EXPECT_FALSE(b.deadline_exceeded);
  EXPECT_EQ(a.termination, b.termination);
  EXPECT_EQ(a.evaluations, b.evaluations);
  EXPECT_TRUE(a.actions == b.actions);
}

}  // namespace
}  // namespace stamo
