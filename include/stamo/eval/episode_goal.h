#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "stamo/eval/runner.h"
#include "stamo/sim/environment.h"

namespace stamo {

/// An episode's goal and how many expert steps it lies from the start.
struct EpisodeGoal {
  Eigen::VectorXd state;  ///< the goal state (as make_episode_goal returns it)
  /// dset: the steps of the expert segment (fewer when the expert reached its own goal first);
  /// random: the steps the expert takes from the start to reach the goal, or `max_steps` when it
  /// does not within them.
  int expert_steps = 0;
};

/// make_episode_goal (the same goal, `env` left at the start with the goal set), also measuring
/// EpisodeGoal::expert_steps: for random goals by rolling the expert (noise goals.expert_noise) from
/// the start towards the goal for at most `max_steps` steps, then resetting `env` to the start.
/// Throws std::invalid_argument for max_steps < 1 or a bad goals.kind.
EpisodeGoal make_episode_goal_measured(sim::Environment& env, uint64_t seed, const GoalOptions& goals, int max_steps);

}  // namespace stamo
