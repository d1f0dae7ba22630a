#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/planner/deadline.h"

namespace stamo {

/// How the data manifold is built from a dataset's latents.
struct ManifoldOptions {
  int max_points = 4000;   ///< latents kept (uniform subsample without replacement)
  int k = 5;               ///< the k of the k-nearest-neighbour distance
  double quantile = 0.95;  ///< validity radius = this quantile of the leave-one-out kNN distances
  /// Multiplies the quantile. Above 1 because a point between data latents
  /// is farther from its k-th neighbour than a data latent is (leave-one-out).
  double radius_scale = 1.5;
  /// Throws std::invalid_argument naming the first value out of range (max_points >= 0, k >= 1,
  /// quantile in (0, 1], radius_scale finite and > 0).
  void validate() const;
};

/// Most points one chord check tests: a chord that needs more at its resolution is reported invalid
/// without being checked, so a check costs at most kMaxChordPoints x size() distance evaluations
/// whatever its ends.
inline constexpr long kMaxChordPoints = 4096;
/// A chord is checked this many points at a time (stopping at the first invalid point), so a check
/// holds at most kChordBlock x size() distances in memory.
inline constexpr long kChordBlock = 256;

/// File name of the manifold inside a bundle folder.
inline constexpr const char* kManifoldFile = "latents.bin";

/// The data manifold used by the latent path planner: a set of dataset
/// latents (row per latent, T*D values token after token), the k-NN distance
/// to them (brute force), and a validity radius taken from the data's own
/// leave-one-out k-NN distances. Immutable after construction; all const
/// methods are thread-safe.
class LatentManifold {
 public:
  LatentManifold() = default;
  /// Builds from `latents` (all of one shape), keeping at most
  /// options.max_points of them drawn with `rng`. `chunk` and `motion_length`
  /// (typical |z_{t+k} - z_t| of the data, see motion_length()) are stored
  /// alongside. Throws std::invalid_argument if there are fewer than k + 1
  /// latents, shapes differ or a value is not finite.
  static LatentManifold build(const std::vector<LatentState>& latents, const ManifoldOptions& options,
                              std::mt19937_64& rng, int chunk = 0, double motion_length = 0);

  /// Loads a file written by save(). Throws std::runtime_error naming the
  /// file if it is missing, truncated or malformed.
  static LatentManifold load(const std::filesystem::path& file);
  /// Writes to `file` atomically (a JSON header line, then float32 rows).
  void save(const std::filesystem::path& file) const;

  int size() const { return static_cast<int>(points_.rows()); }
  bool empty() const { return points_.rows() == 0; }
  int tokens() const { return tokens_; }
  int dim() const { return dim_; }
  int k() const { return k_; }
  /// Validity radius (latent units).
  double radius() const { return radius_; }
  double quantile() const { return quantile_; }
  /// Actions per chunk the motion length refers to (0: unknown).
  int chunk() const { return chunk_; }
  /// Typical latent motion length of one action chunk in the data (median of
  /// |z_{t+k} - z_t|); 0 if unknown.
  double motion_length() const { return motion_length_; }
  /// Content hash of the stored latents and radius (FNV-1a 64, hex).
  std::string hash() const;
  /// N x (T*D) latents, one per row.
  const MatrixRowF& points() const { return points_; }

  /// Distance from `z` (T*D values) to its k-th nearest stored latent.
  double knn_distance(const Eigen::VectorXf& z) const;
  /// k-th nearest distances of many points (rows of `zs`), one matrix product.
  Eigen::VectorXd knn_distances(const MatrixRowF& zs) const;
  /// For each row of `zs`: whether knn_distance(row) <= radius() (decided by counting the stored
  /// latents within the radius, cheaper than knn_distances: no k-th selection).
  std::vector<char> within_radius(const MatrixRowF& zs) const;
  /// Distance to the nearest stored latent and its row index.
  double nearest(const Eigen::VectorXf& z, int* index = nullptr) const;
  /// knn_distance(z) <= radius().
  bool valid(const Eigen::VectorXf& z) const;
  /// Whether every point along a -> b at spacing <= `resolution` (latent
  /// units; 0: radius / 2), endpoints included, is valid (chord_valid without exemptions).
  bool segment_valid(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution = 0) const;
  /// The chord check every path planner uses: true if each point of chord_points(a, b, resolution) is
  /// within the radius or `exempt(point)` holds (if given). Checked kChordBlock points at a time, in
  /// order, stopping at the first point that fails: memory and time bounded whatever a and b. False
  /// without a check if the chord needs more than kMaxChordPoints points (or its length is not
  /// finite); false, and *expired set (if given), when `deadline` has passed before a block.
  bool chord_valid(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution,
                   const std::function<bool(const Eigen::VectorXf&)>& exempt = {}, const Deadline& deadline = {},
                   bool* expired = nullptr) const;
  /// Length of the diagonal of the stored latents' bounding box (0 if empty).
  double extent() const { return extent_; }
  /// In [0, 1]: 1 within the radius, radius / distance beyond it.
  double confidence(const Eigen::VectorXf& z) const;

 private:
  void check_dim(long n, const char* what) const;

  MatrixRowF points_;
  Eigen::VectorXf sq_norms_;
  int tokens_ = 0, dim_ = 0, k_ = 5, chunk_ = 0;
  double radius_ = 0, quantile_ = 0.95, motion_length_ = 0, extent_ = 0;
  void finish();  ///< squared norms and extent from points_
};

/// Steps of the chord a -> b at spacing <= `resolution` (> 0): max(1, ceil(|b - a| / resolution)), or
/// -1 if that gives more than kMaxChordPoints points or is not finite.
long chord_steps(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution);
/// The points of the chord a -> b at spacing <= `resolution` (> 0), ends included: steps + 1 rows
/// (chord_steps), row i = a + (i / steps) (b - a). What every validity check along a chord
/// (segment_valid, the path planners, the roadmap) tests. Throws std::invalid_argument for a chord of
/// more than kMaxChordPoints points.
MatrixRowF chord_points(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution);
/// Rows [first, first + count) of the chord of `steps` steps (row i = a + (i / steps) (b - a)).
MatrixRowF chord_points(const Eigen::VectorXf& a, const Eigen::VectorXf& b, long steps, long first, long count);

/// Median latent motion length |z_{t+chunk} - z_t| over consecutive latents
/// of episodes (each inner vector one episode in time order). 0 if no pair.
double median_motion_length(const std::vector<std::vector<LatentState>>& episodes, int chunk);

}  // namespace stamo
