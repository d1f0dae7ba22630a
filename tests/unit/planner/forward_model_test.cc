#include "stamo/models/forward_model.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "synthetic.h"

namespace stamo {
namespace {

ForwardModelSpec spec(int tokens, int dim, int k) {
  ForwardModelSpec s;
  s.tokens = tokens;
  s.dim = dim;
  s.chunk = k;
  s.action_dim = 2;
  s.encoder_hash = "synthetic";
  return s;
}

TEST(ForwardModelTest, PredictsTheLatentMotionOfAChunkOnHeldOutData) {
  // dz = M * sum(actions): affine in the actions, so ridge should be near exact.
  testing::SyntheticWorld world(2, 8, 1e-3, 21);
  TupleOptions o;
  o.horizon = 4;
  o.with_state = true;
  const Tuples fit = make_tuples(world.episodes(40, 30, 1), o);
  const Tuples val = make_tuples(world.episodes(10, 30, 2), o);
  const Tuples test = make_tuples(world.episodes(10, 30, 3), o);
  auto fm = ForwardModel::fit(fit, val, spec(2, 8, 4));
  const Eigen::MatrixXd truth = test.inputs.leftCols(16);
  const double mse = mean_squared_error(fm->predict_tuples(test), truth);
  const double var = (truth.rowwise() - truth.colwise().mean()).squaredNorm() / truth.size();
  EXPECT_LT(mse, 0.01 * var) << "mse " << mse << " motion variance " << var;
  EXPECT_GT(fm->spec().motion_scale2, 0);
  // The action jacobian is M repeated once per step of the chunk.
  const Eigen::MatrixXd b = fm->action_jacobian();
  ASSERT_EQ(b.rows(), 16);
  ASSERT_EQ(b.cols(), 8);
  for (int t = 0; t < 4; ++t) EXPECT_LT((b.middleCols(2 * t, 2) - world.map).cwiseAbs().maxCoeff(), 0.05);
}

TEST(ForwardModelTest, ActionJacobianMatchesFiniteDifferences) {
  testing::SyntheticWorld world(2, 4, 0.01, 3);
  TupleOptions o;
  o.horizon = 2;
  o.with_state = true;
  const Tuples fit = make_tuples(world.episodes(20, 20, 1), o), val = make_tuples(world.episodes(5, 20, 2), o);
  auto fm = ForwardModel::fit(fit, val, spec(2, 4, 2));
  const Eigen::VectorXd z = fit.inputs.row(3).tail(8).transpose();
  Eigen::VectorXd a = fit.targets.row(3).transpose();
  const Eigen::MatrixXd b = fm->action_jacobian();
  const double h = 1e-6;
  for (int i = 0; i < a.size(); ++i) {
    Eigen::VectorXd ap = a, am = a;
    ap[i] += h;
    am[i] -= h;
    const Eigen::VectorXd fd = (fm->predict_flat(z, ap) - fm->predict_flat(z, am)) / (2 * h);
    EXPECT_LT((fd - b.col(i)).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(ForwardModelTest, SaveLoadRoundTripAndBadInput) {
  testing::SyntheticWorld world(2, 4, 0.01, 3);
  TupleOptions o;
  o.horizon = 2;
  o.with_state = true;
  const Tuples fit = make_tuples(world.episodes(20, 20, 1), o), val = make_tuples(world.episodes(5, 20, 2), o);
  auto fm = ForwardModel::fit(fit, val, spec(2, 4, 2));
  const auto path = std::filesystem::temp_directory_path() / ("stamo_forward_" + std::to_string(::getpid()) + ".json");
  fm->save(path);
  auto back = ForwardModel::load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back->spec().encoder_hash, "synthetic");
  EXPECT_DOUBLE_EQ(back->spec().motion_scale2, fm->spec().motion_scale2);
  EXPECT_LT((back->predict_tuples(val) - fm->predict_tuples(val)).cwiseAbs().maxCoeff(), 1e-12);

  const LatentState z(2, 4);
  EXPECT_THROW(fm->predict(LatentState(2, 5), Eigen::MatrixXd::Zero(2, 2)), std::invalid_argument);
  EXPECT_THROW(fm->predict(z, Eigen::MatrixXd::Zero(3, 2)), std::invalid_argument);
  Eigen::MatrixXd nan_chunk = Eigen::MatrixXd::Zero(2, 2);
  nan_chunk(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fm->predict(z, nan_chunk), std::invalid_argument);
  TupleOptions no_state = o;
  no_state.with_state = false;
  EXPECT_THROW(ForwardModel::fit(make_tuples(world.episodes(5, 20, 1), no_state), val, spec(2, 4, 2)),
               std::invalid_argument);
  EXPECT_THROW(ForwardModel::load("/nonexistent/forward.json"), std::runtime_error);
}

}  // namespace
}  // namespace stamo
