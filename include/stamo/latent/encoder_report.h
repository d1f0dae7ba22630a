#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo {

/// The empty scene the foreground is measured against. Its name is the spelling of
/// `--background` and of the report's "background".
enum class ForegroundBackground {
  kDataset,  ///< "dataset": one median of the train frames
  kEpisode,  ///< "episode": each held-out episode's own median (the table colour changes per episode)
};
/// "dataset", "episode".
std::string_view to_string(ForegroundBackground b);
/// Inverse of to_string; throws std::invalid_argument "unknown background 'x' (dataset, episode)" (x
/// escaped, cut).
ForegroundBackground parse_foreground_background(std::string_view name);

/// What `stamo encoder-report` measures.
struct EncoderReportOptions {
  int max_train_episodes = 200;   ///< ridge fits use at most this many train episodes
  int max_valid_episodes = 40;    ///< held-out episodes evaluated
  std::vector<int> horizons{1, 4};///< k of the motion readouts z(t+k) - z(t)
  std::vector<std::string> state_names;  ///< coordinates to read out (empty: positions, see below)
  float fg_threshold = 0.1f;      ///< foreground: max channel |frame - background| above this
  /// The empty scene the foreground is measured against: "dataset" (one median
  /// of train frames) or "episode" (the median of each held-out episode's own
  /// frames: under visual variation the table colour changes per episode).
  ForegroundBackground background = ForegroundBackground::kDataset;
  uint64_t seed = 0;              ///< background sampling and the ridge lambda split
  /// Throws std::invalid_argument naming the value: max_train_episodes and max_valid_episodes >= 1,
  /// horizons non-empty and each >= 1, fg_threshold in [0, 1], background dataset or episode.
  void validate() const;
};

/// Ridge R^2 on held-out episodes, one entry per state coordinate.
struct Readout {
  std::vector<std::string> names;
  std::vector<double> r2;
  double mean_r2 = 0, min_r2 = 0;
  double lambda = 0;   ///< chosen on a split of the train episodes
  int feature_dim = 0;
  int train_samples = 0, valid_samples = 0;
};

/// State and motion readouts of one kind of features.
struct FeatureReadouts {
  std::string features;           ///< "latent", "dense", "pooled_pixels"
  std::string description;        ///< e.g. "2x32 latent"
  Readout state;
  std::map<int, Readout> motion;  ///< by horizon k
};

/// Everything `stamo encoder-report` prints.
struct EncoderReport {
  std::string dataset, env, encoder_hash;
  int tokens = 0, dim = 0;
  int valid_episodes = 0, valid_frames = 0, train_episodes = 0;
  double psnr = 0, ssim = 0, fg_psnr = 0;  ///< held-out reconstructions
  double fg_fraction = 0;                  ///< share of held-out pixels that are foreground
  ForegroundBackground background = ForegroundBackground::kDataset;  ///< EncoderReportOptions::background used
  std::vector<FeatureReadouts> readouts;   ///< latent, dense, pooled_pixels
  double seconds = 0;
};

/// Default readout coordinates: state names ending in _x, _y or _z (positions;
/// velocities such as ee_vx and orientations are left out); coordinates that
/// hardly vary in the train episodes are dropped later.
std::vector<std::string> default_readout_names(const std::vector<std::string>& state_names);

/// Measures `encoder` on `dataset` (train episodes for fits and background,
/// held-out episodes for scores). Throws std::invalid_argument if a requested
/// state name does not exist (naming it and the known ones).
EncoderReport encoder_report(const StamoEncoder& encoder, const data::Dataset& dataset,
                             const EncoderReportOptions& options = {},
                             const std::function<void(const std::string&)>& progress = {});

/// Ridge regression with standardised features, lambda chosen on a split:
/// fits on (x_train, y_train) and returns R^2 per column of y_valid.
/// `groups` (one id per train row) keeps a group on one side of the lambda split.
Readout ridge_readout(const Eigen::MatrixXd& x_train, const Eigen::MatrixXd& y_train, const std::vector<int>& groups,
                      const Eigen::MatrixXd& x_valid, const Eigen::MatrixXd& y_valid, uint64_t seed);

}  // namespace stamo
