#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/latent/image_metrics.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo {

/// Unsupervised training of the built-in encoder from static frames
/// (shuffled single images: no pairs, actions or states).
struct EncoderTrainingOptions {
  StamoEncoderOptions model;       ///< architecture (T, D, ...)
  int steps = 7000;                ///< optimiser steps
  int batch = 32;
  double lr = 1e-3;                ///< peak of the one-cycle schedule (Adam)
  double warmup_fraction = 0.3;    ///< one-cycle: share of steps spent rising to lr
  uint64_t seed = 0;               ///< initial weights and batch sampling
  int threads = 2;                 ///< at::set_num_threads during training
  float fg_weight = 10.f;          ///< loss weight of foreground pixels (background = 1)
  float fg_threshold = 0.1f;       ///< foreground: max channel |frame - background| above this (in [0,1])
  double freeze_backbone_at = 0.6; ///< the backbone is frozen from this fraction of steps on (1 = never)
  int checkpoint_every = 500;      ///< steps between checkpoints (0 = none)
  int background_frames = 1000;    ///< frames used for the median background
  /// Throws std::invalid_argument naming the value: steps, batch, threads >= 1; lr > 0 and finite;
  /// warmup_fraction, fg_threshold and freeze_backbone_at in [0, 1]; fg_weight >= 0;
  /// checkpoint_every >= 0; background_frames >= 1; and model.validate().
  void validate() const;
};

/// Reported after every step.
struct TrainingProgress {
  int step = 0;            ///< steps done
  int steps = 0;           ///< total
  float loss = 0;          ///< this step's weighted MSE
  float loss_ema = 0;      ///< exponential moving average (0.98)
  double lr = 0;
  bool backbone_frozen = false;
};

/// What train_stamo_encoder returns.
struct TrainingResult {
  StamoEncoder encoder;
  cv::Mat background;        ///< per-pixel median background (RGB CV_8UC3) of group 0
  std::vector<cv::Mat> backgrounds;  ///< one per frame group
  float first_loss_ema = 0;  ///< loss EMA after the first 50 steps (or fewer)
  float final_loss_ema = 0;
  int steps_done = 0;
  int resumed_from = 0;      ///< step of the checkpoint resumed from (0 = fresh)
  double seconds = 0;        ///< wall time of this run
};

/// Trains a StamoEncoder on `frames` (RGB CV_8UC3, resized to the model's size).
/// With a non-empty `checkpoint`, writes it every checkpoint_every steps
/// (atomically) and, when `resume` is set and the file exists, continues from
/// it (options must match). `progress` (optional) is called after each step.
/// `groups` (empty, or one id in [0, G) per frame) gives frames from different
/// scenes (datasets) their own median background for the foreground weight.
TrainingResult train_stamo_encoder(const std::vector<cv::Mat>& frames, const EncoderTrainingOptions& options,
                                   const std::filesystem::path& checkpoint = {}, bool resume = false,
                                   const std::function<void(const TrainingProgress&)>& progress = {},
                                   const std::vector<int>& groups = {});

}  // namespace stamo
