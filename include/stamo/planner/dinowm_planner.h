#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "stamo/latent/encoder.h"
#include "stamo/planner/deadline.h"
#include "stamo/planner/dinowm_predictor.h"
#include "stamo/planner/plan.h"

namespace stamo {

/// Options of a DINO-WM planning call (defaults are DINO-WM's CEM settings).
struct DinoWmPlanOptions {
  std::string method = "cem";  ///< "cem" or "gd" (gradient descent through the predictor)
  int horizon = 5;             ///< H chunks of k actions
  int samples = 300;           ///< CEM candidates per iteration
  int topk = 30;               ///< CEM elites
  int iterations = 30;         ///< CEM iterations
  double init_std = 1.0;       ///< initial std in normalised action units (the bounds map to [-1, 1])
  double min_std = 0.0;        ///< lower bound on the CEM std (normalised units)
  int gd_steps = 100;          ///< gradient-descent iterations
  double gd_lr = 0.05;         ///< step size (normalised action units)
  int gd_restarts = 1;         ///< independent random initialisations; the best is kept
  /// "last": MSE of the predicted final features to the goal's (DINO-WM's default). "all": the
  /// predicted features after every chunk count, chunk i (0-based) weighted objective_base^i and the
  /// weights normalised to sum 1 (DINO-WM's "all" mode), so reaching the goal early pays.
  std::string objective = "last";
  double objective_base = 2.0;  ///< "all": weight ratio of consecutive chunks (DINO-WM: 2)
  /// Per-chunk weights of the objective for `horizon` chunks: empty for "last", else as above.
  std::vector<float> step_weights() const;
  /// Throws std::invalid_argument naming the first value out of range.
  void validate() const;
};

/// Reads the keys present in `j` (method, horizon, samples, topk, iterations, init_std, min_std,
/// gd_steps, gd_lr, gd_restarts, objective, objective_base) into `o`, keeping the others. Throws std::invalid_argument on a
/// non-object, an unknown key or a value of the wrong type (ranges: DinoWmPlanOptions::validate).
void from_json(const nlohmann::json& j, DinoWmPlanOptions& o);

/// Diagnostics of one DINO-WM planning call.
struct DinoWmPlanInfo {
  double cost = 0;                ///< final objective (MSE of predicted vs goal features, normalised)
  std::vector<double> cost_trace; ///< best cost after each iteration
  int rollouts = 0;               ///< candidate plans evaluated by the predictor
  double longest_step_ms = 0;     ///< the longest CEM iteration (gradient step) of the call
  double encode_ms = 0, search_ms = 0, total_ms = 0;
};

/// DINO-WM style planner: dense patch features, the learned predictor, and
/// CEM (or gradient descent) over H action chunks minimising the MSE between
/// the predicted final features and the goal's ("last" objective; "all" as an
/// option, DinoWmPlanOptions::objective). Actions
/// are clipped to the predictor's action bounds. Const methods are
/// thread-safe; randomness comes only from the generator passed in.
class DinoWmPlanner {
 public:
  /// `encoder` provides dense_features; throws std::invalid_argument if its
  /// dense shape (EncoderInfo::dense_tokens x dense_dim) differs from the
  /// predictor's, naming both shapes. (The encoder hash is checked by
  /// load_dinowm_planner against the bundle manifest.)
  DinoWmPlanner(std::shared_ptr<const Encoder> encoder, std::shared_ptr<const DinoWmPredictor> predictor);

  const DinoWmPredictor& predictor() const { return *predictor_; }
  const Encoder& encoder() const { return *encoder_; }

  /// Plans from a start and a goal image. PlanResult::actions has H*k rows
  /// (environment steps), chunk = k; waypoints hold nothing (no compact
  /// latent). Bad images give status kInvalidInput with a message; bad
  /// options throw std::invalid_argument.
  PlanResult plan(const cv::Mat& start, const cv::Mat& goal, const DinoWmPlanOptions& options,
                  std::mt19937_64& rng, DinoWmPlanInfo* info = nullptr) const;

  /// Plans from features: `history` frames (oldest first; the newest is the
  /// current one) and the goal's features. `warm_start` (optional, (H*k) x a
  /// raw actions) seeds the CEM mean / the GD initialisation (MPC re-use of
  /// the previous plan shifted by the executed chunks).
  PlanResult plan_features(const std::vector<MatrixRowF>& history, const MatrixRowF& goal,
                           const DinoWmPlanOptions& options, std::mt19937_64& rng,
                           DinoWmPlanInfo* info = nullptr, const Eigen::MatrixXd* warm_start = nullptr) const;

 private:
  std::shared_ptr<const Encoder> encoder_;
  std::shared_ptr<const DinoWmPredictor> predictor_;
};

/// The DINO-WM search (CEM or gradient descent over H chunks, "last" or "all" objective) through any
/// predictor, on whatever features it was trained on: the dense patch features for the baseline
/// (DinoWmPlanner::plan_features calls this), or the compact StaMo latent (2 tokens x D) for the
/// Planner's "cem" search. Arguments as DinoWmPlanner::plan_features. `deadline`: checked before
/// every CEM iteration (every gradient step): the search stops with kDeadlineExceeded once it has
/// passed, or when the longest step so far (before the first: `step_ms_estimate`, e.g. the
/// DinoWmPlanInfo::longest_step_ms of an earlier call) would not fit in what is left (a step, one
/// batched rollout, cannot be interrupted). Until then the search is the one without a deadline.
PlanResult predictor_search(const DinoWmPredictor& predictor, const std::vector<MatrixRowF>& history,
                            const MatrixRowF& goal, const DinoWmPlanOptions& options, std::mt19937_64& rng,
                            DinoWmPlanInfo* info = nullptr, const Eigen::MatrixXd* warm_start = nullptr,
                            const Deadline& deadline = {}, double step_ms_estimate = 0);

/// Loads the DINO-WM parts of a bundle: the bundle's encoder and its
/// "predictor" part (predictor.pt). Throws std::runtime_error naming what is
/// missing (no predictor part / file) or mismatched (predictor trained for
/// another encoder hash or feature shape), both sides named.
DinoWmPlanner load_dinowm_planner(const std::string& bundle_dir);

}  // namespace stamo
