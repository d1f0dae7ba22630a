#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"

namespace stamo {

/// Shape of the latent dynamics model (the DINO-WM predictor's architecture): a small ViT over
/// tokens, either dense patch features (the DINO-WM baseline, bundle part "predictor") or the compact
/// StaMo latent (the Planner's "cem" search, bundle part "latent_predictor"). Each of `history`
/// frames contributes `tokens` tokens; the embedded action chunk (frameskip x action_dim) of that frame is added to
/// every one of its tokens; attention is causal over frames (a token sees its
/// own and earlier frames). The output for frame j is the prediction of the
/// features `frameskip` steps after frame j (residual on frame j).
struct LatentDynamicsOptions {
  int tokens = 64;       ///< N patch tokens per frame
  int feature_dim = 64;  ///< d per patch token
  int action_dim = 2;    ///< a
  int frameskip = 5;     ///< k: environment steps per chunk
  int history = 1;       ///< frames of context (1 or 3)
  int embed_dim = 64;    ///< transformer width
  int layers = 3;        ///< transformer blocks
  int heads = 4;         ///< attention heads (embed_dim % heads == 0)
  int mlp_dim = 128;     ///< hidden width of each block's MLP
  /// Throws std::invalid_argument naming the first value out of range.
  void validate() const;
};

/// Training settings of `train_predictor`.
struct PredictorTrainOptions {
  int steps = 3000;        ///< optimiser steps
  int batch = 64;
  double lr = 1e-3;        ///< peak learning rate (one-cycle cosine)
  double weight_decay = 1e-4;
  uint64_t seed = 0;
  int threads = 1;         ///< torch intra-op threads (0: leave as is); 1 is fastest on a loaded machine
  /// Throws std::invalid_argument naming the first value out of range (steps, batch >= 1; lr finite
  /// and > 0; weight_decay finite and >= 0; threads >= 0).
  void validate() const;
};

/// Dense features and actions of one episode, as training and evaluation use them.
struct FeatureEpisode {
  std::vector<MatrixRowF> features;  ///< T frames, each N x d
  MatrixRowF actions;                ///< T x a (actions.row(t) applied after frame t)
};

/// Held-out prediction error (mean squared error per feature element, in the
/// predictor's normalised feature units), next to the copy-last-frame baseline.
struct PredictorEval {
  double one_step_mse = 0;       ///< predicted vs true features k steps ahead
  double one_step_copy_mse = 0;  ///< features of the current frame vs k steps ahead
  double multi_step_mse = 0;     ///< autoregressive over `multi_steps` chunks
  double multi_step_copy_mse = 0;
  int multi_steps = 5;
  int one_step_samples = 0;
  int multi_step_samples = 0;
};

/// Learned dynamics over N x d token features (libtorch inside, pimpl).
/// Feature and action normalisation (per-channel mean/std of the training
/// features; action bounds to [-1, 1]) live inside: callers pass raw features
/// and raw actions. Const methods are thread-safe.
class LatentDynamics {
 public:
  /// A freshly initialised predictor; weights drawn from `seed`.
  explicit LatentDynamics(const LatentDynamicsOptions& options, uint64_t seed = 0);
  ~LatentDynamics();
  LatentDynamics(LatentDynamics&&) noexcept;
  LatentDynamics& operator=(LatentDynamics&&) noexcept;

  /// Loads a predictor file (or a bundle folder holding predictor.pt). Throws
  /// std::runtime_error naming the file if it is missing or not a predictor.
  static std::unique_ptr<LatentDynamics> load(const std::filesystem::path& dir_or_file);
  /// Writes the predictor (weights, options, normalisation, encoder hash)
  /// atomically; a folder gets predictor.pt.
  void save(const std::filesystem::path& dir_or_file) const;

  const LatentDynamicsOptions& options() const;
  int parameter_count() const;
  /// Hash of the encoder whose dense features this predictor was trained on:
  /// the bundle manifest's encoder file hash (EncoderSpec::hash), "" = unknown.
  const std::string& encoder_hash() const;
  void set_encoder_hash(const std::string& hash);
  /// Action bounds used to normalise actions (and to clip plans).
  const Eigen::VectorXf& action_low() const;
  const Eigen::VectorXf& action_high() const;
  void set_action_bounds(const Eigen::VectorXf& low, const Eigen::VectorXf& high);
  /// Per-channel mean / std of the training features (size d).
  void set_feature_normalisation(const Eigen::VectorXf& mean, const Eigen::VectorXf& std);

  /// Throws std::invalid_argument naming the shape unless `f` is N x d of this predictor.
  void check_features(const MatrixRowF& f, const std::string& what) const;

  /// One step for a batch: histories[b] holds up to `history` frames (oldest
  /// first; fewer are padded by repeating the oldest), chunks[b] is a k x a
  /// chunk applied after the newest frame. Returns the predicted features
  /// k steps after the newest frame, one N x d matrix per batch entry.
  std::vector<MatrixRowF> predict(const std::vector<std::vector<MatrixRowF>>& histories,
                                  const std::vector<MatrixRowF>& chunks) const;

  /// Autoregressive rollout of B candidate plans from one shared history, in
  /// one batched forward per chunk. plans: B x (H * k * a), chunk after chunk,
  /// row-major (k x a per chunk). Returns the mean squared error (normalised
  /// units) between the predicted final features and `goal`, per candidate.
  /// With `step_weights` (H values), the cost is instead the weighted sum of
  /// the MSE after every chunk (DynamicsSearchOptions::step_weights); throws
  /// std::invalid_argument if it has neither 0 nor H entries.
  Eigen::VectorXf rollout_cost(const std::vector<MatrixRowF>& history, const Eigen::MatrixXf& plans,
                               int horizon, const MatrixRowF& goal,
                               const std::vector<float>& step_weights = {}) const;

  /// Same cost for one plan (1 x H*k*a) and its gradient with respect to the raw actions.
  double rollout_cost_grad(const std::vector<MatrixRowF>& history, const Eigen::RowVectorXf& plan,
                           int horizon, const MatrixRowF& goal, Eigen::RowVectorXf* grad,
                           const std::vector<float>& step_weights = {}) const;

  /// Final predicted features of one plan (H chunks), for pictures and tests.
  MatrixRowF rollout(const std::vector<MatrixRowF>& history, const Eigen::RowVectorXf& plan,
                     int horizon) const;

  /// Mean squared error between two feature maps in normalised units.
  double feature_mse(const MatrixRowF& a, const MatrixRowF& b) const;

  struct Impl;

 private:
  friend double train_predictor(LatentDynamics&, const std::vector<FeatureEpisode>&,
                                const PredictorTrainOptions&,
                                const std::function<void(int, int, double)>&);
  friend PredictorEval evaluate_predictor(const LatentDynamics&, const std::vector<FeatureEpisode>&, int,
                                          int);
  std::unique_ptr<Impl> impl_;
};

/// Progress of training: (step, total, running loss).
using TrainProgress = std::function<void(int, int, double)>;

/// Teacher-forced MSE training on (features_t, chunk t..t+k-1, features_t+k)
/// windows of `train` (with history > 1, windows of history+1 frames k apart).
/// Sets the feature normalisation from `train` first. Throws
/// std::invalid_argument if no episode is long enough or shapes disagree.
/// Returns the final running training loss.
double train_predictor(LatentDynamics& predictor, const std::vector<FeatureEpisode>& train,
                       const PredictorTrainOptions& options, const TrainProgress& progress = {});

/// Held-out one-step and `multi_steps`-chunk autoregressive error, and the
/// copy-last-frame baseline, over every window of `valid` (start times every
/// `stride` steps).
PredictorEval evaluate_predictor(const LatentDynamics& predictor,
                                 const std::vector<FeatureEpisode>& valid, int multi_steps = 5,
                                 int stride = 1);

/// Sets the number of torch intra-op threads of this process (the predictor's
/// forward passes and training). Multi-threaded BLAS is slow when the CPU is
/// shared; 1 is a good default there.
void set_predictor_threads(int threads);

/// File name of the predictor inside a bundle folder ("predictor.pt").
inline constexpr const char* kPredictorFile = "predictor.pt";
/// File and bundle part of a predictor trained on the compact latent (T x D "features"),
/// which the Planner's "cem" search uses.
inline constexpr const char* kLatentPredictorFile = "latent_predictor.pt";
inline constexpr const char* kLatentPredictorPart = "latent_predictor";

}  // namespace stamo
