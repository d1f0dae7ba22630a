#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <vector>

namespace stamo {

/// Options of a ridge fit.
struct RidgeOptions {
  /// Candidate regularisation strengths, on the scale of the standardised
  /// mean Gram matrix (X^T X / N + lambda I). The one with the lowest
  /// validation MSE is kept.
  std::vector<double> lambdas = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1, 3, 10, 100};
  bool standardize = true;  ///< per-feature mean/std standardisation of the inputs
  /// Throws std::invalid_argument naming the first bad field and its value (lambdas not empty, each
  /// finite and >= 0).
  void validate() const;
};

/// Multi-output ridge regression Y ~ A x + c, solved in closed form (Eigen).
/// Inputs are standardised per feature (mean/std stored); the intercept is
/// not regularised. Rows are samples.
class RidgeRegression {
 public:
  RidgeRegression() = default;

  /// Fits on (x_train, y_train) for every lambda of `options` and keeps the one
  /// with the lowest MSE on (x_val, y_val). Throws std::invalid_argument on
  /// mismatched shapes, empty or non-finite data.
  void fit(const Eigen::MatrixXd& x_train, const Eigen::MatrixXd& y_train,
           const Eigen::MatrixXd& x_val, const Eigen::MatrixXd& y_val,
           const RidgeOptions& options = {});
  /// Fits with one fixed lambda (no validation split).
  void fit_fixed(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, double lambda,
                 bool standardize = true);

  bool fitted() const { return weights_.size() > 0; }
  int input_dim() const { return static_cast<int>(weights_.cols()); }
  int output_dim() const { return static_cast<int>(weights_.rows()); }
  /// Predictions, one row per row of x (N x output_dim).
  Eigen::MatrixXd predict(const Eigen::MatrixXd& x) const;
  /// Prediction for one input vector.
  Eigen::VectorXd predict_one(const Eigen::VectorXd& x) const;
  /// The fitted map in raw (unstandardised) units: y = weights() x + bias().
  const Eigen::MatrixXd& weights() const { return weights_; }
  const Eigen::VectorXd& bias() const { return bias_; }
  double lambda() const { return lambda_; }
  /// Validation MSE (per output element) of the chosen lambda; NaN after fit_fixed.
  double validation_mse() const { return val_mse_; }
  /// Validation MSE for each candidate lambda (same order as the options).
  const std::vector<double>& lambda_curve() const { return curve_; }

  /// Serialisation (weights as nested arrays).
  nlohmann::json to_json() const;
  static RidgeRegression from_json(const nlohmann::json& j);

 private:
  Eigen::MatrixXd weights_;  // out x in, raw units
  Eigen::VectorXd bias_;
  double lambda_ = 0;
  double val_mse_ = 0;
  std::vector<double> curve_;
};

/// Mean squared error per element between two equally shaped matrices.
double mean_squared_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

}  // namespace stamo
