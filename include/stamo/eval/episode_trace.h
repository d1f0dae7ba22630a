#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "stamo/eval/episode_planner.h"
#include "stamo/sim/environment.h"

namespace stamo {

/// One planning call of an episode as TracingEpisodePlanner records it.
struct TracedCall {
  int step = 0;               ///< environment steps taken before the call
  Eigen::VectorXd state;      ///< the environment's state at the call
  Eigen::MatrixXd actions;    ///< the plan's actions (a row per environment step; empty if it failed)
  bool ok = false;            ///< the plan's status was kOk
  /// EpisodePlanner::last_cost after the call (DINO-WM: its predicted final cost); NaN if none.
  double predicted_cost = std::numeric_limits<double>::quiet_NaN();
};

/// An EpisodePlanner that forwards every call to `inner` and records each planning call with the
/// state of `env` at that moment (the environment run_episode steps). Both must outlive it.
class TracingEpisodePlanner final : public EpisodePlanner {
 public:
  TracingEpisodePlanner(EpisodePlanner& inner, const sim::Environment& env) : inner_(inner), env_(env) {}
  /// Forgets the calls of the previous episode, then starts `inner`'s.
  void begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) override;
  PlanResult plan(const cv::Mat& current_image) override;
  nlohmann::json settings() const override { return inner_.settings(); }
  double last_cost() const override { return inner_.last_cost(); }
  double cost_of(const cv::Mat& image) const override { return inner_.cost_of(image); }
  /// The calls of the current episode, in order.
  const std::vector<TracedCall>& calls() const { return calls_; }

 private:
  EpisodePlanner& inner_;
  const sim::Environment& env_;
  std::vector<TracedCall> calls_;
};

}  // namespace stamo
