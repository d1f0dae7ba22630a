#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/latent/encoder.h"

namespace stamo {

/// The order of the colour channels a TorchScript encoder expects. Its name is the spelling of
/// the sidecar's "channel_order".
enum class ChannelOrder {
  kRgb,  ///< "rgb"
  kBgr,  ///< "bgr"
};
/// "rgb", "bgr".
std::string_view to_string(ChannelOrder order);
/// Inverse of to_string; throws std::invalid_argument "unknown channel order 'x' (rgb, bgr)" (x
/// escaped, cut).
ChannelOrder parse_channel_order(std::string_view name);

/// The JSON sidecar of a TorchScript encoder (`<model>.pt.json` by default):
///
///     {"width": 224, "height": 224, "channel_order": "rgb",
///      "scale": 0.00392156862745098,
///      "mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225],
///      "output_shape": [1, 2, 1024],
///      "dense_method": "dense_features", "dense_shape": [1, 256, 384]}
///
/// The module gets a float32 tensor [1, 3, height, width] whose channel c is
/// (pixel_c * scale - mean[c]) / std[c], channels in `channel_order` (mean
/// and std are listed in that order too). `forward` must return [1, T, D];
/// the optional `dense_method` must return [1, N, d] (`dense_shape` may be
/// omitted: it is then measured at load).
struct TorchScriptSidecar {
  int width = 224;
  int height = 224;
  ChannelOrder channel_order = ChannelOrder::kRgb;
  float scale = 1.0f / 255.0f;
  std::array<float, 3> mean{0.f, 0.f, 0.f};
  std::array<float, 3> std{1.f, 1.f, 1.f};
  int tokens = 0;            ///< T of output_shape [1, T, D]
  int dim = 0;               ///< D
  std::string dense_method;  ///< "" = no dense features
  int dense_tokens = 0;      ///< N of dense_shape (0 = measured at load)
  int dense_dim = 0;         ///< d

  std::string to_json() const;
  /// Throws std::runtime_error naming `origin` for malformed JSON, a missing
  /// or ill-typed key, a channel_order other than rgb/bgr, a zero std, a
  /// non-positive size, or an output_shape that is not [1, T, D].
  static TorchScriptSidecar from_json(const std::string& text, const std::string& origin);
  /// Reads a sidecar file; throws std::runtime_error naming the file.
  static TorchScriptSidecar read(const std::filesystem::path& path);
};

/// An encoder exported from PyTorch (torch.jit.trace / torch.jit.script +
/// torch.jit.save, or built with torch::jit::Module::save), run by libtorch
/// on the CPU.
///
/// Images of another size than the sidecar's are resized to it (INTER_AREA
/// when shrinking, INTER_LINEAR when enlarging); empty or non-CV_8UC3 images
/// throw std::invalid_argument. Const methods are thread-safe: calls into the
/// module are serialised by a mutex (libtorch itself runs each call on
/// several threads), under torch::NoGradGuard.
class TorchScriptEncoder : public Encoder {
 public:
  /// Loads `file` with its sidecar (`sidecar` or, if empty, `file` + ".json").
  /// Runs one forward (and the dense method, if any) on a zero image and
  /// checks the output shapes against the sidecar. Throws std::runtime_error
  /// naming the file if it is missing, not TorchScript (truncated, foreign),
  /// lacks the dense method, fails on the sidecar's input size, or returns a
  /// shape other than the sidecar's (both shapes in the message).
  static std::unique_ptr<TorchScriptEncoder> load(const std::filesystem::path& file,
                                                  const std::filesystem::path& sidecar = {});
  /// Same with a sidecar already parsed.
  static std::unique_ptr<TorchScriptEncoder> load(const std::filesystem::path& file,
                                                  const TorchScriptSidecar& sidecar);
  ~TorchScriptEncoder() override;

  /// kind "torchscript"; hash = file_hash of the model file.
  EncoderInfo info() const override;
  const TorchScriptSidecar& sidecar() const;
  LatentState encode(const cv::Mat& rgb) const override;
  /// Serial loop over encode (the mutex serialises calls anyway).
  std::vector<LatentState> encode_batch(const std::vector<cv::Mat>& rgb) const override;
  /// N x d; throws std::runtime_error if the sidecar names no dense method.
  MatrixRowF dense_features(const cv::Mat& rgb) const override;
  std::vector<MatrixRowF> dense_features_batch(const std::vector<cv::Mat>& rgb) const override;

  /// The float32 CHW values fed to the module for `rgb` (resized and
  /// normalised), channel-major; for tests and debugging.
  std::vector<float> preprocess(const cv::Mat& rgb) const;

 private:
  struct Impl;
  explicit TorchScriptEncoder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// The bundle loader's entry for kind "torchscript": TorchScriptEncoder::load.
std::unique_ptr<Encoder> load_torchscript_encoder(const std::filesystem::path& file,
                                                  const std::filesystem::path& sidecar = {});

}  // namespace stamo
