#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/models/action_head.h"
#include "stamo/models/tuples.h"

namespace stamo {

/// The activation of the MLP head's hidden layers. Its name is the spelling of the head file.
enum class MlpActivation {
  kGelu,  ///< "gelu": the exact GELU (erf)
  kRelu,  ///< "relu"
};
/// "gelu", "relu".
std::string_view to_string(MlpActivation activation);
/// Inverse of to_string; throws std::invalid_argument "unknown activation 'x' (gelu, relu)" (x printable()).
MlpActivation parse_mlp_activation(std::string_view name);
/// JSON spelling: the name; reading parses it (std::invalid_argument as parse_mlp_activation, or for a
/// non-string).
void to_json(nlohmann::json& j, MlpActivation v);
void from_json(const nlohmann::json& j, MlpActivation& v);

/// Training options of the MLP head (libtorch, Adam, early stopping).
struct MlpOptions {
  int hidden = 256;                  ///< width of each hidden layer
  int layers = 2;                    ///< hidden layers
  MlpActivation activation = MlpActivation::kGelu;  ///< of the hidden layers
  double learning_rate = 1e-3;
  double weight_decay = 1e-5;
  int batch = 256;
  int max_epochs = 300;
  int patience = 20;                 ///< epochs without validation improvement before stopping
  double max_seconds = 120;          ///< wall-clock budget of one fit (0: none)
  int threads = 2;                   ///< at::set_num_threads during training
  uint64_t seed = 0;                 ///< weights init and batch order
  /// Throws std::invalid_argument naming the first bad field and its value (hidden in [1, 65536],
  /// layers in [1, 64], activation kGelu or kRelu, learning_rate finite and > 0, weight_decay finite
  /// and >= 0, batch, max_epochs and patience >= 1, max_seconds finite and >= 0, threads >= 0).
  void validate() const;
};

/// Small MLP head: standardised input -> hidden layers -> standardised chunk.
/// Trained with libtorch; inference runs on exported weights with Eigen
/// (float), a few microseconds per chunk, no torch state, thread-safe.
class MlpHead : public ActionHead {
 public:
  /// First bytes of a saved MLP head file.
  static constexpr const char* kMagic = "STAMOMLP1\n";

  /// One dense layer: y = w x + b (w is out x in).
  struct Layer {
    Eigen::MatrixXf w;
    Eigen::VectorXf b;
  };

  /// Throws std::invalid_argument for an activation other than kGelu / kRelu or layer shapes that do
  /// not fit `spec`.
  MlpHead(HeadSpec spec, MlpActivation activation, Eigen::VectorXf in_mean, Eigen::VectorXf in_std,
          Eigen::VectorXf out_mean, Eigen::VectorXf out_std, std::vector<Layer> layers);

  /// Trains on `fit`, early-stopping on `val` (keeps the best epoch's
  /// weights). Throws std::invalid_argument on shapes that do not match spec.
  static std::unique_ptr<MlpHead> fit(const Tuples& fit, const Tuples& val, HeadSpec spec,
                                      const MlpOptions& options = {});
  static std::unique_ptr<MlpHead> load(const std::filesystem::path& path);

  std::string kind() const override { return "mlp"; }
  const HeadSpec& spec() const override { return spec_; }
  Eigen::MatrixXd predict_rows(const Eigen::MatrixXd& inputs) const override;
  void save(const std::filesystem::path& path) const override;
  void set_test_mse(double mse) { spec_.test_mse = mse; }

  /// Validation MSE per action element of the kept epoch, and epochs run.
  double validation_mse() const { return val_mse_; }
  int epochs() const { return epochs_; }

 private:
  HeadSpec spec_;
  MlpActivation activation_;
  Eigen::VectorXf in_mean_, in_std_, out_mean_, out_std_;
  std::vector<Layer> layers_;
  double val_mse_ = 0;
  int epochs_ = 0;
};

}  // namespace stamo
