#pragma once

#include <Eigen/Core>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/eval/episode_trace.h"
#include "stamo/sim/environment.h"

namespace stamo {

/// What one episode's picture shows.
struct EpisodePictureInput {
  std::string title;           ///< first line, e.g. "dinowm-open, wall, episode 3 (seed 2718000006)"
  std::vector<std::string> notes;  ///< further text lines (horizon, goal steps, ...)
  Eigen::VectorXd start_state, goal_state;
  std::vector<TracedCall> calls;  ///< TracingEpisodePlanner::calls of the episode
  int steps = 0;                  ///< environment steps the episode took (RunResult::steps)
  int goal_steps = 0;             ///< expert steps from the start to the goal (0: unknown)
  bool success = false;
  /// The planner's cost of an image of the episode (EpisodePlanner::cost_of), rendered as
  /// `planner_view` says; empty or NaN: not drawn. The plot shows it at each plan's simulated end,
  /// beside the cost the planner predicted there.
  std::function<double(const cv::Mat&)> image_cost;
  sim::RenderOptions planner_view;
};

/// Size of the top-down view of the picture (pixels per side).
inline constexpr int kEpisodePictureView = 320;

/// The picture of an episode (RGB CV_8UC3): the top-down view (camera "top") at the episode's end
/// with the path the agent took (replayed from each call's state with the actions executed until
/// the next call), each call's whole plan as the simulator executes it (thin), the start, the goal
/// with its success radius and the final position drawn over it; the start, goal and final frames;
/// and a plot per planning call of the planner's predicted final cost (log scale, when it has one)
/// against the actual goal distance at the call and where the plan would end, and (image_cost) the
/// cost of the image the plan really ends in: a predicted cost far below it is the predictor's
/// error, both low while the distance stays large is the objective's. The path is drawn
/// through a state-to-pixel map fitted on renders of the goal positions; where they cannot be
/// located in the image it is left out, with a note. Changes `env`'s state (use it after the
/// episode, before the next reset); throws std::invalid_argument for states of the wrong size.
cv::Mat render_episode_picture(sim::Environment& env, const EpisodePictureInput& in);

}  // namespace stamo
