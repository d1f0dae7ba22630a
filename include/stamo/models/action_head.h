#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "stamo/latent/latent_state.h"
#include "stamo/models/ridge.h"
#include "stamo/models/tuples.h"

namespace stamo {

/// What a head maps: input width, chunk shape, and the encoder it was trained for.
struct HeadSpec {
  int tokens = 0;           ///< T of the latent (0: generic features)
  int dim = 0;              ///< D of the latent
  int input_dim = 0;        ///< width of one input row ([dz] or [dz, z], flat)
  int chunk = 0;            ///< k: actions per chunk
  int action_dim = 0;       ///< a
  bool with_state = false;  ///< input is [dz, z] rather than dz
  std::string encoder_hash; ///< EncoderInfo::hash the head was trained on ("" = any)
  /// Held-out MSE per action element measured at training (NaN if unknown).
  double test_mse = std::numeric_limits<double>::quiet_NaN();
};
nlohmann::json to_json(const HeadSpec& spec);
HeadSpec head_spec_from_json(const nlohmann::json& j);

/// Maps a latent motion dz = z(n+k) - z(n) (optionally with z(n)) to the k x a
/// action chunk that produced it. Const methods are thread-safe.
class ActionHead {
 public:
  virtual ~ActionHead() = default;
  /// "linear" or "mlp".
  virtual std::string kind() const = 0;
  virtual const HeadSpec& spec() const = 0;
  /// Rows of inputs (N x spec().input_dim) to rows of flat chunks (N x k*a,
  /// step after step). Throws std::invalid_argument on a width mismatch.
  virtual Eigen::MatrixXd predict_rows(const Eigen::MatrixXd& inputs) const = 0;
  /// One chunk (k x a, row per step) for the motion dz starting at z (z is
  /// used only if spec().with_state). Throws std::invalid_argument if a shape
  /// differs from spec() or a value is not finite.
  Eigen::MatrixXd predict(const LatentState& z, const LatentState& dz) const;
  /// Writes the head to `path` atomically (linear: JSON; mlp: binary).
  virtual void save(const std::filesystem::path& path) const = 0;
};

/// Loads a head saved by LinearHead::save or MlpHead::save (kind from the
/// file's content). Throws std::runtime_error naming the file if it is
/// missing, truncated or of an unknown kind.
std::unique_ptr<ActionHead> load_action_head(const std::filesystem::path& path);

/// Ridge head: the chunk is an affine function of the (standardised) input;
/// lambda chosen on a validation split.
class LinearHead : public ActionHead {
 public:
  LinearHead(HeadSpec spec, RidgeRegression ridge);
  /// Fits on `fit`, choosing lambda on `val`. spec.input_dim and the chunk
  /// width must match the tuples (throws std::invalid_argument otherwise).
  static std::unique_ptr<LinearHead> fit(const Tuples& fit, const Tuples& val, HeadSpec spec,
                                         const RidgeOptions& options = {});
  static std::unique_ptr<LinearHead> load(const std::filesystem::path& path);

  std::string kind() const override { return "linear"; }
  const HeadSpec& spec() const override { return spec_; }
  Eigen::MatrixXd predict_rows(const Eigen::MatrixXd& inputs) const override;
  void save(const std::filesystem::path& path) const override;
  const RidgeRegression& ridge() const { return ridge_; }
  void set_test_mse(double mse) { spec_.test_mse = mse; }

 private:
  HeadSpec spec_;
  RidgeRegression ridge_;
};

/// Reads a whole file; throws std::runtime_error naming it if unreadable.
std::string read_file(const std::filesystem::path& path);

}  // namespace stamo
