#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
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

/// The latent path planners. Their names are the spelling of requests, flags, manifests and the
/// DDS messages (wire and file formats carry the names, never the numbers).
enum class PathPlanner {
  kRoadmap,     ///< "roadmap": Dijkstra over a k-NN roadmap of the manifold (deterministic)
  kRrtConnect,  ///< "rrtconnect": OMPL RRTConnect
  kPrm,         ///< "prm": OMPL PRM
  kBitStar,     ///< "bitstar": OMPL BIT*
  kNone,        ///< "none": the straight line only
};
/// The name of a path planner ("roadmap", "rrtconnect", "prm", "bitstar", "none").
std::string_view to_string(PathPlanner planner);
/// Inverse of to_string; throws std::invalid_argument naming the value (printable()) and the valid names.
PathPlanner parse_path_planner(std::string_view name);
/// Every path planner's name ("rrtconnect", "roadmap", "prm", "bitstar", "none": flags' allowed values).
std::vector<std::string> path_planner_names();
/// The path planner of a planning call and of a path query when none is given.
inline constexpr PathPlanner kDefaultPathPlanner = PathPlanner::kRoadmap;

/// What runs after the head (and refiner).
enum class PlanSearch {
  kNone,  ///< "none": the head's (refined) actions
  kCem,   ///< "cem": a CEM search through the bundle's learned latent dynamics
};
/// "none", "cem".
std::string_view to_string(PlanSearch search);
/// Inverse of to_string; throws std::invalid_argument naming the value and the valid names.
PlanSearch parse_plan_search(std::string_view name);

/// Where the "cem" search's first mean comes from.
enum class SearchSeed {
  kLine,   ///< "line": the head's actions along the latent path
  kGraph,  ///< "graph": the head's actions along the bundle's transition graph
};
/// "line", "graph".
std::string_view to_string(SearchSeed seed);
/// Inverse of to_string; throws std::invalid_argument naming the value and the valid names.
SearchSeed parse_search_seed(std::string_view name);

/// JSON spelling of these enums: their names (to_string), never their numbers; reading parses the
/// name (throws std::invalid_argument as the parse_* functions, or for a non-string).
void to_json(nlohmann::json& j, PathPlanner v);
void from_json(const nlohmann::json& j, PathPlanner& v);
void to_json(nlohmann::json& j, PlanSearch v);
void from_json(const nlohmann::json& j, PlanSearch& v);
void to_json(nlohmann::json& j, SearchSeed v);
void from_json(const nlohmann::json& j, SearchSeed& v);

/// Limits every planning call holds its inputs to (Planner::plan / plan_latent refuse what exceeds
/// them with kInvalidInput naming the limit, before spending time or memory on it; the service can
/// check the same with validate_plan_options before queueing a request).
///
/// Largest PlanOptions::max_waypoints (latent path segments K; the plan has K x chunk actions).
inline constexpr int kMaxSegments = 256;
/// Largest |value| of a latent passed to plan_latent (encoders' latents are LayerNorm outputs of order
/// 1: the shipped bundles' data stay within 2.5).
inline constexpr double kMaxLatentAbs = 1000;
/// With a data manifold, the farthest an end may lie from its nearest data latent, in units of the
/// manifold's extent (the diagonal of its bounding box): every chord a plan checks is then shorter
/// than 3 extents, whatever the request.
inline constexpr double kMaxOffDataExtents = 1;
/// Slack of the deadline guarantee for very short deadlines (see PlanOptions::deadline_ms).
inline constexpr double kDeadlineSlackMs = 5;
/// Longest string option echoed in a message (longer ones are cut, control characters escaped).
inline constexpr int kMaxEchoChars = 64;

/// Options of one planning call (plain struct, serialisable to JSON).
struct PlanOptions {
  bool refine = true;           ///< run the NLopt refiner on the head's actions
  /// "linear", "mlp", or "" for the bundle's default: the name of a bundle part (a head the bundle may
  /// lack), so a string; validate_plan_options refuses other names.
  std::string head = "";
  /// The latent path planner: kRoadmap (kDefaultPathPlanner: Dijkstra over a k-NN roadmap of the
  /// manifold, deterministic), kRrtConnect, kPrm, kBitStar (OMPL), kNone (straight line only). Requests,
  /// flags and the wire spell it by name (parse_path_planner).
  PathPlanner path_planner = kDefaultPathPlanner;
  /// After the head (and refiner): kNone, or kCem (search the first chunks through the bundle's learned
  /// latent dynamics, warm-started from the head's actions); nullopt for the bundle's default.
  std::optional<PlanSearch> search;
  /// Where the kCem search starts: kLine (the head's actions along the latent path), kGraph (along the
  /// bundle's transition graph, see PlannerParts::search_seed); nullopt for the bundle's default.
  std::optional<SearchSeed> search_seed;
  int max_waypoints = 32;       ///< upper bound on K segments, in [min_waypoints, kMaxSegments]
  int min_waypoints = 1;        ///< >= 1
  /// A hard budget in milliseconds, counted from the call's start (> 0), or 0 for none (library use;
  /// the service always passes one). Every stage gets what is left: encoding, the path search (roadmap
  /// query, OMPL solve and simplifier), the head, the refiner, the CEM search. A call with a deadline
  /// returns within 1.2 x deadline_ms + kDeadlineSlackMs. It returns kOk only with the complete plan,
  /// finished within the budget, identical to the plan without a deadline (stages stop early only when
  /// the budget runs out, never trade quality for time); otherwise kDeadlineExceeded, with a message
  /// naming the stage, and `waypoints` / `actions` holding whatever the finished stages produced (for
  /// diagnostics: not a plan to execute). A stage may give up before the deadline when its next
  /// indivisible step (a CEM iteration, an encode) took longer than what is left. Negative or
  /// non-finite: kInvalidInput.
  double deadline_ms = 0;
  /// Seeds every sampling step of the call: OMPL's samplers and simplifier (per query: the same
  /// request gives the same "rrtconnect" / "bitstar" path whatever the process planned before; "prm"
  /// grows its roadmap in a thread for as long as the time allows, so it is not reproducible) and
  /// the CEM search.
  unsigned long long seed = 1;
  /// Work cap of the latent path search in manifold point checks (PathOptions::max_checks): past it
  /// the call ends kNoPath with a message naming max_path_checks. 0 (the default): no cap; the
  /// service always sets its own (ServiceLimits::max_path_checks). Negative: kInvalidInput.
  long long max_path_checks = 0;
  /// Throws std::invalid_argument with validate_plan_options' message when that refuses these
  /// options (Planner::plan itself answers kInvalidInput instead: an expected outcome, not a throw).
  void validate() const;
};

/// Why `options` are refused (one line naming the value and the limit, strings cut to
/// kMaxEchoChars with control characters escaped), or "" if they are acceptable. What Planner::plan
/// and plan_latent check first; the bundle-dependent checks (a head or search the bundle lacks, latent
/// shape and magnitude) come after.
std::string validate_plan_options(const PlanOptions& options);

/// `s` for a message: at most `max_chars` characters (then "..." and the full length), control and
/// non-ASCII bytes as \xNN.
std::string printable(const std::string& s, int max_chars = kMaxEchoChars);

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
  /// Manifold point checks the latent path search spent (its work; the same on any machine).
  long long path_checks = 0;
  explicit operator bool() const { return status == PlanStatus::kOk; }
};

}  // namespace stamo
