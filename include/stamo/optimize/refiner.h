#pragma once

#include <Eigen/Core>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/planner/deadline.h"
#include "stamo/models/forward_model.h"

namespace stamo {

/// The NLopt algorithms of the refiner (gradient-based, local).
enum class RefinerAlgorithm {
  kMma,    ///< "mma": method of moving asymptotes (the default)
  kSlsqp,  ///< "slsqp": sequential least squares (dense, cubic in the plan length)
  kLbfgs,  ///< "lbfgs": L-BFGS, bounds only
};
/// "mma", "slsqp", "lbfgs".
std::string_view to_string(RefinerAlgorithm algorithm);
/// Inverse of to_string; throws std::invalid_argument "refiner: unknown algorithm 'x' (slsqp, mma, lbfgs)".
RefinerAlgorithm parse_refiner_algorithm(std::string_view name);
/// JSON spelling: the name; reading parses it (std::invalid_argument as parse_refiner_algorithm).
void to_json(nlohmann::json& j, RefinerAlgorithm v);
void from_json(const nlohmann::json& j, RefinerAlgorithm& v);

/// Options of the NLopt refiner. All weights are unitless: actions are
/// measured in units of the half-range of their bounds, the goal mismatch in
/// units of the typical squared latent motion of one chunk
/// (ForwardModelSpec::motion_scale2). The objective is
///   w_head   * mean over steps  of ||(a_t - h_t) / s||^2
/// + w_smooth * mean over steps  of ||(a_{t+1} - a_t) / s||^2
/// + w_goal   * ||sum_i F(z_i, A_i) - (z_K - z_0)||^2 / motion_scale2
/// with h the head's actions, s the bounds' half-range, F the forward model,
/// z_i the path's waypoints and A_i the i-th chunk.
struct RefinerOptions {
  /// kMma (the default), kSlsqp, kLbfgs (bounds only). With ftol_rel 1e-10 MMA reaches SLSQP's
  /// optimum on the shipped bundles' plans (relative gap < 3e-9) 16-375x faster: SLSQP is dense, cubic
  /// in the plan length; L-BFGS stops early on push_cube (1.8% above). tests/bench/planner_bench
  /// BM_BundleRefine measures all three. refine()'s deadline is checked at each evaluation: SLSQP's
  /// dense step between two evaluations is not interrupted (O(n^3) in the K x k x a actions, seconds
  /// at kMaxSegments segments), so only MMA and L-BFGS hold a short deadline on long plans.
  RefinerAlgorithm algorithm = RefinerAlgorithm::kMma;
  double w_head = 1.0;
  double w_smooth = 0.1;
  double w_goal = 1.0;              ///< ignored without a forward model
  /// Per-step limit on the Euclidean norm of one action row (action units);
  /// 0 = off. Not available with kLbfgs (throws std::invalid_argument).
  double max_step_norm = 0;
  int max_eval = 200;               ///< objective evaluations
  /// Wall-clock budget, 0 = none (the default: an evaluation budget keeps plans
  /// deterministic, so a plan served over DDS equals the in-process one). A request's deadline is
  /// not this (it is refine()'s `deadline`, which fails the refinement instead of shortening it).
  double max_time_ms = 0;
  /// Tight: at 1e-6 MMA stopped up to 4e-7 (relative) above the optimum, enough to change where a
  /// closed-loop wall episode went (plan_bundle_test PlanWall).
  double ftol_rel = 1e-10;
  double xtol_rel = 1e-5;
  /// Throws std::invalid_argument naming the first bad field and its value (weights and the step
  /// norm finite and >= 0, max_eval >= 1, max_time_ms >= 0, tolerances finite and >= 0, no
  /// max_step_norm with kLbfgs).
  void validate() const;
};
void to_json(nlohmann::json& j, const RefinerOptions& o);
/// Throws std::invalid_argument for an unknown key or a bad value.
void from_json(const nlohmann::json& j, RefinerOptions& o);

/// One refinement problem: a plan of K chunks of k steps.
struct RefineProblem {
  Eigen::MatrixXd head_actions;        ///< (K*k) x a, row per step (the head's decoding)
  int chunk = 0;                       ///< k
  std::vector<LatentState> waypoints;  ///< K+1 latents, z_0 (start) ... z_K (goal)
  Eigen::VectorXd action_low, action_high;  ///< a each, finite, low <= high
};

/// Outcome of Refiner::refine (always within bounds).
struct RefineResult {
  Eigen::MatrixXd actions;      ///< (K*k) x a, within [action_low, action_high]
  double initial_objective = 0; ///< at the head's actions (clipped to the bounds / norm limit)
  double objective = 0;         ///< at `actions` (<= initial_objective)
  double head_term = 0, smooth_term = 0, goal_term = 0;  ///< weighted parts of `objective`
  double initial_goal_term = 0;
  int evaluations = 0;
  std::string termination;      ///< NLopt result or exception name, e.g. "ftol_reached", "roundoff_limited"
  bool feasible = true;         ///< the per-step norm limit holds (always true without a limit)
  double time_ms = 0;
  /// refine()'s deadline passed: NLopt was stopped (termination "deadline"); `actions` is the best
  /// point seen by then, not the refined plan.
  bool deadline_exceeded = false;
};

/// Refines a plan's actions with NLopt (analytic gradients): close to the
/// head's actions, smooth, and with the forward model's total predicted
/// motion matching the path's total motion. Keeps the best feasible point
/// seen (returned even when NLopt stops on round-off or throws); the result
/// is clamped into the bounds. Const methods are thread-safe.
class Refiner {
 public:
  /// `model` may be null: the goal term is then dropped.
  explicit Refiner(std::shared_ptr<const ForwardModel> model, RefinerOptions options = {});

  /// Throws std::invalid_argument on bad input: shapes that do not match
  /// each other or the forward model, non-finite values, bad bounds or options.
  /// `deadline`: checked at every objective evaluation; once it passes NLopt is stopped and the
  /// result says so (RefineResult::deadline_exceeded). Until then the run is the one without it.
  RefineResult refine(const RefineProblem& problem, const Deadline& deadline = {}) const;

  /// The objective at `actions` ((K*k) x a); fills `gradient` (same shape) if
  /// not null. Validates like refine().
  double objective(const RefineProblem& problem, const Eigen::MatrixXd& actions,
                   Eigen::MatrixXd* gradient = nullptr) const;

  const RefinerOptions& options() const { return options_; }
  const ForwardModel* model() const { return model_.get(); }

 private:
  std::shared_ptr<const ForwardModel> model_;
  RefinerOptions options_;
};

}  // namespace stamo
