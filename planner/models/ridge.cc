#include "stamo/models/ridge.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace stamo {
namespace {

std::string shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + "x" + std::to_string(m.cols());
}

void check_xy(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, const char* what) {
  if (x.rows() == 0 || x.cols() == 0 || y.cols() == 0)
    throw std::invalid_argument(std::string("ridge: empty ") + what + " data (x " + shape(x) +
                                ", y " + shape(y) + ")");
  if (x.rows() != y.rows())
    throw std::invalid_argument(std::string("ridge: ") + what + " x has " + shape(x) + " but y " +
                                shape(y) + " (rows must match)");
  if (!x.allFinite() || !y.allFinite())
    throw std::invalid_argument(std::string("ridge: non-finite values in ") + what + " data");
}

struct Standardised {
  Eigen::RowVectorXd mean, sd;
};

Standardised standardise_stats(const Eigen::MatrixXd& x, bool standardize) {
  Standardised s;
  const auto n = static_cast<double>(x.rows());
  s.mean = x.colwise().mean();
  if (!standardize) {
    s.sd = Eigen::RowVectorXd::Ones(x.cols());
    return s;
  }
  s.sd = ((x.rowwise() - s.mean).array().square().colwise().sum() / n).sqrt().matrix();
  for (Eigen::Index j = 0; j < s.sd.size(); ++j)
    if (!(s.sd[j] > 1e-12)) s.sd[j] = 1.0;  // constant feature: leave it centred only
  return s;
}

}  // namespace

double mean_squared_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    throw std::invalid_argument("mean_squared_error: shapes differ (" + shape(a) + " vs " +
                                shape(b) + ")");
  if (a.size() == 0) return std::numeric_limits<double>::quiet_NaN();
  return (a - b).squaredNorm() / static_cast<double>(a.size());
}

void RidgeOptions::validate() const {
  if (lambdas.empty()) throw std::invalid_argument("RidgeOptions: lambdas must not be empty");
  for (size_t i = 0; i < lambdas.size(); ++i)
    if (!(lambdas[i] >= 0) || !std::isfinite(lambdas[i]))
      throw std::invalid_argument("RidgeOptions: lambdas[" + std::to_string(i) + "] must be finite and >= 0, got " +
                                  std::to_string(lambdas[i]));
}

void RidgeRegression::fit(const Eigen::MatrixXd& x_train, const Eigen::MatrixXd& y_train,
                          const Eigen::MatrixXd& x_val, const Eigen::MatrixXd& y_val,
                          const RidgeOptions& options) {
  check_xy(x_train, y_train, "training");
  check_xy(x_val, y_val, "validation");
  if (x_val.cols() != x_train.cols() || y_val.cols() != y_train.cols())
    throw std::invalid_argument("ridge: validation shapes x " + shape(x_val) + ", y " +
                                shape(y_val) + " do not match training x " + shape(x_train) +
                                ", y " + shape(y_train));
  options.validate();

  const double n = static_cast<double>(x_train.rows());
  const Standardised st = standardise_stats(x_train, options.standardize);
  const Eigen::MatrixXd xs =
      (x_train.rowwise() - st.mean).array().rowwise() / st.sd.array();
  const Eigen::RowVectorXd ymean = y_train.colwise().mean();
  const Eigen::MatrixXd yc = y_train.rowwise() - ymean;

  // The eigenvectors v and eigenvalues s of the F x F gram X'X / n. With more features than samples
  // (a real StaMo export's dense features: F = 6144 against a few hundred samples) they come from
  // the N x N kernel XX' / n instead: its eigenpairs (u, s) with s > 0 give gram's as v = X'u /
  // sqrt(n s), and gram's other directions are null ones, where q is 0 (O(N^3) instead of O(F^3)).
  Eigen::MatrixXd v;
  Eigen::VectorXd s;
  if (xs.cols() > xs.rows()) {
    const Eigen::MatrixXd kernel = (xs * xs.transpose()) / n;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(kernel);
    const Eigen::VectorXd ks = eig.eigenvalues().cwiseMax(0.0);
    const double floor = 1e-12 * std::max(1.0, ks.maxCoeff());
    std::vector<Eigen::Index> keep;
    for (Eigen::Index i = 0; i < ks.size(); ++i)
      if (ks[i] > floor) keep.push_back(i);
    v.resize(xs.cols(), static_cast<Eigen::Index>(keep.size()));
    s.resize(static_cast<Eigen::Index>(keep.size()));
    for (size_t c = 0; c < keep.size(); ++c) {
      const Eigen::Index i = keep[c];
      s[static_cast<Eigen::Index>(c)] = ks[i];
      v.col(static_cast<Eigen::Index>(c)) = xs.transpose() * eig.eigenvectors().col(i) / std::sqrt(n * ks[i]);
    }
  } else {
    const Eigen::MatrixXd gram = (xs.transpose() * xs) / n;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
    v = eig.eigenvectors();
    s = eig.eigenvalues().cwiseMax(0.0);
  }
  const Eigen::MatrixXd q = v.transpose() * (xs.transpose() * yc / n);  // F x out
  const Eigen::MatrixXd xvs =
      (x_val.rowwise() - st.mean).array().rowwise() / st.sd.array();
  const Eigen::MatrixXd p = xvs * v;  // Nv x F

  curve_.clear();
  double best = std::numeric_limits<double>::infinity();
  double best_lambda = options.lambdas.front();
  for (double lambda : options.lambdas) {
    Eigen::VectorXd inv = (s.array() + lambda).inverse();
    for (Eigen::Index i = 0; i < inv.size(); ++i)
      if (!std::isfinite(inv[i])) inv[i] = 0.0;  // lambda 0 on a null direction
    const Eigen::MatrixXd pred = (p * inv.asDiagonal() * q).rowwise() + ymean;
    const double mse = mean_squared_error(pred, y_val);
    curve_.push_back(mse);
    if (mse < best) {
      best = mse;
      best_lambda = lambda;
    }
  }
  Eigen::VectorXd inv = (s.array() + best_lambda).inverse();
  for (Eigen::Index i = 0; i < inv.size(); ++i)
    if (!std::isfinite(inv[i])) inv[i] = 0.0;
  const Eigen::MatrixXd ws = v * inv.asDiagonal() * q;  // F x out, standardised inputs
  weights_ = (ws.array().colwise() / st.sd.transpose().array()).matrix().transpose();
  bias_ = ymean.transpose() - weights_ * st.mean.transpose();
  lambda_ = best_lambda;
  val_mse_ = best;
}

void RidgeRegression::fit_fixed(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                double lambda, bool standardize) {
  check_xy(x, y, "training");
  if (!(lambda >= 0) || !std::isfinite(lambda))
    throw std::invalid_argument("ridge: bad lambda " + std::to_string(lambda));
  const double n = static_cast<double>(x.rows());
  const Standardised st = standardise_stats(x, standardize);
  const Eigen::MatrixXd xs = (x.rowwise() - st.mean).array().rowwise() / st.sd.array();
  const Eigen::RowVectorXd ymean = y.colwise().mean();
  const Eigen::MatrixXd yc = y.rowwise() - ymean;
  Eigen::MatrixXd gram = (xs.transpose() * xs) / n;
  gram.diagonal().array() += lambda;
  const Eigen::MatrixXd ws = gram.ldlt().solve(xs.transpose() * yc / n);
  weights_ = (ws.array().colwise() / st.sd.transpose().array()).matrix().transpose();
  bias_ = ymean.transpose() - weights_ * st.mean.transpose();
  lambda_ = lambda;
  val_mse_ = std::numeric_limits<double>::quiet_NaN();
  curve_.clear();
}

Eigen::MatrixXd RidgeRegression::predict(const Eigen::MatrixXd& x) const {
  if (!fitted()) throw std::logic_error("ridge: predict before fit");
  if (x.cols() != weights_.cols())
    throw std::invalid_argument("ridge: input has " + std::to_string(x.cols()) +
                                " features, the model expects " + std::to_string(weights_.cols()));
  return (x * weights_.transpose()).rowwise() + bias_.transpose();
}

Eigen::VectorXd RidgeRegression::predict_one(const Eigen::VectorXd& x) const {
  if (!fitted()) throw std::logic_error("ridge: predict before fit");
  if (x.size() != weights_.cols())
    throw std::invalid_argument("ridge: input has " + std::to_string(x.size()) +
                                " features, the model expects " + std::to_string(weights_.cols()));
  return weights_ * x + bias_;
}

nlohmann::json RidgeRegression::to_json() const {
  nlohmann::json j;
  j["input_dim"] = input_dim();
  j["output_dim"] = output_dim();
  j["lambda"] = lambda_;
  j["validation_mse"] = std::isfinite(val_mse_) ? nlohmann::json(val_mse_) : nlohmann::json();
  std::vector<double> w(weights_.size());
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      w.data(), weights_.rows(), weights_.cols()) = weights_;
  j["weights_row_major"] = w;
  j["bias"] = std::vector<double>(bias_.data(), bias_.data() + bias_.size());
  return j;
}

RidgeRegression RidgeRegression::from_json(const nlohmann::json& j) {
  RidgeRegression r;
  try {
    const int in = j.at("input_dim").get<int>();
    const int out = j.at("output_dim").get<int>();
    const auto w = j.at("weights_row_major").get<std::vector<double>>();
    const auto b = j.at("bias").get<std::vector<double>>();
    if (in <= 0 || out <= 0 || w.size() != static_cast<size_t>(in) * out ||
        b.size() != static_cast<size_t>(out))
      throw std::runtime_error("ridge: weights of " + std::to_string(w.size()) + " values and bias of " +
                               std::to_string(b.size()) + " do not fit " + std::to_string(out) + "x" +
                               std::to_string(in));
    r.weights_ = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.data(), out, in);
    r.bias_ = Eigen::Map<const Eigen::VectorXd>(b.data(), out);
    r.lambda_ = j.value("lambda", 0.0);
    r.val_mse_ = j.contains("validation_mse") && j["validation_mse"].is_number()
                     ? j["validation_mse"].get<double>()
                     : std::numeric_limits<double>::quiet_NaN();
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("ridge: malformed model JSON: ") + e.what());
  }
  if (!r.weights_.allFinite() || !r.bias_.allFinite())
    throw std::runtime_error("ridge: non-finite weights in model JSON");
  return r;
}

}  // namespace stamo
