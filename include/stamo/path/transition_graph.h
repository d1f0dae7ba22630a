#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"

namespace stamo {

/// How a TransitionGraph is built from a dataset's episodes.
struct TransitionGraphOptions {
  int stride = 1;            ///< every stride-th frame of an episode is a node (its transitions span stride steps)
  double link_scale = 1.0;   ///< links join nodes closer than link_scale x the median transition length
  int max_links = 16;        ///< links kept per node (its nearest within the link radius)
  int max_nodes = 200000;    ///< refuse a dataset with more nodes than this (memory bound)
  /// Throws std::invalid_argument naming the first value out of range.
  void validate() const;
};

/// File name of the transition graph inside a bundle folder (bundle part "transitions").
inline constexpr const char* kTransitionsFile = "transitions.bin";
/// Bundle part name of the transition graph.
inline constexpr const char* kTransitionsPart = "transitions";

/// Kind of a graph edge.
enum class EdgeKind : std::uint8_t {
  kTransition = 0,  ///< one recorded step of an episode (directed: the data's own motion)
  kLink = 1,        ///< two nodes closer than the link radius (both directions)
};

/// A path through a TransitionGraph.
struct GraphPath {
  bool found = false;
  std::vector<int> nodes;        ///< node indices, first joined to the start, last to the goal
  double cost = 0;               ///< latent length: start join + edges + goal join
  int transitions = 0;           ///< edges of the path that are recorded transitions
  int links = 0;                 ///< edges of the path that are links
  double link_length = 0;        ///< latent length travelled over links
  std::string message;           ///< why not found
};

/// The data's motion as a graph: every (stride-th) frame latent of every training episode is a node;
/// each recorded step of an episode is a directed edge (what the robot was seen to do), and nodes
/// closer than the link radius (link_scale x the median transition length) are joined both ways (the
/// same scene seen in two episodes). Edge cost: latent distance. A shortest path from a start to a
/// goal latent follows motions the data shows, e.g. the effector going round a cube before pushing
/// it, where the straight latent line would move the cube without a push. Built deterministically
/// (no sampling); immutable after build; const methods are thread-safe.
class TransitionGraph {
 public:
  TransitionGraph() = default;
  /// Builds from `episodes` (each inner vector one episode's latents in time order, all of one shape).
  /// Throws std::invalid_argument on bad options, a shape mismatch, a non-finite value, fewer than two
  /// nodes, no transition, or more than options.max_nodes nodes.
  static TransitionGraph build(const std::vector<std::vector<LatentState>>& episodes,
                               const TransitionGraphOptions& options = {});

  /// Loads a file written by save(). The file is hostile: its header's counts are checked against
  /// the file's size before anything is allocated, every edge index against the node count. Throws
  /// std::runtime_error naming the file and the problem.
  static TransitionGraph load(const std::filesystem::path& file);
  /// Writes to `file` atomically, replacing it if present (a JSON header line, float32 node rows, int32
  /// episode and frame of each node, int32 edge triples sorted by (from, to)).
  void save(const std::filesystem::path& file) const;

  int nodes() const { return static_cast<int>(points_.rows()); }
  bool empty() const { return points_.rows() == 0; }
  int tokens() const { return tokens_; }
  int dim() const { return dim_; }
  int stride() const { return stride_; }
  /// Directed edges stored (a link counts twice, once per direction).
  long edges() const { return static_cast<long>(targets_.size()); }
  long transition_edges() const { return transitions_; }
  /// Median latent length of one recorded transition.
  double step_length() const { return step_length_; }
  /// Links join nodes closer than this.
  double link_radius() const { return link_radius_; }
  /// Node latents, one per row (T*D values token after token).
  const MatrixRowF& points() const { return points_; }
  /// Episode and frame of each node.
  const std::vector<int>& episode_of() const { return episode_; }
  const std::vector<int>& frame_of() const { return frame_; }
  /// Out-edges of node i: (target, kind).
  std::vector<std::pair<int, EdgeKind>> out_edges(int i) const;
  /// Content hash (FNV-1a 64 hex) of nodes, edges and radius.
  std::string hash() const;

  /// Shortest path from `z0` to `zg` (T*D values each): the start joins its `join` nearest nodes, the
  /// goal is reached from its `join` nearest nodes (join costs: the latent distances), Dijkstra over the
  /// edge lengths in between. Not found (with a message) if no joined goal node is reachable from a
  /// joined start node. Throws std::invalid_argument on a size mismatch or join < 1.
  GraphPath shortest_path(const Eigen::VectorXf& z0, const Eigen::VectorXf& zg, int join = 4) const;

 private:
  std::vector<std::pair<int, double>> nearest(const Eigen::VectorXf& z, int count) const;
  void finish();  ///< squared norms, CSR order check

  MatrixRowF points_;
  Eigen::VectorXf sq_norms_;
  std::vector<int> episode_, frame_;
  std::vector<int> offsets_;      ///< CSR: out-edges of node i are [offsets_[i], offsets_[i + 1])
  std::vector<int> targets_;
  std::vector<EdgeKind> kinds_;
  std::vector<float> lengths_;
  long transitions_ = 0;
  int tokens_ = 0, dim_ = 0, stride_ = 1;
  double step_length_ = 0, link_radius_ = 0;
};

}  // namespace stamo
