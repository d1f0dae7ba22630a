#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/encoder.h"
#include "stamo/models/latent_dynamics.h"

namespace stamo {

/// What a LatentDynamics predictor is trained on.
enum class PredictorFeatures {
  kDense,   ///< the encoder's dense patch features: the DINO-WM baseline's "predictor" part
  kLatent,  ///< the T x D StaMo latent: the planner's "latent_predictor" part (its "cem" search)
};
/// "dense", "latent" (the --features spelling).
std::string_view to_string(PredictorFeatures f);
/// Inverse of to_string; throws std::invalid_argument naming the value and the valid names.
PredictorFeatures parse_predictor_features(std::string_view name);

/// How train_bundle_predictor trains a bundle's dynamics predictor.
struct PredictorTrainingOptions {
  PredictorFeatures features = PredictorFeatures::kDense;
  int frameskip = 0;  ///< actions per chunk k (0: the bundle's chunk)
  int history = 1;    ///< frames of context: 1 or 3
  int steps = 3000;   ///< optimiser steps
  int batch = 64;
  double lr = 1e-3;   ///< peak learning rate
  uint64_t seed = 0;  ///< initialisation and batch sampling
  int embed = 64;     ///< transformer width
  int layers = 3;     ///< transformer blocks
  int threads = 2;    ///< torch threads

  /// Throws std::invalid_argument naming the first bad field and its value.
  void validate() const;
};

/// What train_bundle_predictor trained, measured on the held-out episodes, and wrote.
struct PredictorTrainingReport {
  std::string part;          ///< "predictor" or "latent_predictor"
  std::string file;          ///< file name inside the bundle
  LatentDynamicsOptions model;
  int params = 0;
  double train_seconds = 0;
  double final_train_loss = 0;
  PredictorEval eval;        ///< held-out one- and 5-chunk errors against copying the last frame
  double nn_state_error = 0, copy_state_error = 0;  ///< see dynamics_nn_picture
  cv::Mat picture;           ///< dynamics_nn_picture of 6 held-out rows (RGB)
  std::string extra;         ///< the part's manifest entry (JSON object text)
};

/// Features (or, with kLatent, the T x D latents) of a list of dataset episodes, with their
/// actions; the episodes themselves go to `keep` when it is given. `progress(done, total)`
/// after each episode.
std::vector<FeatureEpisode> dynamics_feature_episodes(const Encoder& enc, const data::Dataset& ds,
                                                      const std::vector<int>& indices,
                                                      std::vector<data::Episode>* keep, PredictorFeatures features,
                                                      const std::function<void(int, int)>& progress = {});

/// What a predictor learned: for `rows` held-out transitions (picked with `seed`), the current
/// frame, the true frame one chunk (and `multi` chunks) later, and the held-out frame whose
/// features are nearest to each prediction (an RGB picture); fills the mean state distance of
/// the nearest frame (and of the current frame) to the truth over max(rows, 24) transitions.
/// Throws std::invalid_argument if no episode is longer than multi chunks.
cv::Mat dynamics_nn_picture(const LatentDynamics& p, const std::vector<FeatureEpisode>& feats,
                            const std::vector<data::Episode>& eps, int rows, int multi, uint64_t seed,
                            double* nn_state_err, double* copy_state_err);

/// Trains a LatentDynamics predictor on the training episodes of the dataset `data` with the
/// features of the bundle's encoder, evaluates it on the held-out episodes and commits it as the
/// bundle's "predictor" (dense) or "latent_predictor" (latent) part in one BundleUpdate
/// (replacing the one it has). Throws std::invalid_argument for bad options, an unreadable
/// bundle or dataset, a dataset of another environment or action dimension, or an encoder
/// without dense features; std::runtime_error on I/O or an encoder that changed meanwhile.
/// `encode_progress(done, total)` after each episode's features, `train_progress(step, total,
/// loss)` after training steps. Deterministic for a seed up to multi-threaded float reductions.
PredictorTrainingReport train_bundle_predictor(
    const std::filesystem::path& bundle, const std::filesystem::path& data, const PredictorTrainingOptions& options,
    const std::function<void(int, int)>& encode_progress = {},
    const std::function<void(int, int, double)>& train_progress = {});

}  // namespace stamo
