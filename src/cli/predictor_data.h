// Dataset features for the DINO-WM style predictor, shared by `stamo
// train-predictor` (which defines them) and `stamo compare`.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/encoder.h"
#include "stamo/models/latent_dynamics.h"

namespace stamo::cli {

/// Dense features (or, with `latent`, the T x D latents) of a list of dataset
/// episodes; the episodes themselves go to `keep` when it is given.
std::vector<FeatureEpisode> dinowm_feature_episodes(const Encoder& enc, const data::Dataset& ds,
                                                    const std::vector<int>& indices,
                                                    std::vector<data::Episode>* keep = nullptr,
                                                    bool latent = false);

/// What the predictor learned: for `rows` held-out transitions, the current
/// frame, the true frame one chunk (and `multi` chunks) later, and the held-out
/// frame whose features are nearest to the prediction (RGB picture); fills the
/// mean state distance of that frame (and of the current frame) to the truth.
cv::Mat dinowm_nn_picture(const LatentDynamics& p, const std::vector<FeatureEpisode>& feats,
                          const std::vector<data::Episode>& eps, int rows, int multi, uint64_t seed,
                          double* nn_state_err, double* copy_state_err);

}  // namespace stamo::cli
