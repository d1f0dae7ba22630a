#include "stamo/models/action_head.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "stamo/common/atomic_file.h"
#include "stamo/models/mlp_head.h"
#include "synthetic.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("stamo_heads_" + name + "_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

HeadSpec spec_for(const Tuples& t, int tokens, int dim, int k, bool with_state) {
  HeadSpec s;
  s.tokens = tokens;
  s.dim = dim;
  s.input_dim = static_cast<int>(t.inputs.cols());
  s.chunk = k;
  s.action_dim = static_cast<int>(t.targets.cols()) / k;
  s.with_state = with_state;
  s.encoder_hash = "synthetic";
  return s;
}

double mean_action_mse(const Tuples& train, const Tuples& test) {
  const Eigen::RowVectorXd mean = train.targets.colwise().mean();
  return (test.targets.rowwise() - mean).squaredNorm() / static_cast<double>(test.targets.size());
}

TEST(TuplesTest, PairsFramesKApartWithTheActionsBetweenThem) {
  EpisodeFeatures ep;
  ep.features.resize(5, 1);
  ep.actions.resize(5, 1);
  for (int t = 0; t < 5; ++t) {
    ep.features(t, 0) = static_cast<float>(t * t);
    ep.actions(t, 0) = static_cast<float>(10 + t);
  }
  TupleOptions o;
  o.horizon = 2;
  o.with_state = true;
  const Tuples t = make_tuples({ep}, o);
  ASSERT_EQ(t.rows(), 3);  // n = 0, 1, 2 (n + k <= T - 1)
  EXPECT_EQ(t.inputs(1, 0), 9.0 - 1.0);  // f(3) - f(1)
  EXPECT_EQ(t.inputs(1, 1), 1.0);        // f(1)
  EXPECT_EQ(t.targets(1, 0), 11.0);      // a(1)
  EXPECT_EQ(t.targets(1, 1), 12.0);      // a(2)
  o.max_tuples = 2;
  EXPECT_EQ(make_tuples({ep}, o).rows(), 2);
  o.horizon = 0;
  EXPECT_THROW(make_tuples({ep}, o), std::invalid_argument);
}

TEST(LinearHeadTest, RecoversTheInverseOfAKnownLinearMotionMap) {
  // k = 1: dz = M a + noise, so the action is a linear function of the motion.
  testing::SyntheticWorld world(2, 8, 1e-3, 11);
  const auto train_eps = world.episodes(40, 30, 1);
  const auto val_eps = world.episodes(10, 30, 2);
  const auto test_eps = world.episodes(10, 30, 3);
  TupleOptions o;
  o.horizon = 1;
  const Tuples fit = make_tuples(train_eps, o), val = make_tuples(val_eps, o), test = make_tuples(test_eps, o);
  auto head = LinearHead::fit(fit, val, spec_for(fit, 2, 8, 1, false));
  const double mse = mean_squared_error(head->predict_rows(test.inputs), test.targets);
  const double floor = mean_action_mse(fit, test);
  EXPECT_LT(mse, 0.01 * floor) << "mse " << mse << " mean-action floor " << floor;
  // The fitted map, composed with M, is the identity on actions.
  const Eigen::MatrixXd composed = head->ridge().weights() * world.map;
  EXPECT_LT((composed - Eigen::MatrixXd::Identity(2, 2)).cwiseAbs().maxCoeff(), 0.02);
}

TEST(LinearHeadTest, PredictsChunksFromLatentStatesAndRejectsBadShapes) {
  testing::SyntheticWorld world(2, 4, 0.0, 5);
  TupleOptions o;
  o.horizon = 3;
  o.with_state = true;
  const Tuples fit = make_tuples(world.episodes(20, 20, 1), o), val = make_tuples(world.episodes(5, 20, 2), o);
  auto head = LinearHead::fit(fit, val, spec_for(fit, 2, 4, 3, true));
  const LatentState z = LatentState::from_flat(fit.inputs.row(0).tail(8).transpose().cast<float>(), 2, 4);
  const LatentState dz = LatentState::from_flat(fit.inputs.row(0).head(8).transpose().cast<float>(), 2, 4);
  const Eigen::MatrixXd chunk = head->predict(z, dz);
  ASSERT_EQ(chunk.rows(), 3);
  ASSERT_EQ(chunk.cols(), 2);
  const Eigen::MatrixXd row = head->predict_rows(fit.inputs.topRows(1));
  EXPECT_NEAR(chunk(2, 1), row(0, 5), 1e-9);
  EXPECT_THROW(head->predict(z, LatentState(2, 5)), std::invalid_argument);
  LatentState bad = dz;
  bad.matrix()(0, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(head->predict(z, bad), std::invalid_argument);
}

TEST(LinearHeadTest, SaveLoadRoundTripKeepsPredictionsAndSpec) {
  testing::SyntheticWorld world(2, 4, 0.01, 5);
  TupleOptions o;
  o.horizon = 2;
  const Tuples fit = make_tuples(world.episodes(10, 20, 1), o), val = make_tuples(world.episodes(4, 20, 2), o);
  auto head = LinearHead::fit(fit, val, spec_for(fit, 2, 4, 2, false));
  head->set_test_mse(0.25);
  const fs::path dir = temp_dir("linear");
  head->save(dir / "head_linear.json");
  auto back = load_action_head(dir / "head_linear.json");
  EXPECT_EQ(back->kind(), "linear");
  EXPECT_EQ(back->spec().encoder_hash, "synthetic");
  EXPECT_DOUBLE_EQ(back->spec().test_mse, 0.25);
  EXPECT_LT((back->predict_rows(val.inputs) - head->predict_rows(val.inputs)).cwiseAbs().maxCoeff(), 1e-12);
  fs::remove_all(dir);
}

TEST(ActionHeadLoadTest, TruncatedOrForeignFilesAreRefusedNamingTheFile) {
  const fs::path dir = temp_dir("bad");
  EXPECT_THROW(load_action_head(dir / "missing.json"), std::runtime_error);
  {
    std::ofstream(dir / "foreign.bin") << "hello";
  }
  try {
    load_action_head(dir / "foreign.bin");
    FAIL() << "expected a throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("foreign.bin"), std::string::npos);
  }
  {
    std::ofstream(dir / "trunc.json") << "{\"kind\": \"linear\", \"spec\": {";
  }
  EXPECT_THROW(load_action_head(dir / "trunc.json"), std::runtime_error);
  fs::remove_all(dir);
}

TEST(MlpHeadTest, LearnsANonlinearMapTheRidgeHeadCannot) {
  // Actions depend on |dz| nonlinearly: a = sin(3 x0) * x1-like map.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  auto make = [&](int n) {
    Tuples t;
    t.inputs.resize(n, 2);
    t.targets.resize(n, 1);
    for (int i = 0; i < n; ++i) {
      t.inputs(i, 0) = u(rng);
      t.inputs(i, 1) = u(rng);
      t.targets(i, 0) = std::sin(3 * t.inputs(i, 0)) * t.inputs(i, 1);
    }
    return t;
  };
  const Tuples fit = make(3000), val = make(500), test = make(500);
  HeadSpec spec;
  spec.input_dim = 2;
  spec.chunk = 1;
  spec.action_dim = 1;
  MlpOptions mo;
  mo.hidden = 64;
  mo.max_epochs = 150;
  mo.seed = 1;
  auto mlp = MlpHead::fit(fit, val, spec, mo);
  auto lin = LinearHead::fit(fit, val, spec);
  const double mse_mlp = mean_squared_error(mlp->predict_rows(test.inputs), test.targets);
  const double mse_lin = mean_squared_error(lin->predict_rows(test.inputs), test.targets);
  EXPECT_LT(mse_mlp, 0.2 * mse_lin) << "mlp " << mse_mlp << " linear " << mse_lin;
  EXPECT_GT(mlp->epochs(), 0);

  // Save/load gives the same predictions (Eigen inference on exported weights).
  const fs::path dir = temp_dir("mlp");
  mlp->save(dir / "head_mlp.bin");
  auto back = load_action_head(dir / "head_mlp.bin");
  EXPECT_EQ(back->kind(), "mlp");
  EXPECT_LT((back->predict_rows(test.inputs) - mlp->predict_rows(test.inputs)).cwiseAbs().maxCoeff(), 1e-9);
  // A truncated copy is refused.
  const std::string bytes = read_file(dir / "head_mlp.bin");
  write_file_atomic(dir / "cut.bin", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(load_action_head(dir / "cut.bin"), std::runtime_error);
  fs::remove_all(dir);
}

TEST(MlpHeadTest, SameSeedGivesTheSameHead) {
  testing::SyntheticWorld world(2, 4, 0.01, 5);
  TupleOptions o;
  o.horizon = 2;
  const Tuples fit = make_tuples(world.episodes(10, 20, 1), o), val = make_tuples(world.episodes(4, 20, 2), o);
  MlpOptions mo;
  mo.hidden = 32;
  mo.max_epochs = 5;
  mo.seed = 9;
  auto a = MlpHead::fit(fit, val, spec_for(fit, 2, 4, 2, false), mo);
  auto b = MlpHead::fit(fit, val, spec_for(fit, 2, 4, 2, false), mo);
  EXPECT_LT((a->predict_rows(val.inputs) - b->predict_rows(val.inputs)).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace
}  // namespace stamo
