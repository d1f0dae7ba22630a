#include "stamo/eval/episode_trace.h"

namespace stamo {

void TracingEpisodePlanner::begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) {
  calls_.clear();
  inner_.begin_episode(goal_image, episode_seed, run);
}

PlanResult TracingEpisodePlanner::plan(const cv::Mat& current_image) {
  TracedCall c;
  c.step = env_.steps();
  c.state = env_.state();
  PlanResult r = inner_.plan(current_image);
  c.ok = static_cast<bool>(r);
  if (c.ok) c.actions = r.actions;
  c.predicted_cost = inner_.last_cost();
  calls_.push_back(std::move(c));
  return r;
}

}  // namespace stamo
