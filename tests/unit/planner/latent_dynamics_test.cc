// Tests of the DINO-WM style dynamics predictor on the synthetic disc world.
#include "stamo/models/latent_dynamics.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dinowm_fixtures.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

using testing::disc_episodes;
using testing::disc_predictor_options;

const LatentDynamics& trained() {
  static LatentDynamics p = testing::trained_disc_predictor();
  return p;
}

TEST(LatentDynamics, LearnsDiscDynamicsFarBetterThanCopyingTheLastFrame) {
  const auto valid = disc_episodes(10, 30, 99);  // other seed: held-out episodes
  const PredictorEval ev = evaluate_predictor(trained(), valid, 5);
  EXPECT_GT(ev.one_step_samples, 100);
  EXPECT_GT(ev.multi_step_samples, 50);
  // Measured (600 steps, seed 5, disc radius 12 px): one step 0.158 vs copy 0.245; five steps 0.99 vs 1.31.
  EXPECT_LT(ev.one_step_mse, 0.9 * ev.one_step_copy_mse) << ev.one_step_mse << " vs " << ev.one_step_copy_mse;
  EXPECT_LT(ev.multi_step_mse, ev.multi_step_copy_mse) << ev.multi_step_mse << " vs " << ev.multi_step_copy_mse;
}

TEST(LatentDynamics, UntrainedPredictorStartsAsCopyLastFrame) {
  LatentDynamics p(disc_predictor_options(), 1);
  const auto ep = disc_episodes(1, 10, 3)[0];
  const auto out = p.predict({{ep.features[0]}}, {MatrixRowF(ep.actions.topRows(2))});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR((out[0] - ep.features[0]).norm(), 0.0, 1e-5);
}

TEST(LatentDynamics, SaveAndLoadGiveIdenticalPredictionsAndMetadata) {
  const auto dir = test_temp_dir();
  LatentDynamics p = testing::trained_disc_predictor(50);
  p.set_encoder_hash("0123456789abcdef");
  p.save(dir);
  ASSERT_TRUE(std::filesystem::exists(dir / kPredictorFile));
  const auto q = LatentDynamics::load(dir);
  EXPECT_EQ(q->encoder_hash(), "0123456789abcdef");
  EXPECT_EQ(q->options().frameskip, 2);
  EXPECT_EQ(q->parameter_count(), p.parameter_count());
  EXPECT_FLOAT_EQ(q->action_high()[0], testing::kDiscStep);
  const auto ep = disc_episodes(1, 10, 4)[0];
  const MatrixRowF chunk = ep.actions.topRows(2);
  const auto a = p.predict({{ep.features[0]}}, {chunk});
  const auto b = q->predict({{ep.features[0]}}, {chunk});
  EXPECT_NEAR((a[0] - b[0]).norm(), 0.0, 1e-6);
  std::filesystem::remove_all(dir);
}

TEST(LatentDynamics, BatchedRolloutCostEqualsOneByOne) {
  const auto& p = trained();
  const auto ep = disc_episodes(1, 30, 8)[0];
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> u(-testing::kDiscStep, testing::kDiscStep);
  const int H = 3, D = H * 2 * 2;
  Eigen::MatrixXf plans(7, D);
  for (int i = 0; i < plans.size(); ++i) plans(i) = u(rng);
  const Eigen::VectorXf batched = p.rollout_cost({ep.features[0]}, plans, H, ep.features[20]);
  for (int s = 0; s < plans.rows(); ++s) {
    const Eigen::VectorXf one = p.rollout_cost({ep.features[0]}, plans.row(s), H, ep.features[20]);
    EXPECT_NEAR(batched[s], one[0], 1e-5 * (1 + std::abs(one[0])));
    const MatrixRowF fin = p.rollout({ep.features[0]}, plans.row(s), H);
    EXPECT_NEAR(p.feature_mse(fin, ep.features[20]), one[0], 1e-4 * (1 + std::abs(one[0])));
  }
}

TEST(LatentDynamics, CostGradientMatchesFiniteDifferences) {
  const auto& p = trained();
  const auto ep = disc_episodes(1, 30, 9)[0];
  const int H = 2, D = H * 4;
  Eigen::RowVectorXf plan(D);
  for (int i = 0; i < D; ++i) plan[i] = 0.01f * ((i % 3) - 1);
  Eigen::RowVectorXf g;
  const double c = p.rollout_cost_grad({ep.features[0]}, plan, H, ep.features[10], &g);
  ASSERT_EQ(g.size(), D);
  EXPECT_GT(g.norm(), 0.f);
  const float h = 2e-3f;
  for (int i = 0; i < D; ++i) {
    Eigen::RowVectorXf up = plan, dn = plan;
    up[i] += h;
    dn[i] -= h;
    const double fd = (p.rollout_cost({ep.features[0]}, up, H, ep.features[10])[0] -
                       p.rollout_cost({ep.features[0]}, dn, H, ep.features[10])[0]) / (2 * h);
    EXPECT_NEAR(g[i], fd, 0.05 * std::abs(fd) + 0.05 * g.norm() / std::sqrt(D)) << "element " << i;
  }
  EXPECT_GT(c, 0);
}

// The "all" objective: the cost with per-chunk weights is the weighted sum of the MSE of the
// features after each chunk (the rollout of the plan's first i chunks) to the goal; its gradient
// matches finite differences; weights of the wrong length are refused.
TEST(LatentDynamics, WeightedObjectiveIsTheWeightedSumOverChunks) {
  const auto& p = trained();
  const auto ep = disc_episodes(1, 30, 11)[0];
  const int H = 3, ka = 4;
  Eigen::RowVectorXf plan(H * ka);
  for (int i = 0; i < plan.size(); ++i) plan[i] = 0.02f * ((i % 5) - 2);
  const std::vector<float> w = {0.2f, 0.3f, 0.5f};
  double expected = 0;
  for (int i = 0; i < H; ++i) {
    const MatrixRowF fi = p.rollout({ep.features[0]}, plan.head((i + 1) * ka), i + 1);
    expected += w[i] * p.feature_mse(fi, ep.features[12]);
  }
  const double got = p.rollout_cost({ep.features[0]}, plan, H, ep.features[12], w)[0];
  EXPECT_NEAR(got, expected, 1e-4 * (1 + expected));
  // Last-only weights give the "last" cost.
  EXPECT_NEAR(p.rollout_cost({ep.features[0]}, plan, H, ep.features[12], {0.f, 0.f, 1.f})[0],
              p.rollout_cost({ep.features[0]}, plan, H, ep.features[12])[0], 1e-6);
  Eigen::RowVectorXf g;
  const double c = p.rollout_cost_grad({ep.features[0]}, plan, H, ep.features[12], &g, w);
  EXPECT_NEAR(c, got, 1e-5 * (1 + got));
  const float h = 2e-3f;
  for (int i = 0; i < plan.size(); i += 3) {
    Eigen::RowVectorXf up = plan, dn = plan;
    up[i] += h;
    dn[i] -= h;
    const double fd = (p.rollout_cost({ep.features[0]}, up, H, ep.features[12], w)[0] -
                       p.rollout_cost({ep.features[0]}, dn, H, ep.features[12], w)[0]) / (2 * h);
    EXPECT_NEAR(g[i], fd, 0.05 * std::abs(fd) + 0.05 * g.norm() / std::sqrt(plan.size())) << "element " << i;
  }
  try {
    p.rollout_cost({ep.features[0]}, plan, H, ep.features[12], {0.5f, 0.5f});
    ADD_FAILURE() << "no exception for 2 weights and 3 chunks";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2 objective weights for 3 chunks"), std::string::npos) << e.what();
  }
}

TEST(LatentDynamics, HistoryThreeTrainsAndBeatsCopyLast) {
  LatentDynamics p = testing::trained_disc_predictor(300, 2, 3);
  EXPECT_EQ(p.options().history, 3);
  const PredictorEval ev = evaluate_predictor(p, disc_episodes(6, 30, 77), 3);
  EXPECT_LT(ev.one_step_mse, 0.95 * ev.one_step_copy_mse) << ev.one_step_mse << " vs " << ev.one_step_copy_mse;
  // Planning from a single frame pads the history: it still works.
  const auto ep = disc_episodes(1, 30, 8)[0];
  const Eigen::VectorXf c = p.rollout_cost({ep.features[0]}, Eigen::MatrixXf::Zero(2, 3 * 4), 3, ep.features[5]);
  EXPECT_TRUE(c.allFinite());
}

TEST(LatentDynamics, FeaturesOfAnotherShapeAreRefusedNamingTheShapes) {
  const auto& p = trained();
  MatrixRowF wrong = MatrixRowF::Zero(16, 3);
  try {
    p.predict({{wrong}}, {MatrixRowF::Zero(2, 2)});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("16x3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64x3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(p.rollout_cost({MatrixRowF::Zero(64, 3)}, Eigen::MatrixXf::Zero(1, 5), 2, MatrixRowF::Zero(64, 3)),
               std::invalid_argument);
}

TEST(LatentDynamics, MissingOrForeignFileIsRefusedNamingTheFile) {
  const auto dir = test_temp_dir();
  try {
    LatentDynamics::load(dir);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("predictor.pt"), std::string::npos) << e.what();
  }
  { std::ofstream(dir / "predictor.pt") << "not a torch archive"; }
  try {
    LatentDynamics::load(dir / "predictor.pt");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("predictor.pt"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(LatentDynamics, OptionsOutOfRangeThrowNamingTheValue) {
  auto o = disc_predictor_options();
  o.heads = 5;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("heads"), std::string::npos);
  }
  o = disc_predictor_options();
  o.frameskip = 0;
  EXPECT_THROW(LatentDynamics(o, 0), std::invalid_argument);
  PredictorTrainOptions t;
  t.steps = 0;
  LatentDynamics p(disc_predictor_options(), 0);
  EXPECT_THROW(train_predictor(p, disc_episodes(2, 10, 1), t), std::invalid_argument);
  t.steps = 10;
  EXPECT_THROW(train_predictor(p, disc_episodes(2, 2, 1), t), std::invalid_argument);  // too short for k = 2
}

}  // namespace
}  // namespace stamo
