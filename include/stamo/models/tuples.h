#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "stamo/latent/latent_state.h"

namespace stamo {

/// Per-frame features of one episode with its actions: features.row(t) is
/// computed from image t, which is observed before actions.row(t) is applied.
struct EpisodeFeatures {
  MatrixRowF features;  ///< T x F (a flat latent, dense features, pooled pixels, states...)
  MatrixRowF actions;   ///< T x A
  int length() const { return static_cast<int>(features.rows()); }
};

/// How probing tuples (I_n, I_{n+k}, A_n..A_{n+k-1}) are drawn.
struct TupleOptions {
  int horizon = 4;          ///< k
  bool with_state = false;  ///< input [f(n+k) - f(n), f(n)] instead of f(n+k) - f(n)
  int stride = 1;           ///< take every stride-th start n
  /// Keep at most this many tuples in all (0: all), a uniform seeded subsample.
  int max_tuples = 0;
  uint64_t seed = 0;        ///< for the subsample
  /// Throws std::invalid_argument naming the first bad field and its value (horizon >= 1, stride >= 1,
  /// max_tuples >= 0).
  void validate() const;
};

/// Tuples as matrices, one row per tuple.
struct Tuples {
  Eigen::MatrixXd inputs;   ///< N x F (or N x 2F with_state): motion first, then the state
  Eigen::MatrixXd targets;  ///< N x (k*A): actions n..n+k-1, step after step
  std::vector<int> episode; ///< index into the episode list each tuple came from
  std::vector<int> start;   ///< n
  int rows() const { return static_cast<int>(inputs.rows()); }
};

/// All tuples (n, n+k) with 0 <= n and n + k <= T - 1 from every episode.
/// Throws std::invalid_argument for horizon < 1, inconsistent feature or
/// action widths, or rows that differ from the action count.
Tuples make_tuples(const std::vector<EpisodeFeatures>& episodes, const TupleOptions& options);

/// The head input for one latent motion: [dz] or [dz, z] (flat, token after token).
Eigen::VectorXd head_input(const LatentState& z, const LatentState& dz, bool with_state);

/// Splits a list of indices into (fit, validation): every `every`-th element
/// goes to validation (at least one each when there are >= 2 elements).
void split_every(int count, int every, std::vector<int>* fit, std::vector<int>* val);

/// Episodes at the given positions.
std::vector<EpisodeFeatures> select(const std::vector<EpisodeFeatures>& episodes,
                                    const std::vector<int>& positions);

}  // namespace stamo
