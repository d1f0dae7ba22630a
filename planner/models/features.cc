#include "stamo/models/features.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace stamo {

const char* to_string(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::kLatent: return "stamo";
    case FeatureKind::kDense: return "dense";
    case FeatureKind::kPixels: return "pixels";
    case FeatureKind::kState: return "state";
  }
  return "?";
}

Eigen::RowVectorXf pooled_pixels(const cv::Mat& rgb, int grid) {
  if (rgb.empty() || rgb.type() != CV_8UC3)
    throw std::invalid_argument("pooled_pixels: expected a non-empty CV_8UC3 image");
  if (grid < 1) throw std::invalid_argument("pooled_pixels: bad grid " + std::to_string(grid));
  cv::Mat small;
  cv::resize(rgb, small, cv::Size(grid, grid), 0, 0, cv::INTER_AREA);
  Eigen::RowVectorXf v(grid * grid * 3);
  for (int y = 0; y < grid; ++y)
    for (int x = 0; x < grid; ++x)
      for (int c = 0; c < 3; ++c)
        v[(y * grid + x) * 3 + c] = small.at<cv::Vec3b>(y, x)[c] / 255.0f;
  return v;
}

Eigen::RowVectorXf pool_dense(const MatrixRowF& dense, int out_grid) {
  const int n = static_cast<int>(dense.rows()), d = static_cast<int>(dense.cols());
  const int g = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n))));
  if (n == 0 || g * g != n || out_grid < 1 || g % out_grid != 0) {
    // Not a square grid that pools evenly: keep it whole.
    Eigen::RowVectorXf v(dense.size());
    std::copy(dense.data(), dense.data() + dense.size(), v.data());
    return v;
  }
  const int b = g / out_grid;
  Eigen::RowVectorXf v = Eigen::RowVectorXf::Zero(out_grid * out_grid * d);
  for (int r = 0; r < n; ++r) {
    const int cell = (r / g / b) * out_grid + (r % g) / b;
    v.segment(cell * d, d) += dense.row(r);
  }
  return v / static_cast<float>(b * b);
}

void FeatureOptions::validate() const {
  if (pixel_grid < 1 || pixel_grid > 256)
    throw std::invalid_argument("FeatureOptions: pixel_grid must be in [1, 256], got " + std::to_string(pixel_grid));
  if (dense_grid < 1 || dense_grid > 64)
    throw std::invalid_argument("FeatureOptions: dense_grid must be in [1, 64], got " + std::to_string(dense_grid));
}

std::map<FeatureKind, std::vector<EpisodeFeatures>> extract_features(
    const data::Dataset& dataset, const std::vector<int>& episodes, const Encoder* encoder,
    const std::vector<FeatureKind>& kinds, const FeatureOptions& options,
    const std::function<void(int, int)>& progress) {
  options.validate();
  auto wants = [&](FeatureKind k) { return std::find(kinds.begin(), kinds.end(), k) != kinds.end(); };
  if (!encoder && (wants(FeatureKind::kLatent) || wants(FeatureKind::kDense)))
    throw std::invalid_argument("extract_features: latent or dense features need an encoder");
  std::map<FeatureKind, std::vector<EpisodeFeatures>> out;
  for (FeatureKind k : kinds) out[k].reserve(episodes.size());
  int done = 0;
  for (int index : episodes) {
    const data::Episode ep = dataset.episode(index);
    const int t = ep.length();
    if (ep.actions.rows() != t)
      throw std::runtime_error(dataset.path().string() + ": episode " + std::to_string(index) + " has " +
                               std::to_string(t) + " images but " + std::to_string(ep.actions.rows()) +
                               " actions");
    for (FeatureKind k : kinds) {
      EpisodeFeatures f;
      f.actions = ep.actions;
      switch (k) {
        case FeatureKind::kLatent: {
          const auto z = encoder->encode_batch(ep.images);
          f.features.resize(t, z.empty() ? 0 : z[0].size());
          for (int i = 0; i < t; ++i) f.features.row(i) = z[static_cast<size_t>(i)].flat().transpose();
          break;
        }
        case FeatureKind::kDense: {
          const auto dn = encoder->dense_features_batch(ep.images);
          for (int i = 0; i < t; ++i) {
            const Eigen::RowVectorXf v = pool_dense(dn[static_cast<size_t>(i)], options.dense_grid);
            if (i == 0) f.features.resize(t, v.size());
            f.features.row(i) = v;
          }
          break;
        }
        case FeatureKind::kPixels: {
          f.features.resize(t, options.pixel_grid * options.pixel_grid * 3);
          for (int i = 0; i < t; ++i) f.features.row(i) = pooled_pixels(ep.images[static_cast<size_t>(i)], options.pixel_grid);
          break;
        }
        case FeatureKind::kState: {
          if (ep.states.rows() != t)
            throw std::runtime_error(dataset.path().string() + ": episode " + std::to_string(index) +
                                     " has " + std::to_string(ep.states.rows()) + " state rows for " +
                                     std::to_string(t) + " images");
          f.features = ep.states;
          break;
        }
      }
      out[k].push_back(std::move(f));
    }
    ++done;
    if (progress) progress(done, static_cast<int>(episodes.size()));
  }
  return out;
}

}  // namespace stamo
