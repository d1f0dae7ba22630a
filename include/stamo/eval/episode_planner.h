#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/optimize/dynamics_search.h"
#include "stamo/models/plan.h"

namespace stamo {

class Planner;
class DinoWmPlanner;
struct RunOptions;

/// A planner as the episode loop (run_episode) drives it: told the goal once
/// per episode, then asked for a plan from each current image. Implemented by
/// StamoEpisodePlanner and DinoWmEpisodePlanner, so every planner is measured
/// by the same loop. Not thread-safe: an instance holds one episode's state.
class EpisodePlanner {
 public:
  virtual ~EpisodePlanner() = default;
  /// Starts an episode towards `goal_image` (RGB CV_8UC3, the planner's input
  /// size). `episode_seed` is the environment seed of the episode; `run` the
  /// loop's options (mode, replan_every). Forgets the previous episode.
  virtual void begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) = 0;
  /// One planning call from the current image. Planning failures are values
  /// (PlanResult::status), as Planner::plan's.
  virtual PlanResult plan(const cv::Mat& current_image) = 0;
  /// What the planner runs with, for reports: every option that decides its plans
  /// (for a CEM search: method, horizon, samples, topk, iterations).
  virtual nlohmann::json settings() const = 0;
  /// The planner's own predicted final cost of its last plan (DINO-WM: the search objective, a
  /// normalised feature MSE); NaN for a planner that predicts none, or before the first plan.
  virtual double last_cost() const { return std::numeric_limits<double>::quiet_NaN(); }
  /// The cost the planner's objective gives an observed image against the episode's goal (DINO-WM:
  /// the normalised feature MSE of its dense features to the goal's, what last_cost predicts for a
  /// plan's end); NaN for a planner without one. Call after begin_episode.
  virtual double cost_of(const cv::Mat& image) const {
    (void)image;
    return std::numeric_limits<double>::quiet_NaN();
  }
};

/// The options of a dynamics search as a JSON object (every field of DynamicsSearchOptions).
nlohmann::json search_settings(const DynamicsSearchOptions& o);

/// How the StaMo planner is called in episodes.
struct StamoEpisodeOptions {
  PlanOptions plan;  ///< options of every planning call
  /// mpc: when a plan finds no latent path (kNoPath), replan with the straight line
  /// (path_planner "none") in the same call instead of giving up.
  bool straight_fallback = true;
  /// PlanOptions::seed of every call is the episode's seed (`stamo compare`), instead
  /// of plan.seed for every episode (`stamo eval`).
  bool seed_per_episode = false;
  /// Throws std::invalid_argument as plan.validate() does.
  void validate() const;
};

/// The StaMo planner in episodes: Planner::plan from the current image to the goal.
class StamoEpisodePlanner final : public EpisodePlanner {
 public:
  /// `planner` must outlive this object.
  StamoEpisodePlanner(const Planner& planner, StamoEpisodeOptions options);
  void begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) override;
  PlanResult plan(const cv::Mat& current_image) override;
  /// path_planner, head, refine, refiner, search (and search_options for "cem"),
  /// max_waypoints, straight_fallback, seed ("episode" or the number).
  nlohmann::json settings() const override;

 private:
  const Planner& planner_;
  StamoEpisodeOptions options_;
  PlanOptions episode_plan_;
  bool fallback_ = false;
  cv::Mat goal_;
};

/// The DINO-WM baseline in episodes: the dense features of the last
/// `history` planning images (the predictor's history length) and the goal's,
/// CEM (or GD) with a generator seeded per episode (episode seed ^
/// 0xD1B54A32D192ED03); in mpc each plan after the first is warm-started with
/// the previous plan shifted by the executed chunks (replan_every x frameskip
/// steps). PlanResult::timings.encode_ms is the current image's encoding.
class DinoWmEpisodePlanner final : public EpisodePlanner {
 public:
  /// `planner` must outlive this object; `options` are validated (std::invalid_argument).
  DinoWmEpisodePlanner(const DinoWmPlanner& planner, DynamicsSearchOptions options);
  void begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) override;
  PlanResult plan(const cv::Mat& current_image) override;
  /// search_settings of the options ("horizon": "auto" after use_episode_horizons), and the
  /// predictor's history and frameskip.
  nlohmann::json settings() const override;
  /// The final objective of the last plan (DynamicsSearchInfo::cost); NaN before the first.
  double last_cost() const override { return last_cost_; }
  /// feature_mse of the image's dense features to the goal's (normalised units, as the search's cost).
  double cost_of(const cv::Mat& image) const override;
  /// The horizon (chunks) of the plans of the episodes that follow; validated as
  /// DynamicsSearchOptions (std::invalid_argument).
  void set_horizon(int chunks);
  /// The horizon is set per episode (set_horizon): settings() names it "auto".
  void use_episode_horizons() { episode_horizons_ = true; }
  /// The options the next plan runs with.
  const DynamicsSearchOptions& options() const { return options_; }

 private:
  const DinoWmPlanner& planner_;
  DynamicsSearchOptions options_;
  bool episode_horizons_ = false;
  double last_cost_ = std::numeric_limits<double>::quiet_NaN();
  std::mt19937_64 rng_;
  MatrixRowF goal_;
  std::vector<MatrixRowF> history_;
  Eigen::MatrixXd warm_;
  bool have_warm_ = false;
  bool open_ = false;
  int replan_every_ = 1;
};

}  // namespace stamo
