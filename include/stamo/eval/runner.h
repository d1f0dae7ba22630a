#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <nlohmann/json_fwd.hpp>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/models/plan.h"
#include "stamo/sim/environment.h"

namespace stamo {

class Planner;
class EpisodePlanner;

/// How an episode executes plans. Its name is the spelling of `--mode` and of reports' "mode".
enum class RunMode {
  kOpen,  ///< "open": plan once, execute the whole plan
  kMpc,   ///< "mpc": closed loop, replan after every replan_every chunks
};
/// "open", "mpc".
std::string_view to_string(RunMode mode);
/// Inverse of to_string; throws std::invalid_argument "unknown mode 'x' (open, mpc)" (x printable()).
RunMode parse_run_mode(std::string_view name);
/// JSON spelling: the name; reading parses it (std::invalid_argument as parse_run_mode, or for a
/// non-string).
void to_json(nlohmann::json& j, RunMode v);
void from_json(const nlohmann::json& j, RunMode& v);

/// How plans are executed in an environment.
struct RunOptions {
  RunMode mode = RunMode::kMpc;
  int replan_every = 1;      ///< mpc: chunks executed between two plans (>= 1)
  int max_steps = 0;         ///< step budget (0: the environment's max_episode_steps())
  /// The Planner overload of run_episode: options of every planning call
  /// (StamoEpisodeOptions::plan).
  PlanOptions plan;
  /// The Planner overload of run_episode: mpc, when a plan finds no latent
  /// path, replan with the straight line instead of giving up
  /// (StamoEpisodeOptions::straight_fallback).
  bool straight_fallback = true;
  /// Keep the image observed at every planning call, and the last one, in RunResult::frames.
  bool keep_frames = false;
  /// Throws std::invalid_argument naming the value: mode open or mpc, replan_every >= 1,
  /// max_steps >= 0, plan.validate().
  void validate() const;
};

/// Outcome of one episode.
struct RunResult {
  bool success = false;
  int steps = 0;         ///< environment steps taken
  int plans = 0;         ///< planning calls made
  int failed_plans = 0;  ///< calls that did not return kOk
  int ompl_plans = 0;    ///< plans whose path was a detour (OMPL or roadmap)
  double plan_ms = 0;    ///< total planning time (the sum of call_ms)
  std::vector<double> call_ms;  ///< wall-clock time of each planning call, in order
  std::string message;   ///< why the episode ended if not by success
  /// Distance over the goal indices at the end.
  double final_distance = 0;
  /// With RunOptions::keep_frames: the image at each planning call, then the final image.
  std::vector<cv::Mat> frames;
};

/// Renders `env` as if in `state` (restoring the current state afterwards):
/// the goal image of an episode.
cv::Mat render_state(sim::Environment& env, const Eigen::VectorXd& state,
                     const sim::RenderOptions& render = {});

/// Distance between the current state and `goal_state` over goal_indices().
double goal_distance(const sim::Environment& env, const Eigen::VectorXd& goal_state);

/// The episode loop of every planner: starts `planner`'s episode
/// (begin_episode with `goal_image`, `episode_seed`, `options`), then in `env`
/// (already reset, with its goal set to the episode's goal state) renders the
/// current image with `render` (the planner's input size), plans, and executes
/// the whole plan (open) or replan_every x chunk actions (mpc), until
/// env.success(), the step budget, a failed plan, or (open loop) the end of the
/// plan. Each planning call is timed (RunResult::call_ms). Throws
/// std::invalid_argument on bad options.
RunResult run_episode(EpisodePlanner& planner, sim::Environment& env, const cv::Mat& goal_image,
                      uint64_t episode_seed, const RunOptions& options, const sim::RenderOptions& render = {});

/// run_episode with the StaMo planner: a StamoEpisodePlanner with
/// options.plan and options.straight_fallback (PlanOptions::seed as given).
RunResult run_episode(const Planner& planner, sim::Environment& env, const cv::Mat& goal_image,
                      const RunOptions& options, const sim::RenderOptions& render = {});

/// Where an episode's goal comes from. Its name is the spelling of `--goals` and of reports' "goals".
enum class GoalKind {
  kDset,    ///< "dset": the state an expert segment from the start ends in (DINO-WM's dset goals)
  kRandom,  ///< "random": the environment's own goal sampler
};
/// "dset", "random".
std::string_view to_string(GoalKind kind);
/// Inverse of to_string; throws std::invalid_argument "unknown goals 'x' (dset, random)" (x printable()).
GoalKind parse_goal_kind(std::string_view name);

/// How `stamo eval` picks the goal of an episode.
struct GoalOptions {
  GoalKind kind = GoalKind::kDset;
  int segment_steps = 0;      ///< dset: expert steps from the start (0: max_episode_steps / 2)
  double expert_noise = 0.0;  ///< dset: action noise of the expert
  /// Throws std::invalid_argument naming the value: kind dset or random, segment_steps >= 0,
  /// expert_noise finite and >= 0.
  void validate() const;
};

/// Resets `env` with `seed` and sets its goal as `goals` says: kDset rolls
/// the expert policy from the start for segment_steps and takes the state it
/// ends in (DINO-WM's dset goals), then puts the env back at the start;
/// kRandom draws the environment's own sampler. Returns the goal state. Throws
/// std::invalid_argument for a kind other than kDset / kRandom.
Eigen::VectorXd make_episode_goal(sim::Environment& env, uint64_t seed, const GoalOptions& goals);

}  // namespace stamo
