#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"

namespace stamo {

/// Expected outcomes of planning (values, never exceptions).
enum class PlanStatus {
  kOk = 0,
  kInvalidInput = 1,      ///< undecodable/wrong-size image, NaN latent, shape mismatch
  kNoPath = 2,            ///< the latent path planner found no valid path
  kDeadlineExceeded = 3,  ///< planning ran past PlanOptions::deadline_ms
};

/// Name of a status ("ok", "invalid_input", "no_path", "deadline_exceeded").
const char* to_string(PlanStatus status);

/// How the latent path was made: the straight line, an OMPL detour, or a roadmap detour.
enum class PathMode { kStraight = 0, kOmpl = 1, kRoadmap = 2 };
const char* to_string(PathMode mode);

/// Options of one planning call (plain struct, serialisable to JSON).
struct PlanOptions {
  bool refine = true;           ///< run the NLopt refiner on the head's actions
  std::string head = "";        ///< "linear", "mlp", or "" for the bundle's default
  /// "roadmap" (the default: Dijkstra over a k-NN roadmap of the manifold, deterministic), "rrtconnect",
  /// "prm", "bitstar" (OMPL), "none" (straight line only)
  std::string path_planner = "roadmap";
  /// After the head (and refiner): "none", "cem" (search the first chunks through the bundle's
  /// learned latent dynamics, warm-started from the head's actions), or "" for the bundle's default.
  std::string search = "";
  int max_waypoints = 32;       ///< upper bound on K segments
  int min_waypoints = 1;
  double deadline_ms = 0;       ///< 0: none
  unsigned long long seed = 1;  ///< for OMPL and any sampling
};

/// Wall-clock time of each stage of a planning call, in milliseconds.
struct PlanTimings {
  double encode_ms = 0, path_ms = 0, head_ms = 0, refine_ms = 0, search_ms = 0, total_ms = 0;
};

/// Result of a planning call (as MoveIt's MotionPlanResponse: a value with a status).
struct PlanResult {
  PlanStatus status = PlanStatus::kInvalidInput;
  std::string message;
  /// (K*k) x a actions, row per environment step, within the action bounds.
  Eigen::MatrixXd actions;
  int chunk = 0;  ///< k: actions per waypoint segment
  /// K+1 latent waypoints, start and goal included.
  std::vector<LatentState> waypoints;
  PathMode mode = PathMode::kStraight;
  double confidence = 0;  ///< in [0, 1], from the distance to the data manifold
  PlanTimings timings;
  explicit operator bool() const { return status == PlanStatus::kOk; }
};

}  // namespace stamo
