#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "stamo/path/manifold.h"

namespace stamo {

/// How a LatentRoadmap is built.
struct RoadmapOptions {
  int neighbours = 10;    ///< candidate edges from each node to its nearest other nodes
  double resolution = 0;  ///< validity-check spacing along an edge (0: manifold radius / 2)
  /// Throws std::invalid_argument naming the first bad field and its value (neighbours in [1, 1000],
  /// resolution finite and >= 0).
  void validate() const;
};

/// A roadmap over a data manifold: every stored latent is a node, joined to
/// its `neighbours` nearest nodes wherever the chord between them stays on the
/// manifold (LatentManifold::valid at every point spaced <= resolution). Built
/// once (deterministic: no sampling), then searched per query with Dijkstra,
/// so a detour costs a graph search instead of a sampling-based plan with a
/// k-NN validity check per sample. Immutable after build; const methods are
/// thread-safe.
class LatentRoadmap {
 public:
  LatentRoadmap() = default;
  /// Throws std::invalid_argument if the manifold is empty or neighbours < 1.
  static LatentRoadmap build(const LatentManifold& manifold, const RoadmapOptions& options = {});

  int nodes() const { return static_cast<int>(offsets_.empty() ? 0 : offsets_.size() - 1); }
  /// Undirected edges kept (each stored in both directions).
  int edges() const { return static_cast<int>(targets_.size() / 2); }
  /// Candidate edges rejected because a point of the chord left the manifold.
  int rejected_edges() const { return rejected_; }
  /// Number of connected components (isolated nodes count).
  int components() const;
  /// Number of edges at node i (0 for the manifold's isolated outliers); no allocation.
  int degree(int i) const;
  /// Neighbours of node i with the edge lengths.
  std::vector<std::pair<int, double>> neighbours(int i) const;

  /// Shortest node path from any of `sources` (node, cost to reach it) to any
  /// of `targets` (node, cost from it to the end), by Dijkstra over edge
  /// lengths. Returns the node sequence (first a source, last a target; empty
  /// if none is reachable) and sets *cost to the total, end costs included.
  std::vector<int> shortest_path(const std::vector<std::pair<int, double>>& sources,
                                 const std::vector<std::pair<int, double>>& targets,
                                 double* cost = nullptr) const;

 private:
  std::vector<int> offsets_;   ///< CSR: edges of node i are [offsets_[i], offsets_[i + 1])
  std::vector<int> targets_;
  std::vector<double> lengths_;
  int rejected_ = 0;
};

}  // namespace stamo
