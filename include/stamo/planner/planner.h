#pragma once

#include <Eigen/Core>
#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/latent/encoder.h"
#include "stamo/latent/latent_state.h"
#include "stamo/planner/deadline.h"
#include "stamo/optimize/dynamics_search.h"
#include "stamo/path/latent_path.h"
#include "stamo/models/plan.h"
#include "stamo/optimize/refiner.h"

namespace stamo {

class ActionHead;
class ForwardModel;
class LatentManifold;
class TransitionGraph;
struct Manifest;

/// How a transition-graph path becomes the "graph" search seed's waypoints.
enum class SeedSpacing {
  kSteps,   ///< "steps": every chunk-th node of the path (a recorded step per node)
  kLength,  ///< "length": evenly by latent arc length, one typical chunk motion per segment
};
/// "steps", "length".
std::string_view to_string(SeedSpacing spacing);
/// Inverse of to_string; throws std::invalid_argument "unknown search seed spacing 'x' (steps, length)".
SeedSpacing parse_seed_spacing(std::string_view name);
/// JSON spelling: the name; reading parses it.
void to_json(nlohmann::json& j, SeedSpacing v);
void from_json(const nlohmann::json& j, SeedSpacing& v);

/// The planner's default CEM settings for its "cem" search: horizon 5 chunks, 100 samples,
/// top 10, 8 iterations, initial std 0.5 (normalised action units).
DynamicsSearchOptions default_latent_search_options();

/// Everything a Planner is made of; Planner::load fills it from a bundle.
/// Build one by hand to plan with custom parts (tests, other encoders).
struct PlannerParts {
  std::shared_ptr<const Encoder> encoder;          ///< may be null for plan_latent only
  std::shared_ptr<const ActionHead> linear_head;   ///< "linear" (one of the heads is required)
  std::shared_ptr<const ActionHead> mlp_head;      ///< "mlp"
  std::string default_head;                        ///< "" = the one with the lower test_mse
  std::shared_ptr<const ForwardModel> forward;     ///< null: refinement has no goal term
  std::shared_ptr<const LatentManifold> manifold;  ///< null: always the straight line
  RefinerOptions refiner;
  /// Learned latent dynamics: a LatentDynamics trained on the T x D latents (bundle part
  /// "latent_predictor"); null: no "cem" search.
  std::shared_ptr<const LatentDynamics> latent_predictor;
  /// Default search after the head and refiner (kNone or kCem; manifest planner.search, "none" / "cem").
  PlanSearch search = PlanSearch::kNone;
  /// CEM over the first chunks through latent_predictor, from the head's (refined) actions; the
  /// horizon is capped at the plan's K segments. Cheaper than DINO-WM's defaults: the mean
  /// starts at the head's plan, not at zero (manifest planner.search_options).
  DynamicsSearchOptions search_options = default_latent_search_options();
  /// Cap the search horizon at the latent path's K segments (manifest planner.search_cap_to_path).
  bool search_cap_to_path = true;
  /// The data's transition graph (bundle part "transitions"); null: none.
  std::shared_ptr<const TransitionGraph> transitions;
  /// Where the "cem" search's first mean comes from (manifest planner.search_seed, "line" / "graph"):
  /// kLine, the head's (refined) actions along the latent path; or kGraph, the head's actions along the
  /// shortest path through `transitions` (the data's own motions), its K segments capping the
  /// horizon; if the graph has no path, the line's. kGraph needs `transitions`.
  SearchSeed search_seed = SearchSeed::kLine;
  /// "graph": graph nodes nearest to the start (goal) joined to it.
  int search_seed_join = 4;
  /// kGraph: how the graph path becomes waypoints (manifest planner.search_seed_spacing, "steps" /
  /// "length"): kSteps, every chunk-th node of the path (the data's own timing: a recorded step per
  /// node); kLength, evenly by latent arc length, one typical chunk motion per segment.
  SeedSpacing search_seed_spacing = SeedSpacing::kSteps;
  Eigen::VectorXd action_low, action_high;  ///< a each
  int chunk = 0;                            ///< k actions per segment
  /// Typical latent length of one chunk's motion (sets K); 0: the manifold's.
  double motion_length = 0;
  /// Choose the segment count so the head's actions fit the bounds (manifest planner.segments_fit_bounds):
  /// when the head asks for more than a bound allows (by a factor f > 1, the largest over the plan's
  /// actions), the path is queried again with f x K segments (at most max_waypoints), so the plan does
  /// not stop short with clipped actions. Off: K from the latent length alone.
  bool segments_fit_bounds = false;
  /// Defaults of the latent path queries (time limit, resolution, range);
  /// planner name, segment bounds and seed come from PlanOptions.
  PathOptions path;
  std::string name;  ///< a label for messages (bundle directory)
};

/// Bundle part names Planner::load reads (manifest.json "parts").
inline constexpr const char* kLatentsPart = "latents";      ///< LatentManifold file
inline constexpr const char* kLinearHeadPart = "head_linear";
inline constexpr const char* kMlpHeadPart = "head_mlp";
inline constexpr const char* kForwardPart = "forward";

/// The goal-image planner: encode start and goal, plan a latent path
/// (straight, or an OMPL detour through the data manifold), decode each
/// segment's motion into an action chunk with the head, refine with NLopt.
/// All const methods are thread-safe (the service calls plan() from several
/// workers at once).
class Planner {
 public:
  /// Checks the parts (a head, chunk and bounds consistent with it, latent
  /// shapes); throws std::invalid_argument naming the mismatch.
  explicit Planner(PlannerParts parts);
  ~Planner();

  /// Loads a bundle directory: manifest.json, the encoder, the heads
  /// ("head_linear", "head_mlp", or any part named "head*"), "forward" and
  /// "latents" if present. Refuses (std::runtime_error naming both sides) a
  /// part trained for another encoder, a head whose latent shape or chunk
  /// differs from the manifest, or a file whose hash changed.
  static std::unique_ptr<Planner> load(const std::filesystem::path& bundle_dir);

  /// Plans from two RGB CV_8UC3 images of the encoder's input size. Expected
  /// failures are statuses, never exceptions: kInvalidInput (options refused by
  /// validate_plan_options, checked before any work; empty, wrong type or size, no encoder, unknown
  /// head), kNoPath, kDeadlineExceeded (PlanOptions::deadline_ms: a hard budget from this call's
  /// start, the encodes included).
  PlanResult plan(const cv::Mat& start_rgb, const cv::Mat& goal_rgb, const PlanOptions& options = {}) const;
  /// Same from latents. kInvalidInput on a shape mismatch, a non-finite value, a value beyond
  /// kMaxLatentAbs, or (with a manifold) an end farther from the data than kMaxOffDataExtents x the
  /// data's extent; memory and time bounded whatever the latents (LatentPathPlanner::plan).
  PlanResult plan_latent(const LatentState& z0, const LatentState& zg, const PlanOptions& options = {}) const;

  /// Null if the planner was built without an encoder.
  const Encoder* encoder() const;
  const LatentManifold* manifold() const;
  const ForwardModel* forward() const;
  /// Learned latent dynamics of the "cem" search; null if absent.
  const LatentDynamics* latent_predictor() const;
  /// The data's transition graph; null if absent.
  const TransitionGraph* transitions() const;
  /// The default search (kNone or kCem) and its CEM settings.
  PlanSearch default_search() const;
  /// Where the kCem search starts by default (kLine or kGraph).
  SearchSeed default_search_seed() const;
  const DynamicsSearchOptions& search_options() const;
  /// The refiner's options (RefinerOptions defaults, then the manifest's planner.refiner).
  const RefinerOptions& refiner_options() const;
  /// The head `name` ("linear", "mlp", "" = default); null if absent.
  const ActionHead* head(const std::string& name = "") const;
  /// Names of the heads present.
  std::vector<std::string> heads() const;
  const std::string& default_head() const;
  int chunk() const;
  int action_dim() const;
  const Eigen::VectorXd& action_low() const;
  const Eigen::VectorXd& action_high() const;
  double motion_length() const;
  int tokens() const;
  int dim() const;
  /// The manifest when loaded from a bundle, else null.
  const Manifest* manifest() const;
  const std::filesystem::path& bundle_dir() const;

 private:
  /// plan_latent within `deadline` (options already validated), for a call that started at `t_call`.
  PlanResult plan_latent(const LatentState& z0, const LatentState& zg, const PlanOptions& options,
                         const Deadline& deadline, std::chrono::steady_clock::time_point t_call) const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo
