// `stamo eval`: goal-reaching success rate of the planner in a built-in environment.
//
// Episode i resets the environment with seed s_i = seed * 1000003 + i. Goals as in
// DINO-WM: "dset" = the state the expert policy reaches from the start after
// --segment-steps steps, "random" = the environment's own goal sampler. The goal image
// is rendered from the goal state; success is the environment's own test.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "plan_flags.h"
#include "stamo/eval/episode_planner.h"
#include "stamo/eval/report.h"
#include "stamo/eval/training_seeds.h"
#include "stamo/latent/bundle.h"
#include "stamo/path/latent_path.h"
#include "stamo/planner/planner.h"
#include "stamo/eval/runner.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {

namespace {

struct EvalArgs {
  std::string env, model, out;
  std::string mode{to_string(RunOptions{}.mode)}, goals{to_string(GoalOptions{}.kind)};
  PlanFlags plan;
  int episodes = 100;
  uint64_t seed = 100;  // the evaluation seed of the README's figures; 1 collected the shipped datasets
  int replan_every = 1;
  int max_steps = 0;
  int segment_steps = 0;
  int max_waypoints = 32;
  std::string viz;
  int viz_episodes = 6;
  bool force = false;
  bool allow_training_seeds = false;
};

/// One row per episode: what the planner saw at up to `cols` evenly spaced planning calls, the
/// final frame and the goal image, with the outcome written above the row.
cv::Mat episodes_picture(const std::vector<std::pair<RunResult, cv::Mat>>& rows, int cols = 8) {
  const int cell = 64, pad = 4, label = 14;
  const int width = pad + (cols + 2) * (cell + pad);
  cv::Mat canvas(pad + static_cast<int>(rows.size()) * (label + cell + pad), width, CV_8UC3,
                 cv::Scalar(255, 255, 255));
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto& [res, goal] = rows[r];
    const int y = pad + static_cast<int>(r) * (label + cell + pad);
    char text[160];
    std::snprintf(text, sizeof text, "episode %zu: %s, %d steps, final distance %.3f (frames: planning calls; last: goal)",
                  r, res.success ? "success" : "failed", res.steps, res.final_distance);
    cv::putText(canvas, text, cv::Point(pad, y + 10), cv::FONT_HERSHEY_PLAIN, 0.8,
                res.success ? cv::Scalar(0, 120, 0) : cv::Scalar(180, 0, 0), 1, cv::LINE_AA);
    std::vector<const cv::Mat*> pick;
    const int n = static_cast<int>(res.frames.size());
    if (n > 0) {
      const int shown = std::min(n - 1, cols);  // frames before the final one
      for (int i = 0; i < shown; ++i) pick.push_back(&res.frames[static_cast<size_t>(i * (n - 1) / std::max(1, shown))]);
      pick.push_back(&res.frames.back());
    }
    pick.push_back(&goal);
    for (size_t c = 0; c < pick.size(); ++c) {
      const int x = pad + static_cast<int>(c == pick.size() - 1 ? cols + 1 : c) * (cell + pad);
      cv::Mat dst = canvas(cv::Rect(x, y + label, cell, cell));
      cv::resize(*pick[c], dst, cv::Size(cell, cell), 0, 0, cv::INTER_AREA);
      // Grey frames; a red one around the goal image.
      cv::rectangle(canvas, cv::Rect(x - 1, y + label - 1, cell + 2, cell + 2),
                    c == pick.size() - 1 ? cv::Scalar(200, 0, 0) : cv::Scalar(160, 160, 160), 1);
    }
  }
  return canvas;
}

}  // namespace

void add_eval_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* c = app.add_subcommand("eval", "Success rate of the planner in a built-in environment");
  c->add_option("--env", a->env, "Environment (reach, push_cube, wall, point_maze)")->required();
  c->add_option("--model", a->model, "Model bundle directory")->required();
  c->add_option("--episodes", a->episodes, "Episodes")->check(CLI::PositiveNumber);
  c->add_option("--seed", a->seed,
                "Episode i starts from env seed seed * 1000003 + i (refused where the bundle's training data was "
                "collected: see --allow-training-seeds)");
  c->add_option("--mode", a->mode, "open (plan once) or mpc (replan every --replan-every chunks)")
      ->check(CLI::IsMember({"open", "mpc"}));
  c->add_option("--goals", a->goals, "dset (end of an expert segment) or random (env sampler)")
      ->check(CLI::IsMember({"dset", "random"}));
  add_plan_flags(c, a->plan);
  c->add_option("--replan-every", a->replan_every, "mpc: chunks executed between plans")
      ->check(CLI::PositiveNumber);
  c->add_option("--max-steps", a->max_steps, "Step budget per episode (0: the environment's)");
  c->add_option("--segment-steps", a->segment_steps, "dset goals: expert steps (0: max steps / 2)");
  c->add_option("--max-waypoints", a->max_waypoints, "Upper bound on segments per plan")
      ->check(CLI::PositiveNumber);
  c->add_option("--out", a->out, "Also write the JSON report to this file");
  c->add_option("--viz", a->viz, "Write a PNG of the first --viz-episodes episodes (frames at planning calls, goal)");
  c->add_option("--viz-episodes", a->viz_episodes, "Episodes in the --viz picture")->check(CLI::PositiveNumber);
  add_force_flag(c, a->force);
  c->add_flag("--allow-training-seeds", a->allow_training_seeds,
              "Run episodes whose seeds the bundle's training data was collected from (warns loudly)");
  c->add_flag("--json", g.json, "Print the report as JSON");
  c->callback([a, &g] {
    check_outputs({a->out, a->viz}, a->force);
    configure_ompl(a->seed, g.verbosity > 0);
    std::unique_ptr<sim::Environment> env;
    try {
      env = sim::make_environment(a->env);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    std::unique_ptr<Planner> planner;
    try {
      planner = Planner::load(a->model);
    } catch (const std::exception& e) {
      throw UsageError(std::string("cannot load model: ") + e.what());
    }
    const Manifest* m = planner->manifest();
    if (m && !m->env.empty() && m->env != a->env)
      throw UsageError("model " + a->model + " was trained on '" + m->env + "', not '" + a->env + "'");
    if (a->plan.search == "cem" && !planner->latent_predictor())
      throw UsageError("--search cem needs learned latent dynamics, and model " + a->model +
                       " has no latent_predictor part (run `stamo train-predictor --model " + a->model +
                       " --data FILE --features latent`)");
    std::vector<TrainingSeeds> training;
    if (m) training = bundle_training_seeds(*m, a->model);
    const long long overlap = check_training_seeds(training, a->seed, 0, a->episodes, a->allow_training_seeds);
    sim::RenderOptions render;
    const EncoderInfo info = planner->encoder()->info();
    render.width = info.width;
    render.height = info.height;
    if (m && !m->image.camera.empty()) render.camera = m->image.camera;

    RunOptions ro;
    ro.mode = parse_run_mode(a->mode);  // the flags' checks allow only names that parse
    ro.replan_every = a->replan_every;
    ro.max_steps = a->max_steps;
    apply_plan_flags(a->plan, ro.plan);
    ro.plan.max_waypoints = a->max_waypoints;
    ro.plan.seed = a->seed;
    GoalOptions go;
    go.kind = parse_goal_kind(a->goals);
    go.segment_steps = a->segment_steps;

    StamoEpisodePlanner stamo(*planner, StamoEpisodeOptions{ro.plan, ro.straight_fallback, false});
    const int budget = a->max_steps > 0 ? a->max_steps : env->max_episode_steps();
    Report report;
    report.header = report_header("eval", g.command_line);
    report.header.update({{"env", a->env},
                          {"model", a->model},
                          {"seed", a->seed},
                          {"first_episode", 0},
                          {"episodes", a->episodes},
                          {"goals", a->goals},
                          {"segment_steps", a->segment_steps},
                          {"step_budget", budget},
                          {"replan_every_chunks", a->replan_every},
                          {"success_threshold", env->success_threshold()},
                          {"training_data", training_json(training)},
                          {"training_seed_overlap", overlap}});
    MethodReport& method = report.methods.emplace_back();
    method.name = "stamo-" + a->mode;
    method.settings = stamo.settings();
    method.settings["mode"] = ro.mode;
    int successes = 0;
    ProgressBar bar("eval " + a->env, a->episodes);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::pair<RunResult, cv::Mat>> viz_rows;
    for (int i = 0; i < a->episodes; ++i) {
      const uint64_t s = a->seed * 1000003ull + static_cast<uint64_t>(i);
      const Eigen::VectorXd goal = make_episode_goal(*env, s, go);
      const cv::Mat goal_img = render_state(*env, goal, render);
      RunOptions eo = ro;
      eo.keep_frames = !a->viz.empty() && i < a->viz_episodes;
      RunResult r = run_episode(stamo, *env, goal_img, s, eo, render);
      successes += r.success;
      method.episodes.push_back(episode_record(r, i, s));
      if (!r.success) spdlog::debug("episode {} (seed {}): {}", i, s, r.message);
      if (eo.keep_frames) viz_rows.emplace_back(std::move(r), goal_img);
      char suffix[64];
      std::snprintf(suffix, sizeof(suffix), "success %d/%d", successes, i + 1);
      bar.update(i + 1, suffix);
    }
    report.header["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    bar.finish();
    const nlohmann::json j = report_to_json(report);
    if (!a->out.empty()) write_text_atomic(a->out, j.dump(2) + "\n", a->force);
    if (!a->viz.empty()) write_rgb(a->viz, episodes_picture(viz_rows), a->force);
    if (g.json) {
      std::printf("%s\n", j.dump(2).c_str());
    } else {
      const MethodAggregate s = aggregate(method);
      std::printf("| env | mode | goals | path | head | refine | search | episodes | success | mean steps | detour plans | mean plan ms |\n");
      std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
      std::printf("| %s | %s | %s | %s | %s | %s | %s | %d | %.1f%% (%d/%d) | %.1f | %d/%d | %.2f |\n",
                  a->env.c_str(), a->mode.c_str(), a->goals.c_str(), a->plan.path.c_str(),
                  method.settings["head"].get<std::string>().c_str(), a->plan.no_refine ? "no" : "yes",
                  method.settings["search"].get<std::string>().c_str(), a->episodes, 100.0 * s.success_rate,
                  s.successes, s.episodes, s.steps_mean, s.ompl_plans, s.plans, s.call_ms_mean);
    }
  });
}

}  // namespace stamo::cli
