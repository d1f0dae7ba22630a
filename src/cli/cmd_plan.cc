// `stamo plan`: the goal-image CLI. Start and goal PNG in, the plan out (actions
// table, mode, confidence, timings), and a picture: start, decoded waypoints and goal
// in a strip, and a plot of the actions over time.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "plan_flags.h"
#include "plan_viz.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/path/latent_path.h"
#include "stamo/path/manifold.h"
#include "stamo/models/plan_warnings.h"
#include "stamo/planner/planner.h"

namespace stamo::cli {

namespace {

struct PlanArgs {
  std::string model, start, goal, viz;
  PlanFlags plan;
  bool force = false;
  int max_waypoints = 32;
  double deadline_ms = 0;
  long long max_path_checks = 0;
  unsigned long long seed = 1;
};

nlohmann::json plan_json(const PlanResult& r, const Planner& planner) {
  nlohmann::json actions = nlohmann::json::array();
  for (long t = 0; t < r.actions.rows(); ++t) {
    nlohmann::json row = nlohmann::json::array();
    for (long j = 0; j < r.actions.cols(); ++j) row.push_back(r.actions(t, j));
    actions.push_back(row);
  }
  nlohmann::json wp = nlohmann::json::array();
  for (const auto& w : r.waypoints) {
    nlohmann::json row = nlohmann::json::array();
    const Eigen::VectorXf f = w.flat();
    for (long j = 0; j < f.size(); ++j) row.push_back(f[j]);
    wp.push_back(row);
  }
  return {{"status", to_string(r.status)},
          {"message", r.message},
          {"mode", to_string(r.mode)},
          {"confidence", r.confidence},
          {"chunk", r.chunk},
          {"segments", r.waypoints.empty() ? 0 : static_cast<int>(r.waypoints.size()) - 1},
          {"head", planner.default_head()},
          {"actions", actions},
          {"waypoints", wp},
          {"timings_ms",
           {{"encode", r.timings.encode_ms},
            {"path", r.timings.path_ms},
            {"head", r.timings.head_ms},
            {"refine", r.timings.refine_ms},
            {"search", r.timings.search_ms},
            {"total", r.timings.total_ms}}}};
}

void print_plan(const PlanResult& r) {
  std::printf("status      %s%s%s\n", to_string(r.status), r.message.empty() ? "" : ": ", r.message.c_str());
  if (!r) return;
  std::printf("mode        %s\n", to_string(r.mode));
  std::printf("segments    %d x %d steps\n", static_cast<int>(r.waypoints.size()) - 1, r.chunk);
  std::printf("confidence  %.3f\n", r.confidence);
  std::printf("path checks %lld manifold point checks\n", r.path_checks);
  std::printf("timings     encode %.3f ms, path %.3f ms, head %.3f ms, refine %.3f ms, search %.3f ms, "
              "total %.3f ms\n",
              r.timings.encode_ms, r.timings.path_ms, r.timings.head_ms, r.timings.refine_ms,
              r.timings.search_ms, r.timings.total_ms);
  std::printf("\n| step | chunk |");
  for (long j = 0; j < r.actions.cols(); ++j) std::printf(" a%ld |", j);
  std::printf("\n|---|---|");
  for (long j = 0; j < r.actions.cols(); ++j) std::printf("---|");
  std::printf("\n");
  for (long t = 0; t < r.actions.rows(); ++t) {
    std::printf("| %ld | %ld |", t, r.chunk > 0 ? t / r.chunk : 0);
    for (long j = 0; j < r.actions.cols(); ++j) std::printf(" %+.5f |", r.actions(t, j));
    std::printf("\n");
  }
}

}  // namespace

void add_plan_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<PlanArgs>();
  CLI::App* c = app.add_subcommand("plan", "Plan actions from a start image to a goal image");
  c->add_option("--model", a->model, "Model bundle directory")->required();
  c->add_option("--start", a->start, "Start image (PNG/JPEG)")->required();
  c->add_option("--goal", a->goal, "Goal image (PNG/JPEG)")->required();
  add_plan_flags(c, a->plan);
  c->add_option("--max-waypoints", a->max_waypoints, "Upper bound on the number of segments")
      ->check(CLI::PositiveNumber);
  c->add_option("--deadline-ms", a->deadline_ms, "Planning deadline in ms (0: none)");
  c->add_option("--max-path-checks", a->max_path_checks,
                "Work cap of the latent path search in manifold point checks (0: none); past it: no_path");
  c->add_option("--seed", a->seed, "Seed for OMPL");
  c->add_option("--viz", a->viz, "Write a picture of the plan (PNG)");
  add_force_flag(c, a->force);
  c->add_flag("--json", g.json, "Print the plan as JSON");
  c->callback([a, &g] {
    check_outputs({a->viz}, a->force);
    configure_ompl(a->seed, g.verbosity > 0);
    cv::Mat start = read_rgb(a->start), goal = read_rgb(a->goal);
    std::unique_ptr<Planner> planner;
    try {
      planner = Planner::load(a->model);
    } catch (const std::exception& e) {
      throw UsageError(std::string("cannot load model: ") + e.what());
    }
    const EncoderInfo info = planner->encoder()->info();
    for (const auto& [img, name] : {std::pair<cv::Mat*, std::string*>{&start, &a->start},
                              std::pair<cv::Mat*, std::string*>{&goal, &a->goal}}) {
      if (img->cols != info.width || img->rows != info.height) {
        spdlog::info("{} is {}x{}: resized to the model's {}x{}", *name, img->cols, img->rows, info.width,
                     info.height);
        cv::Mat r;
        cv::resize(*img, r, cv::Size(info.width, info.height), 0, 0, cv::INTER_AREA);
        *img = r;
      }
    }
    PlanOptions o;
    apply_plan_flags(a->plan, o);
    o.max_waypoints = a->max_waypoints;
    o.deadline_ms = a->deadline_ms;
    o.max_path_checks = a->max_path_checks;
    o.seed = a->seed;
    const PlanResult r = planner->plan(start, goal, o);
    const std::vector<std::string> warnings = plan_warnings(r, planner->action_low(), planner->action_high());
    if (!a->viz.empty() && r) write_rgb(a->viz, render_plan_picture(*planner, start, goal, r), a->force);
    if (g.json) {
      nlohmann::json j = plan_json(r, *planner);
      j["head"] = o.head.empty() ? planner->default_head() : o.head;
      j["refine"] = o.refine;
      j["path_planner"] = std::string(to_string(o.path_planner));
      j["search"] = std::string(to_string(o.search.value_or(planner->default_search())));
      if (!a->viz.empty() && r) j["viz"] = a->viz;
      j["warnings"] = warnings;
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      print_plan(r);
      if (!a->viz.empty() && r) std::printf("\npicture     %s\n", a->viz.c_str());
    }
    for (const std::string& w : warnings) std::fprintf(stderr, "stamo: warning: %s\n", w.c_str());
    if (r.status == PlanStatus::kInvalidInput) throw UsageError(r.message);
    if (!r)
      throw CommandFailed(std::string("no plan: ") + to_string(r.status) + (r.message.empty() ? "" : ": ") +
                          r.message);
  });
}

}  // namespace stamo::cli
