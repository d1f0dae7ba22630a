#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "stamo/path/manifold.h"

namespace stamo {

/// How build_bundle_manifold builds a bundle's data manifold.
struct ManifoldBuildOptions {
  ManifoldOptions manifold;  ///< subsample size, k, radius quantile and multiplier
  uint64_t seed = 1;         ///< subsampling seed

  /// Throws std::invalid_argument naming the first bad field and its value.
  void validate() const;
};

/// What build_bundle_manifold stored.
struct ManifoldBuildReport {
  std::string file;          ///< file name of the "latents" part inside the bundle
  int points = 0;            ///< latents kept
  std::size_t frames = 0;    ///< training frames encoded
  int k = 0;
  double radius = 0;         ///< validity radius (quantile x scale)
  double quantile = 0, scale = 0;
  double motion_length = 0;  ///< median latent motion of one action chunk
  int chunk = 0;             ///< the bundle's chunk
  std::string extra;         ///< the part's manifest entry (JSON object text)
};

/// Encodes the training episodes of the dataset `data` with the encoder of the bundle in
/// `bundle`, builds the data manifold (LatentManifold::build: a seeded subsample of the
/// latents, the validity radius from their leave-one-out k-NN distances, the median latent
/// motion of one chunk) and commits it as the bundle's "latents" part (replacing one it has)
/// in one BundleUpdate. Throws std::invalid_argument for bad options, an unreadable bundle or
/// dataset, or a dataset of another environment; std::runtime_error on I/O or an encoder that
/// changed meanwhile. `progress(done, total)` after each episode encoded. Deterministic.
ManifoldBuildReport build_bundle_manifold(const std::filesystem::path& bundle, const std::filesystem::path& data,
                                          const ManifoldBuildOptions& options,
                                          const std::function<void(int, int)>& progress = {});

}  // namespace stamo
