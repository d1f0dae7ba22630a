#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/planner/deadline.h"
#include "stamo/models/latent_dynamics.h"
#include "stamo/models/plan.h"

namespace stamo {

/// How dynamics_search optimises the action chunks.
enum class DynamicsMethod {
  kCem,  ///< "cem": the cross-entropy method
  kGd,   ///< "gd": gradient descent through the predictor
};
/// "cem", "gd".
std::string_view to_string(DynamicsMethod method);
/// Inverse of to_string; throws std::invalid_argument naming the value and the valid names.
DynamicsMethod parse_dynamics_method(std::string_view name);

/// What dynamics_search minimises.
enum class DynamicsObjective {
  kLast,  ///< "last": the final predicted features' distance to the goal's
  kAll,   ///< "all": every chunk's, weighted (DynamicsSearchOptions::objective_base)
};
/// "last", "all".
std::string_view to_string(DynamicsObjective objective);
/// Inverse of to_string; throws std::invalid_argument naming the value and the valid names.
DynamicsObjective parse_dynamics_objective(std::string_view name);

/// JSON spelling: the names (to_string); reading parses them (std::invalid_argument as parse_*).
void to_json(nlohmann::json& j, DynamicsMethod v);
void from_json(const nlohmann::json& j, DynamicsMethod& v);
void to_json(nlohmann::json& j, DynamicsObjective v);
void from_json(const nlohmann::json& j, DynamicsObjective& v);

/// Options of a search for H action chunks through learned latent dynamics (defaults are DINO-WM's
/// CEM settings; the StaMo planner's own defaults are default_latent_search_options()).
struct DynamicsSearchOptions {
  /// kCem or kGd (gradient descent through the predictor); manifests and flags spell it "cem" / "gd".
  DynamicsMethod method = DynamicsMethod::kCem;
  int horizon = 5;             ///< H chunks of k actions
  int samples = 300;           ///< CEM candidates per iteration
  int topk = 30;               ///< CEM elites
  int iterations = 30;         ///< CEM iterations
  double init_std = 1.0;       ///< initial std in normalised action units (the bounds map to [-1, 1])
  double min_std = 0.0;        ///< lower bound on the CEM std (normalised units)
  int gd_steps = 100;          ///< gradient-descent iterations
  double gd_lr = 0.05;         ///< step size (normalised action units)
  int gd_restarts = 1;         ///< independent random initialisations; the best is kept
  /// kLast ("last"): MSE of the predicted final features to the goal's (DINO-WM's default). kAll ("all"):
  /// the predicted features after every chunk count, chunk i (0-based) weighted objective_base^i and
  /// the weights normalised to sum 1 (DINO-WM's "all" mode), so reaching the goal early pays.
  DynamicsObjective objective = DynamicsObjective::kLast;
  double objective_base = 2.0;  ///< "all": weight ratio of consecutive chunks (DINO-WM: 2)
  /// Per-chunk weights of the objective for `horizon` chunks: empty for kLast, else as above.
  std::vector<float> step_weights() const;
  /// Throws std::invalid_argument naming the first value out of range.
  void validate() const;
};

/// Reads the keys present in `j` (method, horizon, samples, topk, iterations, init_std, min_std,
/// gd_steps, gd_lr, gd_restarts, objective, objective_base) into `o`, keeping the others. Throws std::invalid_argument on a
/// non-object, an unknown key, a value of the wrong type or an unknown method / objective name (ranges:
/// DynamicsSearchOptions::validate).
void from_json(const nlohmann::json& j, DynamicsSearchOptions& o);

/// Diagnostics of one search (and, for DinoWmPlanner, of its encodes).
struct DynamicsSearchInfo {
  double cost = 0;                ///< final objective (MSE of predicted vs goal features, normalised)
  std::vector<double> cost_trace; ///< best cost after each iteration
  int rollouts = 0;               ///< candidate plans evaluated by the predictor
  double longest_step_ms = 0;     ///< the longest CEM iteration (gradient step) of the call
  double encode_ms = 0, search_ms = 0, total_ms = 0;
};

/// CEM or gradient descent over H action chunks ("last" or "all" objective, as DINO-WM) through any
/// LatentDynamics, on whatever features it was trained on: the compact StaMo latent (2 tokens x D)
/// for the Planner's "cem" search, or the dense patch features for the DINO-WM baseline
/// (DinoWmPlanner::plan_features calls this). `history`: frames, oldest first (the newest is the
/// current one); `goal`: the goal's features; `warm_start` (optional, (H*k) x a raw actions) seeds the
/// CEM mean / the GD initialisation. Randomness comes only from `rng`. PlanResult::actions has H*k
/// rows, chunk k, clipped to the dynamics' action bounds; bad features give kInvalidInput, bad
/// options throw std::invalid_argument. `deadline`: checked before
/// every CEM iteration (every gradient step): the search stops with kDeadlineExceeded once it has
/// passed, or when the longest step so far (before the first: `step_ms_estimate`, e.g. the
/// DynamicsSearchInfo::longest_step_ms of an earlier call) would not fit in what is left (a step, one
/// batched rollout, cannot be interrupted). Until then the search is the one without a deadline.
PlanResult dynamics_search(const LatentDynamics& predictor, const std::vector<MatrixRowF>& history,
                           const MatrixRowF& goal, const DynamicsSearchOptions& options, std::mt19937_64& rng,
                           DynamicsSearchInfo* info = nullptr, const Eigen::MatrixXd* warm_start = nullptr,
                           const Deadline& deadline = {}, double step_ms_estimate = 0);

}  // namespace stamo
