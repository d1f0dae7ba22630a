#pragma once

#include <opencv2/core.hpp>

#include "stamo/models/plan.h"
#include "stamo/planner/planner.h"

namespace stamo::cli {

/// The `stamo plan --viz` picture (RGB): a strip with the start image, the
/// decoded waypoints (the bundle's StaMo decoder; a grey tile saying
/// "no decoder" otherwise) and the goal image, above a plot of every action
/// element over time with chunk boundaries and the action bounds.
cv::Mat render_plan_picture(const Planner& planner, const cv::Mat& start_rgb, const cv::Mat& goal_rgb,
                            const PlanResult& plan, int max_tiles = 10);

}  // namespace stamo::cli
