#include "stamo/models/ridge.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

namespace stamo {
namespace {

void make_linear(int n, const Eigen::MatrixXd& w, const Eigen::VectorXd& c, double noise,
                 uint64_t seed, Eigen::MatrixXd* x, Eigen::MatrixXd* y) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  x->resize(n, w.cols());
  for (Eigen::Index i = 0; i < x->size(); ++i) x->data()[i] = 3.0 * n01(rng) + 1.0;
  *y = ((*x) * w.transpose()).rowwise() + c.transpose();
  for (Eigen::Index i = 0; i < y->size(); ++i) y->data()[i] += noise * n01(rng);
}

TEST(RidgeTest, RecoversAKnownLinearMapWithBias) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd w(3, 5);
  for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = n01(rng);
  Eigen::VectorXd c(3);
  c << 0.5, -1.0, 2.0;
  Eigen::MatrixXd x, y, xv, yv;
  make_linear(400, w, c, 0.01, 1, &x, &y);
  make_linear(100, w, c, 0.01, 2, &xv, &yv);
  RidgeRegression r;
  r.fit(x, y, xv, yv);
  EXPECT_LT((r.weights() - w).cwiseAbs().maxCoeff(), 5e-3);
  EXPECT_LT((r.bias() - c).cwiseAbs().maxCoeff(), 2e-2);
  EXPECT_LT(r.validation_mse(), 2e-4);  // noise variance is 1e-4
  EXPECT_EQ(r.lambda_curve().size(), RidgeOptions{}.lambdas.size());
}

TEST(RidgeTest, ValidationPicksStrongerRegularisationForNoisyData) {
  // 60 samples, 40 features, only 2 informative: heavy noise wants a large lambda.
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(1, 40);
  w(0, 0) = 1;
  w(0, 1) = -1;
  Eigen::MatrixXd x, y, xv, yv;
  make_linear(60, w, Eigen::VectorXd::Zero(1), 3.0, 3, &x, &y);
  make_linear(500, w, Eigen::VectorXd::Zero(1), 3.0, 4, &xv, &yv);
  RidgeRegression r;
  r.fit(x, y, xv, yv);
  EXPECT_GT(r.lambda(), 1e-3);
  RidgeRegression unreg;
  unreg.fit_fixed(x, y, 1e-9);
  EXPECT_LT(mean_squared_error(r.predict(xv), yv), mean_squared_error(unreg.predict(xv), yv));
}

TEST(RidgeTest, JsonRoundTripGivesIdenticalPredictions) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Random(2, 4);
  Eigen::MatrixXd x, y;
  make_linear(50, w, Eigen::VectorXd::Ones(2), 0.1, 5, &x, &y);
  RidgeRegression r;
  r.fit_fixed(x, y, 0.01);
  const RidgeRegression back = RidgeRegression::from_json(nlohmann::json::parse(r.to_json().dump()));
  EXPECT_LT((back.predict(x) - r.predict(x)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RidgeTest, ConstantFeatureDoesNotBreakStandardisation) {
  Eigen::MatrixXd x(30, 2), y(30, 1);
  for (int i = 0; i < 30; ++i) {
    x(i, 0) = i;
    x(i, 1) = 4.0;
    y(i, 0) = 2.0 * i + 1;
  }
  RidgeRegression r;
  r.fit_fixed(x, y, 1e-8);
  EXPECT_TRUE(r.weights().allFinite());
  EXPECT_NEAR(r.predict_one(Eigen::Vector2d(10, 4))[0], 21.0, 1e-4);
}

TEST(RidgeTest, BadInputThrowsInvalidArgument) {
  RidgeRegression r;
  Eigen::MatrixXd x = Eigen::MatrixXd::Ones(10, 3), y = Eigen::MatrixXd::Ones(9, 1);
  EXPECT_THROW(r.fit_fixed(x, y, 1.0), std::invalid_argument);
  y = Eigen::MatrixXd::Ones(10, 1);
  x(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(r.fit_fixed(x, y, 1.0), std::invalid_argument);
  x(0, 0) = 1;
  EXPECT_THROW(r.fit_fixed(x, y, -1.0), std::invalid_argument);
  r.fit_fixed(x, y, 1.0);
  EXPECT_THROW(r.predict(Eigen::MatrixXd::Ones(2, 4)), std::invalid_argument);
  EXPECT_THROW(RidgeRegression::from_json(nlohmann::json{{"input_dim", 2}}), std::runtime_error);
}

// More features than samples (a real StaMo export's dense features): fit() solves in the sample
// dimension; its weights for each lambda equal the direct solve of (X'X/n + lambda I) w = X'y/n.
TEST(RidgeTest, MoreFeaturesThanSamplesFitsAsTheDirectSolve) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd w(2, 300);
  for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = n01(rng) / 10;
  const Eigen::VectorXd c = Eigen::VectorXd::Constant(2, 0.3);
  Eigen::MatrixXd x, y, xv, yv;
  make_linear(80, w, c, 0.1, 3, &x, &y);
  make_linear(40, w, c, 0.1, 4, &xv, &yv);
  for (const double lambda : {1e-3, 0.1, 10.0}) {
    RidgeOptions o;
    o.lambdas = {lambda};
    RidgeRegression dual, direct;
    dual.fit(x, y, xv, yv, o);
    direct.fit_fixed(x, y, lambda, o.standardize);
    EXPECT_LT((dual.weights() - direct.weights()).cwiseAbs().maxCoeff(), 1e-8 * (1 + direct.weights().cwiseAbs().maxCoeff()))
        << "lambda " << lambda;
    EXPECT_LT((dual.bias() - direct.bias()).cwiseAbs().maxCoeff(), 1e-8) << "lambda " << lambda;
  }
}

}  // namespace
}  // namespace stamo
