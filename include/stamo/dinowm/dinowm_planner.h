#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "stamo/dinowm/dinowm_defaults.h"
#include "stamo/latent/encoder.h"
#include "stamo/planner/deadline.h"
#include "stamo/optimize/dynamics_search.h"
#include "stamo/models/latent_dynamics.h"
#include "stamo/models/plan.h"

namespace stamo {

/// DINO-WM style planner: dense patch features, the learned predictor, and
/// CEM (or gradient descent) over H action chunks minimising the MSE between
/// the predicted final features and the goal's ("last" objective; "all" as an
/// option, DynamicsSearchOptions::objective). Actions
/// are clipped to the predictor's action bounds. Const methods are
/// thread-safe; randomness comes only from the generator passed in.
class DinoWmPlanner {
 public:
  /// `encoder` provides dense_features; throws std::invalid_argument if its
  /// dense shape (EncoderInfo::dense_tokens x dense_dim) differs from the
  /// predictor's, naming both shapes. (The encoder hash is checked by
  /// load_dinowm_planner against the bundle manifest.) `defaults`: the
  /// bundle's search defaults (its "dinowm" section), kept for callers.
  DinoWmPlanner(std::shared_ptr<const Encoder> encoder, std::shared_ptr<const LatentDynamics> predictor,
                DinoWmBundleDefaults defaults = {});

  const LatentDynamics& predictor() const { return *predictor_; }
  const Encoder& encoder() const { return *encoder_; }
  /// The bundle's DINO-WM search defaults (empty keys: the bundle sets none).
  const DinoWmBundleDefaults& bundle_defaults() const { return defaults_; }

  /// Plans from a start and a goal image. PlanResult::actions has H*k rows
  /// (environment steps), chunk = k; waypoints hold nothing (no compact
  /// latent). Bad images give status kInvalidInput with a message; bad
  /// options throw std::invalid_argument.
  PlanResult plan(const cv::Mat& start, const cv::Mat& goal, const DynamicsSearchOptions& options,
                  std::mt19937_64& rng, DynamicsSearchInfo* info = nullptr) const;

  /// Plans from features: `history` frames (oldest first; the newest is the
  /// current one) and the goal's features. `warm_start` (optional, (H*k) x a
  /// raw actions) seeds the CEM mean / the GD initialisation (MPC re-use of
  /// the previous plan shifted by the executed chunks).
  PlanResult plan_features(const std::vector<MatrixRowF>& history, const MatrixRowF& goal,
                           const DynamicsSearchOptions& options, std::mt19937_64& rng,
                           DynamicsSearchInfo* info = nullptr, const Eigen::MatrixXd* warm_start = nullptr) const;

 private:
  std::shared_ptr<const Encoder> encoder_;
  std::shared_ptr<const LatentDynamics> predictor_;
  DinoWmBundleDefaults defaults_;
};

/// Loads the DINO-WM parts of a bundle: the bundle's encoder, its
/// "predictor" part (predictor.pt) and its search defaults (the manifest's
/// "dinowm" section, dinowm_defaults.h). Throws std::runtime_error naming what is
/// missing (no predictor part / file), mismatched (predictor trained for
/// another encoder hash or feature shape, both sides named) or malformed (the
/// "dinowm" section: the key and value).
DinoWmPlanner load_dinowm_planner(const std::string& bundle_dir);

}  // namespace stamo
