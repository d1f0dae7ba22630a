#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

#include "stamo/latent/latent_state.h"
#include "stamo/models/ridge.h"
#include "stamo/models/tuples.h"

namespace stamo {

/// Shape and provenance of a forward model.
struct ForwardModelSpec {
  int tokens = 0, dim = 0;   ///< latent T x D
  int chunk = 0;             ///< k
  int action_dim = 0;        ///< a
  bool use_state = true;     ///< input [z, a] (true) or [a] only
  std::string encoder_hash;  ///< EncoderInfo::hash it was trained for ("" = any)
  /// Mean squared norm of one chunk's latent motion in the training data
  /// (the refiner's unit for the goal mismatch).
  double motion_scale2 = 1.0;
  /// Held-out MSE per latent element (NaN if unknown).
  double test_mse = std::numeric_limits<double>::quiet_NaN();
};

/// Forward model: (z_n, action chunk A, k x a) -> predicted latent motion
/// dz = z_{n+k} - z_n, ridge on [z, a, 1]. Because the map is affine, the
/// gradient with respect to the actions is a constant matrix. Const methods
/// are thread-safe.
class ForwardModel {
 public:
  ForwardModel(ForwardModelSpec spec, RidgeRegression ridge);

  /// Fits from tuples made WITH state (TupleOptions::with_state = true, so
  /// inputs are [dz, z]); lambda chosen on `val`. spec.tokens/dim/chunk/
  /// action_dim must match the tuples (throws std::invalid_argument).
  static std::unique_ptr<ForwardModel> fit(const Tuples& fit, const Tuples& val,
                                           ForwardModelSpec spec, const RidgeOptions& options = {});
  static std::unique_ptr<ForwardModel> load(const std::filesystem::path& path);
  /// Writes JSON atomically.
  void save(const std::filesystem::path& path) const;

  const ForwardModelSpec& spec() const { return spec_; }
  void set_test_mse(double mse) { spec_.test_mse = mse; }
  int latent_size() const { return spec_.tokens * spec_.dim; }
  int chunk_size() const { return spec_.chunk * spec_.action_dim; }

  /// Predicted motion for a chunk (k x a, row per step). Throws
  /// std::invalid_argument on shape mismatch or non-finite input.
  LatentState predict(const LatentState& z, const Eigen::MatrixXd& chunk) const;
  /// Same on flat vectors: z (T*D), a (k*a, step after step) -> dz (T*D). No checks beyond sizes.
  Eigen::VectorXd predict_flat(const Eigen::VectorXd& z, const Eigen::VectorXd& a) const;
  /// Batch on tuples made with state: rows [dz, z] -> predicted dz rows (uses targets as actions).
  Eigen::MatrixXd predict_tuples(const Tuples& t) const;
  /// d dz / d a: (T*D) x (k*a), constant.
  Eigen::MatrixXd action_jacobian() const;
  /// d dz / d z: (T*D) x (T*D) (zero if !use_state).
  Eigen::MatrixXd state_jacobian() const;
  const RidgeRegression& ridge() const { return ridge_; }

 private:
  ForwardModelSpec spec_;
  RidgeRegression ridge_;
};

}  // namespace stamo
