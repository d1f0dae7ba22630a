#pragma once

#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/models/mlp_head.h"
#include "stamo/models/ridge.h"
#include "stamo/models/tuples.h"

namespace stamo {

/// One kind of per-frame features with its training and held-out episodes.
struct FeatureSet {
  std::string name;                     ///< "stamo", "dense", "pixels", "state", ...
  std::vector<EpisodeFeatures> train;   ///< split again into fit / validation by episode
  std::vector<EpisodeFeatures> test;    ///< held-out episodes: the reported MSE
};

/// Options of a linear-probing run (the paper's LP-MSE figure).
struct ProbeOptions {
  std::vector<int> horizons = {1, 2, 4, 8};
  bool with_state = false;  ///< head input [dz, z] instead of dz
  bool ridge = true;        ///< fit the linear (ridge) head
  bool mlp = true;          ///< fit the MLP head
  RidgeOptions ridge_options;
  MlpOptions mlp_options;
  /// Every val_every-th training episode is the validation split (lambda,
  /// early stopping); the reported MSE is on FeatureSet::test.
  int val_every = 10;
  int max_train_tuples = 0; ///< subsample the fit tuples (0: all)
  uint64_t seed = 0;
  /// Throws std::invalid_argument naming the first value out of range (horizons non-empty, each
  /// >= 1; at least one head; val_every >= 2; max_train_tuples >= 0; the heads' own options).
  void validate() const;
};

/// One measured cell: held-out MSE per action element.
struct ProbeEntry {
  std::string features;  ///< FeatureSet::name, or "mean action"
  std::string head;      ///< "linear", "mlp", or "-" for the mean action
  int horizon = 0;
  double test_mse = 0;
  double val_mse = 0;
  int train_tuples = 0, test_tuples = 0;
  double seconds = 0;    ///< fit time
};

/// All cells of a probing run.
struct ProbeReport {
  std::vector<int> horizons;
  std::vector<ProbeEntry> entries;
  /// Held-out MSE of (features, head) at horizon k; NaN if not measured.
  double mse(const std::string& features, const std::string& head, int horizon) const;
  /// Rows "features / head" in first-seen order.
  std::vector<std::pair<std::string, std::string>> rows() const;
  /// Display scale 10^n that puts the mean-action MSE in [1, 10).
  double display_scale() const;
  /// Markdown table, MSE per action element x display_scale(), units stated
  /// in the caption line (`units`: e.g. "m^2").
  std::string markdown(const std::string& units = "(action units)^2") const;
  nlohmann::json to_json() const;
  /// `units` with the display scale in front ("1e-5 (action units)^2"; no prefix at scale 1).
  std::string scaled_units(const std::string& units) const;
  /// The report to_json() wrote (horizons, entries with features, head, horizon and test_mse; the
  /// other fields of an entry are optional). Throws std::invalid_argument naming what is missing.
  static ProbeReport from_json(const nlohmann::json& j);
};

/// Fits identical heads on every feature set at every horizon and measures
/// held-out MSE, plus the mean-action floor (predicting the training mean).
/// `progress(message)` after each fit. Throws std::invalid_argument if a
/// feature set has no tuples at some horizon.
ProbeReport run_probe(const std::vector<FeatureSet>& sets, const ProbeOptions& options,
                      const std::function<void(const std::string&)>& progress = {});

/// A line plot (MSE x scale over horizon, one line per features/head row,
/// log2 horizon axis, axis labels, legend, title), RGB CV_8UC3.
cv::Mat plot_probe(const ProbeReport& report, const std::string& title,
                   const std::string& units = "(action units)^2");

}  // namespace stamo
