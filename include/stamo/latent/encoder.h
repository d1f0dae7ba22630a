#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"

namespace stamo {

/// What an encoder expects and produces.
struct EncoderInfo {
  std::string kind;          ///< "stamo-builtin", "torchscript"
  int tokens = 2;            ///< T
  int dim = 0;               ///< D
  int width = 64, height = 64;  ///< input size; other sizes are resized (INTER_AREA)
  std::string preprocessing; ///< human-readable, e.g. "rgb/255"
  int dense_tokens = 0;      ///< N of dense_features (0: not available)
  int dense_dim = 0;         ///< d of dense_features
  std::string hash;          ///< content hash of the weights (hex)
};

/// Maps an RGB image (CV_8UC3, RGB order) to a compact LatentState. Const
/// member functions are safe to call from several threads.
class Encoder {
 public:
  virtual ~Encoder() = default;
  virtual EncoderInfo info() const = 0;
  /// Throws std::invalid_argument for an empty or non-8UC3 image.
  virtual LatentState encode(const cv::Mat& rgb) const = 0;
  virtual std::vector<LatentState> encode_batch(const std::vector<cv::Mat>& rgb) const;
  /// Patch-feature map before compression, N x d (row per patch).
  virtual MatrixRowF dense_features(const cv::Mat& rgb) const = 0;
  virtual std::vector<MatrixRowF> dense_features_batch(const std::vector<cv::Mat>& rgb) const;
};

}  // namespace stamo
