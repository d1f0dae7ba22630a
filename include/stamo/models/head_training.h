#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace stamo {

/// How train_bundle_heads fits a bundle's action heads and forward model.
struct HeadTrainingOptions {
  int horizon = 4;          ///< chunk length k: actions per latent motion (>= 1)
  bool with_state = false;  ///< head input [dz, z] instead of dz
  uint64_t seed = 0;        ///< seed of the MLP head
  int max_epochs = 300;     ///< MLP epochs at most (early stopping)
  double max_seconds = 300; ///< MLP training time budget
  int threads = 2;          ///< torch threads for MLP training
  std::string obs_key;      ///< image dataset under obs/ ("": the camera's)
  bool dry_run = false;     ///< fit and report, write nothing into the bundle

  /// Throws std::invalid_argument naming the first bad field and its value.
  void validate() const;
};

/// Held-out error of one fitted model (MSE per action element, raw action units squared).
struct HeadFitReport {
  double test_mse = 0;
  std::vector<double> per_dim;  ///< MSE per action dimension, averaged over the k steps of a chunk
  double seconds = 0;           ///< fitting time
};

/// What train_bundle_heads fitted, measured on the dataset's held-out episodes, and wrote.
struct HeadTrainingReport {
  long fit_tuples = 0, validation_tuples = 0, test_tuples = 0;
  int input_dim = 0, chunk = 0, action_dim = 0;
  double mean_action_mse = 0;                  ///< the floor: predicting the mean training action
  std::vector<double> mean_action_mse_per_dim;
  HeadFitReport linear, mlp;
  double linear_lambda = 0;  ///< ridge penalty chosen on the validation tuples
  int mlp_epochs = 0;
  double forward_test_mse = 0;         ///< forward model: MSE per latent element
  double forward_motion_variance = 0;  ///< variance of the true latent motion (R^2 = 1 - mse / variance)
  double forward_lambda = 0;
  std::string default_head;            ///< "mlp" or "linear": the one with the lower held-out MSE
  bool written = false;                ///< the bundle was changed (not a dry run)
  std::vector<std::string> files;      ///< file names written: linear head, MLP head, forward model
  double seconds = 0;                  ///< whole call
};

/// Fits the linear and MLP action heads and the forward model of the bundle in `bundle` on
/// the training episodes of the dataset `data` (every tenth training episode validates),
/// measures them on its held-out episodes and, unless `options.dry_run`, writes them into the
/// bundle in one all-or-nothing BundleUpdate (parts "head_linear", "head_mlp", "forward",
/// replacing those it has; the default head is the better one held out; the manifest gets the
/// dataset's action space if it had none, and chunk = horizon). Throws std::invalid_argument
/// for bad options, an unreadable bundle or dataset, a dataset for another environment or
/// action dimension, or one too small; std::runtime_error on I/O while writing or an encoder
/// that changed meanwhile.
/// `progress(done, total)` after each episode encoded. Deterministic for a seed up to the
/// MLP's multi-threaded float reductions.
HeadTrainingReport train_bundle_heads(const std::filesystem::path& bundle, const std::filesystem::path& data,
                                      const HeadTrainingOptions& options,
                                      const std::function<void(int, int)>& progress = {});

}  // namespace stamo
