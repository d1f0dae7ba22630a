#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/planner/deadline.h"
#include "stamo/path/manifold.h"
#include "stamo/models/plan.h"
#include "stamo/path/roadmap.h"

namespace stamo {

/// Number of segments for a latent distance: clamp(ceil(distance /
/// motion_length), min_segments, max_segments). A non-positive or non-finite
/// motion_length gives min_segments. Throws std::invalid_argument if
/// min_segments < 1 or max_segments < min_segments.
int choose_segments(double distance, double motion_length, int min_segments, int max_segments);

/// Total Euclidean length of a polyline of latents.
double path_length(const std::vector<LatentState>& path);

/// `segments` + 1 states evenly spaced by arc length along `path` (first and
/// last exactly the path's ends). Throws std::invalid_argument on an empty
/// path or segments < 1.
std::vector<LatentState> resample_by_arc_length(const std::vector<LatentState>& path, int segments);

/// Splits each edge of a polyline into equal sub-segments, `segments` in all
/// (at least one per edge, more on longer edges, largest remainder first), so
/// every vertex of `path` is kept and the waypoints lie on the polyline: a
/// valid polyline stays valid. Needs segments >= number of edges (throws
/// std::invalid_argument otherwise, or for an empty path).
std::vector<LatentState> subdivide_edges(const std::vector<LatentState>& path, int segments);

/// Options of one latent path query (plain struct).
struct PathOptions {
  /// kRoadmap (Dijkstra over a roadmap of the manifold's latents, built on first use; RRTConnect if
  /// start and goal are in different components), kRrtConnect, kPrm, kBitStar (OMPL), or kNone
  /// (straight only).
  PathPlanner planner = kDefaultPathPlanner;
  /// "roadmap": an end with no valid chord to any of its nearest nodes (off the data) joins its nearest
  /// connected nodes anyway and the path says so in its message; false: RRTConnect from there (for
  /// fallback_time_limit_s). Off by default: on wall's tuning episodes it planned every such call
  /// (mean plan 110 -> 44 ms) but closed-loop success fell from 99 to 97 of 100. Manifest key
  /// planner.path_roadmap_join_nearest.
  bool roadmap_join_nearest = false;
  int min_segments = 1;
  int max_segments = 32;
  /// Validity-check spacing in latent units (0: manifold radius / 2).
  double resolution = 0;
  /// Maximum edge length of RRT-style planners in latent units (0: 2 x the
  /// manifold's motion length, or 4 x its radius if that is unknown).
  double range = 0;
  double time_limit_s = 1.0;  ///< OMPL solve budget
  /// "roadmap": RRTConnect's budget when start or goal joins no roadmap node or they are in different
  /// components (0: time_limit_s; never more than time_limit_s, which a deadline caps).
  double fallback_time_limit_s = 0;
  /// Seeds this query's OMPL random generators (its state samplers, RRTConnect's and PRM's own, the
  /// path simplifier's): the same query gives the same path whatever the process planned before
  /// (OMPL's process-wide seed plays no part; "prm" still depends on timing, see PlanOptions::seed).
  uint64_t seed = 1;
  bool verbose = false;       ///< let OMPL print to the console
  /// The query gives up once this passes (roadmap query, OMPL solve and simplifier, every chord
  /// check): LatentPathResult::deadline_exceeded. The OMPL solve gets min(its time limit, what is
  /// left). Before it passes, the query is exactly the one without a deadline.
  Deadline deadline;
  /// Work cap of the query, in manifold point checks (the straight-line check, the roadmap joins and
  /// shortcuts, OMPL's state and motion checks, the subdivision checks; a chord counts every point it
  /// may test): once spent, every further check fails and the query ends not found, its message naming
  /// the cap (LatentPathResult::work_exhausted). Counts, not time: the same query stops at the same
  /// point on any machine. 0: no cap. Below the cap the query is exactly the one without it.
  long long max_checks = 0;

  /// Throws std::invalid_argument naming the first bad field and its value: segment bounds outside
  /// 1 <= min_segments <= max_segments <= kMaxSegments, a time limit not finite and > 0, a fallback
  /// time limit, resolution or range not finite and >= 0, negative max_checks.
  void validate() const;
};

/// Result of a latent path query.
struct LatentPathResult {
  bool found = false;
  std::string message;
  PathMode mode = PathMode::kStraight;
  bool straight_valid = true;  ///< whether the straight line stayed on the manifold
  bool work_exhausted = false; ///< the query stopped at PathOptions::max_checks (found is false)
  long long checks = 0;        ///< manifold point checks the query spent (a chord: every point it may test)
  std::vector<LatentState> waypoints;  ///< K + 1 states, start and goal exactly included
  double length = 0;                   ///< arc length of the waypoints
  double confidence = 1;               ///< min over waypoints of LatentManifold::confidence
  /// PathOptions::deadline passed before the query finished (found is then false, and `message` names
  /// the stage it cut, e.g. "the roadmap query").
  bool deadline_exceeded = false;
};

/// Plans a latent path from z0 to zg: the straight line if it stays near the
/// data manifold, otherwise an OMPL path through it (simplified, re-checked
/// and resampled into K segments by arc length). Without a manifold it is
/// always the straight line. Thread-safe: every query builds its own OMPL
/// objects.
class LatentPathPlanner {
 public:
  /// `motion_length`: typical latent length of one action chunk (sets K; 0:
  /// the manifold's value).
  explicit LatentPathPlanner(std::shared_ptr<const LatentManifold> manifold = nullptr,
                             double motion_length = 0);

  /// Throws std::invalid_argument on a shape mismatch, a non-finite latent or one with a value beyond
  /// kMaxLatentAbs, an end farther from the data than kMaxOffDataExtents x LatentManifold::extent(),
  /// segment bounds outside [1, kMaxSegments] or an unknown planner name (the messages name the limit).
  /// Memory is bounded whatever the latents: every chord check is LatentManifold::chord_valid
  /// (kChordBlock points at a time, at most kMaxChordPoints). Time: bounded by options.deadline; without
  /// one by the caps (the roadmap query checks at most 2 x 4 x kRoadmapConnect connecting chords, a
  /// shortcut pass of O(n log n) chords over its n nodes and log2(kMaxSegments) subdivision rounds;
  /// OMPL solves for time_limit_s and simplifies in O(vertices) motion checks).
  LatentPathResult plan(const LatentState& z0, const LatentState& zg, const PathOptions& options) const;

  const LatentManifold* manifold() const { return manifold_.get(); }
  double motion_length() const { return motion_length_; }
  /// The roadmap over the manifold (built on the first call, thread-safe); null without a manifold.
  const LatentRoadmap* roadmap() const;
  /// Time the roadmap took to build (0 until built).
  double roadmap_build_ms() const;

  /// Roadmap nodes nearest to a query's start (goal) tried as its connections.
  static constexpr int kRoadmapConnect = 16;

 private:
  struct RoadmapCache {
    std::once_flag once;
    LatentRoadmap map;
    double build_ms = 0;
  };
  std::shared_ptr<const LatentManifold> manifold_;
  double motion_length_ = 0;
  std::shared_ptr<RoadmapCache> roadmap_;
};

/// Sets OMPL's process-wide seed (first call in the process only; later calls are ignored as OMPL
/// requires) and its console log level. Plans do not depend on the seed (every query seeds its own
/// generators from PathOptions::seed); it only fixes OMPL generators the project does not draw from.
void configure_ompl(uint64_t seed, bool verbose);

}  // namespace stamo
