// Plan in-process with the Planner facade: a start and a goal image in, actions out.
//   build/examples/plan_images [BUNDLE_DIR START.png GOAL.png]   (defaults: the reach bundle and pair)
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <exception>

#include "stamo/planner/planner.h"

namespace {

cv::Mat read_rgb(const char* file) {  // the planner takes RGB CV_8UC3 images
  cv::Mat bgr = cv::imread(file, cv::IMREAD_COLOR), rgb;
  if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 1 && argc != 4) {
    std::fprintf(stderr, "usage: plan_images [BUNDLE_DIR START.png GOAL.png]\n");
    return 2;
  }
  const char* bundle = argc == 4 ? argv[1] : "models/reach";
  const char* start_file = argc == 4 ? argv[2] : "examples/data/reach_start.png";
  const char* goal_file = argc == 4 ? argv[3] : "examples/data/reach_goal.png";
  try {
    const auto planner = stamo::Planner::load(bundle);  // checks hashes and shapes, or throws
    const cv::Mat start = read_rgb(start_file), goal = read_rgb(goal_file);
    if (start.empty() || goal.empty()) {
      std::fprintf(stderr, "plan_images: cannot read %s\n", start.empty() ? start_file : goal_file);
      return 2;
    }
    stamo::PlanOptions options;  // defaults: the bundle's path planner, refiner and head
    options.max_waypoints = 16;
    const stamo::PlanResult plan = planner->plan(start, goal, options);
    if (!plan) {  // expected failures are statuses, not exceptions
      std::printf("%s: %s\n", stamo::to_string(plan.status), plan.message.c_str());
      return 1;
    }
    // (K*k) x a actions, one row per environment step, within the bundle's action bounds.
    for (Eigen::Index t = 0; t < plan.actions.rows(); ++t) {
      for (Eigen::Index j = 0; j < plan.actions.cols(); ++j) std::printf("%+.5f ", plan.actions(t, j));
      std::printf("\n");
    }
    std::printf("%s path, %zu waypoints, confidence %.2f, %.1f ms\n", stamo::to_string(plan.mode),
                plan.waypoints.size(), plan.confidence, plan.timings.total_ms);
  } catch (const std::exception& e) {  // a missing or corrupt bundle
    std::fprintf(stderr, "plan_images: %s\n", e.what());
    return 2;
  }
  return 0;
}
