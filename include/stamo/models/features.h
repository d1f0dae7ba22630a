#pragma once

#include <functional>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/encoder.h"
#include "stamo/models/tuples.h"

namespace stamo {

/// Per-frame features a head can be probed on.
enum class FeatureKind {
  kLatent = 0,  ///< the StaMo latent (T*D, flat)
  kDense = 1,   ///< Encoder::dense_features, average-pooled to a small grid (see FeatureOptions)
  kPixels = 2,  ///< the image area-resized to 8x8 RGB, /255
  kState = 3,   ///< the dataset's true state vector (reference)
};
/// "stamo", "dense", "pixels", "state".
const char* to_string(FeatureKind kind);

/// How features are computed.
struct FeatureOptions {
  int pixel_grid = 8;  ///< side of the pooled pixel image
  /// Dense patch maps (grid x grid x d) are average-pooled to dense_grid x
  /// dense_grid x d (when grid is a multiple of it), 4 x 4 x 64 = 1024 values
  /// for the built-in encoder (what the probes compare against).
  int dense_grid = 4;
  /// Throws std::invalid_argument naming the first bad field and its value (pixel_grid in [1, 256],
  /// dense_grid in [1, 64]).
  void validate() const;
};

/// 8x8 (pixel_grid) area-resized RGB image as grid*grid*3 floats in [0, 1].
Eigen::RowVectorXf pooled_pixels(const cv::Mat& rgb, int grid = 8);
/// A dense map of N = g*g patches x d features, average-pooled to out_grid^2 x d, flat.
Eigen::RowVectorXf pool_dense(const MatrixRowF& dense, int out_grid = 4);

/// Loads every listed episode once (images, actions, states) and computes each
/// requested kind, encoding a whole episode per encode_batch call. `encoder`
/// may be null if no latent/dense kind is requested (throws
/// std::invalid_argument otherwise). `progress(done, total)` after each episode.
std::map<FeatureKind, std::vector<EpisodeFeatures>> extract_features(
    const data::Dataset& dataset, const std::vector<int>& episodes, const Encoder* encoder,
    const std::vector<FeatureKind>& kinds, const FeatureOptions& options = {},
    const std::function<void(int, int)>& progress = {});

}  // namespace stamo
