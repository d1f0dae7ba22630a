// plan_bundle BUNDLE START.png GOAL.png: plans in process with stamo::planner and
// prints "<status> <steps> x <action_dim>"; exit 0 iff the status is ok.
#include <cstdio>
#include <exception>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "stamo/planner/planner.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: plan_bundle BUNDLE START.png GOAL.png\n");
    return 2;
  }
  try {
    auto planner = stamo::Planner::load(argv[1]);
    cv::Mat s = cv::imread(argv[2]), g = cv::imread(argv[3]);
    if (s.empty() || g.empty()) {
      std::fprintf(stderr, "error: cannot read the images\n");
      return 2;
    }
    cv::cvtColor(s, s, cv::COLOR_BGR2RGB);
    cv::cvtColor(g, g, cv::COLOR_BGR2RGB);
    stamo::PlanResult r = planner->plan(s, g);
    std::printf("%s %d x %d\n", stamo::to_string(r.status), static_cast<int>(r.actions.rows()),
                static_cast<int>(r.actions.cols()));
    return r ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
