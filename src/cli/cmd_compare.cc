// `stamo compare`: StaMo (open loop, MPC) against the DINO-WM style baseline
// (CEM open loop, CEM MPC) on identical start/goal pairs with the same
// environment step budget. Every method runs in the one episode loop
// (run_episode, stamo/eval/runner.h) through its EpisodePlanner adapter.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <set>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "predictor_data.h"
#include "stamo/common/text.h"
#include "stamo/common/timing.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/dinowm/dinowm_planner.h"
#include "stamo/eval/dinowm_options.h"
#include "stamo/eval/episode_goal.h"
#include "stamo/eval/episode_picture.h"
#include "stamo/eval/episode_planner.h"
#include "stamo/eval/episode_trace.h"
#include "stamo/eval/report.h"
#include "stamo/eval/training_seeds.h"
#include "stamo/planner/planner.h"
#include "stamo/eval/runner.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {


namespace {

using Clock = std::chrono::steady_clock;

/// The four compared methods, in report and chart order.
constexpr std::array<const char*, 4> kMethods = {"stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc"};

struct CompareArgs {
  std::string env;
  std::string model;  // default models/<env>
  int episodes = 10;
  int first_episode = 0;  // episodes first_episode .. first_episode + episodes - 1 (split long runs)
  uint64_t seed = 1000;
  std::string out;    // chart PNG
  std::string md;     // Markdown report file
  std::string json_out;
  bool force = false;  // replace existing output files
  std::string methods = "stamo-open,stamo-mpc,dinowm-open,dinowm-mpc";
  std::string goals{to_string(GoalOptions{}.kind)};
  int budget = 0;         // 0: the environment's max_episode_steps
  int replan_every = 1;   // chunks executed between MPC plans (both planners)
  // DINO-WM's search: a flag given explicitly overrides the bundle's "dinowm" section, which overrides
  // DynamicsSearchOptions{} (`given` names the flags given; resolve_dinowm_options).
  int cem_samples = 300;
  int cem_topk = 30;
  int cem_iters = 30;
  std::string horizon = "auto";  // "auto" (open loop: covers the goal; MPC: the bundle's) or chunks
  std::string dinowm_method = "cem";
  std::string dinowm_objective = "last";
  std::set<std::string> given;  // the long names of the flags given ("--cem-iters", ...)
  std::string pictures;  // folder: one PNG per episode and method
  std::string stamo_path = std::string(to_string(kDefaultPathPlanner));  // StaMo's latent path planner
  std::string data;       // optional: recompute predictor errors + NN picture
  std::string nn_out;
  std::string chart_from;  // re-draw the chart from this report JSON instead of running
  bool allow_training_seeds = false;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

/// Bar chart: success rate per method (left) and plan-call latency p50 on a log scale (right).
cv::Mat chart(const std::string& title, const Report& report) {
  const int W = 760, Hh = 360, top = 66, bottom = 300, panel_w = 340;
  cv::Mat img(Hh, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double scale = 0.55;  // a long title (env, episodes, both planners' settings) shrinks to fit the width
  int base = 0;
  const int tw = cv::getTextSize(title, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base).width;
  if (tw > W - 20) scale *= static_cast<double>(W - 20) / tw;
  cv::putText(img, title, cv::Point(10, 22), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const cv::Scalar colours[4] = {cv::Scalar(31, 119, 180), cv::Scalar(120, 180, 230), cv::Scalar(214, 39, 40),
                                 cv::Scalar(240, 150, 140)};  // RGB
  auto axis = [&](int x0, const std::string& label) {
    cv::line(img, {x0, top}, {x0, bottom}, cv::Scalar(0, 0, 0));
    cv::line(img, {x0, bottom}, {x0 + panel_w - 20, bottom}, cv::Scalar(0, 0, 0));
    cv::putText(img, label, cv::Point(x0 + 5, top - 24), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  };
  const int x_s = 50, x_l = 50 + panel_w + 40;
  axis(x_s, "success rate");
  axis(x_l, "plan call p50 (ms, log10)");
  for (int i = 0; i <= 4; ++i) {
    const int y = bottom - (bottom - top) * i / 4;
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.2f", i / 4.0);
    cv::putText(img, buf, cv::Point(x_s - 40, y + 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // log axis from 10^-2 to 10^5 ms
  const double lmin = -2, lmax = 5;
  for (int e = static_cast<int>(lmin); e <= static_cast<int>(lmax); ++e) {
    const int y = bottom - static_cast<int>((bottom - top) * (e - lmin) / (lmax - lmin));
    cv::putText(img, "1e" + std::to_string(e), cv::Point(x_l - 38, y + 4), cv::FONT_HERSHEY_PLAIN, 0.9,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::line(img, {x_l, y}, {x_l + 4, y}, cv::Scalar(0, 0, 0));
  }
  const int n = static_cast<int>(report.methods.size());
  const int bw = std::max(10, (panel_w - 40) / std::max(1, n) - 12);
  for (int i = 0; i < n; ++i) {
    const std::string& name = report.methods[static_cast<size_t>(i)].name;
    const MethodAggregate s = aggregate(report.methods[static_cast<size_t>(i)]);
    const double rate = s.success_rate;
    const int xs = x_s + 15 + i * (bw + 12);
    const int ys = bottom - static_cast<int>((bottom - top) * rate);
    cv::rectangle(img, {xs, ys}, {xs + bw, bottom}, colours[i % 4], cv::FILLED);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", rate);
    cv::putText(img, buf, cv::Point(xs, ys - 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const double p50 = s.call_ms_p50;
    const double l = std::clamp(std::log10(std::max(p50, 1e-2)), lmin, lmax);
    const int xl = x_l + 15 + i * (bw + 12);
    const int yl = bottom - static_cast<int>((bottom - top) * (l - lmin) / (lmax - lmin));
    cv::rectangle(img, {xl, yl}, {xl + bw, bottom}, colours[i % 4], cv::FILLED);
    std::snprintf(buf, sizeof buf, p50 < 10 ? "%.2f" : "%.0f", p50);
    cv::putText(img, buf, cv::Point(xl, yl - 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    // legend
    cv::rectangle(img, {10 + i * 185, 325}, {24 + i * 185, 339}, colours[i % 4], cv::FILLED);
    cv::putText(img, name, cv::Point(30 + i * 185, 337), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  return img;
}

/// The chart's title: env, episodes, StaMo's path planner, DINO-WM's method and objective (from the settings).
std::string chart_title(const Report& r) {
  std::string path = "rrtconnect", method = "cem", objective = "last";
  for (const auto& m : r.methods) {
    if (m.name.rfind("stamo", 0) == 0) path = m.settings.value("path_planner", path);
    if (m.name.rfind("dinowm", 0) == 0) {
      method = m.settings.value("method", method);
      objective = m.settings.value("objective", objective);
    }
  }
  const int episodes = r.header.value("episodes", static_cast<int>(r.methods.front().episodes.size()));
  return "stamo compare --env " + r.header.value("env", std::string("?")) + ", " + std::to_string(episodes) +
         " episodes, StaMo path " + path + ", DINO-WM " + method + " \"" + objective + "\" objective";
}

/// --chart-from: the chart of a report written by --json-out or `stamo report merge` (any schema
/// read_report reads; success counts and every plan call's latency from its per-episode records), nothing run.
void chart_from_report(const CompareArgs& a) {
  if (a.out.empty()) throw UsageError("--chart-from needs --out CHART.png");
  if (!std::filesystem::exists(a.chart_from)) throw UsageError("--chart-from: cannot read " + a.chart_from);
  Report r;
  try {
    r = read_report(a.chart_from);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--chart-from: ") + e.what());
  }
  Report shown = r;
  shown.methods.clear();
  for (const char* m : kMethods)
    if (const MethodReport* p = r.method(m)) shown.methods.push_back(*p);
  if (shown.methods.empty()) throw UsageError("--chart-from: " + a.chart_from + " has none of the four methods");
  write_rgb(a.out, chart(chart_title(shown), shown), a.force);
  std::cout << "compare: chart of " << a.chart_from << " -> " << a.out << "\n";
}

void run(const CompareArgs& a, const GlobalOptions& g) {
  namespace fs = std::filesystem;
  if (!a.chart_from.empty()) return chart_from_report(a);
  if (a.env.empty()) throw UsageError("--env is required (or --chart-from REPORT.json)");
  const std::string model = a.model.empty() ? "models/" + a.env : a.model;
  if (a.episodes < 1) throw UsageError("--episodes must be >= 1, got " + std::to_string(a.episodes));
  if (a.first_episode < 0) throw UsageError("--first-episode must be >= 0, got " + std::to_string(a.first_episode));
  if (a.replan_every < 1) throw UsageError("--replan-every must be >= 1, got " + std::to_string(a.replan_every));
  if (a.budget < 0) throw UsageError("--budget must be >= 0, got " + std::to_string(a.budget));
  const auto methods = split(a.methods);
  for (const auto& m : methods)
    if (std::find(kMethods.begin(), kMethods.end(), m) == kMethods.end())
      throw UsageError("unknown method '" + m + "' (known: stamo-open, stamo-mpc, dinowm-open, dinowm-mpc)");
  if (methods.empty()) throw UsageError("--methods is empty");

  // DINO-WM's options given explicitly (the others come from the bundle, else the defaults).
  nlohmann::json dflags = nlohmann::json::object();
  if (a.given.count("--dinowm-method")) dflags["method"] = a.dinowm_method;
  if (a.given.count("--cem-samples")) dflags["samples"] = a.cem_samples;
  if (a.given.count("--cem-topk")) dflags["topk"] = a.cem_topk;
  if (a.given.count("--cem-iters")) dflags["iterations"] = a.cem_iters;
  if (a.given.count("--dinowm-objective")) dflags["objective"] = a.dinowm_objective;
  const bool auto_horizon_flag = a.horizon == "auto";
  if (!auto_horizon_flag) {
    int h = 0;
    size_t used = 0;
    try {
      h = std::stoi(a.horizon, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != a.horizon.size())
      throw UsageError("--horizon must be auto or a number of chunks, got '" + escape_for_message(a.horizon) + "'");
    dflags["horizon"] = h;
  }
  {
    DynamicsSearchOptions check;  // bad flag values fail before the bundle is read
    from_json(dflags, check);
    check.validate();  // std::invalid_argument -> exit 2, naming the value
  }
  GoalOptions goals;
  try {
    goals.kind = parse_goal_kind(a.goals);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--goals: ") + e.what());
  }
  require_file(fs::path(model) / kManifestFileName, "bundle manifest");
  if (!a.pictures.empty()) {
    std::error_code ec;
    fs::create_directories(a.pictures, ec);
    if (ec || !fs::is_directory(a.pictures))
      throw UsageError("--pictures: cannot make the folder " + escape_for_message(a.pictures) +
                       (ec ? ": " + ec.message() : ""));
  }

  const Manifest manifest = read_manifest(model);
  auto env = sim::make_environment(a.env);
  if (!manifest.env.empty() && manifest.env != a.env)
    throw UsageError("bundle " + model + " is for env '" + manifest.env + "', not '" + a.env + "'");
  const std::vector<TrainingSeeds> training = bundle_training_seeds(manifest, model);
  const long long overlap = check_training_seeds(training, a.seed, a.first_episode, a.episodes, a.allow_training_seeds);
  const sim::RenderOptions ro{manifest.image.width, manifest.image.height,
                              manifest.image.camera.empty() ? "top" : manifest.image.camera};
  const int budget = a.budget > 0 ? a.budget : env->max_episode_steps();

  bool need_stamo = false, need_dwm = false;
  for (const auto& m : methods) (m.rfind("stamo", 0) == 0 ? need_stamo : need_dwm) = true;
  std::unique_ptr<Planner> stamo;
  if (need_stamo) stamo = Planner::load(model);
  std::unique_ptr<DinoWmPlanner> dwm;
  DinoWmResolvedOptions dres;  // the MPC options; open loop differs only in the horizon
  if (need_dwm) {
    dwm = std::make_unique<DinoWmPlanner>(load_dinowm_planner(model));
    dres = resolve_dinowm_options(dwm->bundle_defaults(), dflags);
  }
  const DynamicsSearchOptions& dopt = dres.options;
  const bool open_auto = need_dwm && (auto_horizon_flag || !a.given.count("--horizon"));
  const int frameskip = dwm ? dwm->predictor().options().frameskip : 1;

  // Untimed warm-up of both planners on a grey image planned to itself (a straight zero-length path, no
  // OMPL and so no random numbers drawn; DINO-WM with one CEM iteration and its own generator): the first
  // libtorch call at each shape builds kernels and buffers (~10-50 ms for StaMo, several times a warm call),
  // a one-time cost of the process, not of a planning call. Without it a one-episode part's StaMo calls
  // were all cold.
  {
    const auto t0 = Clock::now();
    const cv::Mat grey(manifest.image.height, manifest.image.width, CV_8UC3, cv::Scalar(128, 128, 128));
    if (stamo) {
      PlanOptions po;
      po.path_planner = parse_path_planner(a.stamo_path);
      (void)stamo->plan(grey, grey, po);
    }
    if (dwm) {
      DynamicsSearchOptions once = dopt;
      once.iterations = 1;
      std::mt19937_64 rng(0);
      const MatrixRowF f = dwm->encoder().dense_features(grey);
      (void)dwm->plan_features({f}, f, once, rng);
    }
    spdlog::debug("compare: warm-up (untimed) {:.0f} ms", ms_since(t0));
  }

  std::unique_ptr<StamoEpisodePlanner> stamo_ep;
  if (stamo) {
    StamoEpisodeOptions so;
    so.plan.path_planner = parse_path_planner(a.stamo_path);
    so.seed_per_episode = true;
    stamo_ep = std::make_unique<StamoEpisodePlanner>(*stamo, so);
  }
  std::unique_ptr<DinoWmEpisodePlanner> dwm_mpc, dwm_open;
  if (dwm) {
    dwm_mpc = std::make_unique<DinoWmEpisodePlanner>(*dwm, dopt);
    dwm_open = std::make_unique<DinoWmEpisodePlanner>(*dwm, dopt);
    if (open_auto) dwm_open->use_episode_horizons();
  }
  auto planner_of = [&](const std::string& m) -> EpisodePlanner& {
    if (m.rfind("stamo", 0) == 0) return *stamo_ep;
    return m == "dinowm-open" ? static_cast<EpisodePlanner&>(*dwm_open) : *dwm_mpc;
  };
  RunOptions run;
  run.replan_every = a.replan_every;
  run.max_steps = budget;
  Report report;
  report.header = report_header("compare", g.command_line);
  report.header.update({{"env", a.env},
                        {"model", model},
                        {"seed", a.seed},
                        {"first_episode", a.first_episode},
                        {"episodes", a.episodes},
                        {"goals", a.goals},
                        {"step_budget", budget},
                        {"replan_every_chunks", a.replan_every},
                        {"training_data", training_json(training)},
                        {"training_seed_overlap", overlap}});
  if (need_dwm) {
    // The effective DINO-WM options of each DINO-WM method and where each came from.
    nlohmann::json d = nlohmann::json::object();
    for (const auto& m : methods) {
      if (m.rfind("dinowm", 0) != 0) continue;
      nlohmann::json e = {{"options", search_settings(dopt)}, {"source", dres.source}};
      if (m == "dinowm-open" && open_auto) {
        e["options"]["horizon"] = "auto";
        e["source"]["horizon"] = auto_horizon_flag && a.given.count("--horizon") ? "flag" : "default";
        e["horizon_rule"] = auto_horizon_rule(frameskip, budget);
      }
      d[m] = std::move(e);
    }
    report.header["dinowm"] = std::move(d);
  }
  for (const auto& m : methods) {
    MethodReport mr;
    mr.name = m;
    mr.settings = planner_of(m).settings();
    mr.settings["mode"] = m.find("open") != std::string::npos ? RunMode::kOpen : RunMode::kMpc;
    report.methods.push_back(std::move(mr));
  }
  ProgressBar bar("compare " + a.env, static_cast<long>(a.episodes) * static_cast<long>(methods.size()));
  long done = 0;
  for (int ep = a.first_episode; ep < a.first_episode + a.episodes; ++ep) {
    const uint64_t seed = a.seed * 1000003ull + static_cast<uint64_t>(ep);
    for (auto& mr : report.methods) {
      const std::string& m = mr.name;
      // With DINO-WM in the run the goal's expert steps are measured (its auto horizon, the records);
      // a StaMo-only run makes its goals as before.
      EpisodeGoal goal;
      if (need_dwm) goal = make_episode_goal_measured(*env, seed, goals, budget);
      else goal.state = make_episode_goal(*env, seed, goals);
      const cv::Mat goal_img = render_state(*env, goal.state, ro);
      run.mode = mr.settings["mode"].get<RunMode>();
      int horizon = 0;
      if (m == "dinowm-open" && open_auto) dwm_open->set_horizon(auto_horizon(goal.expert_steps, frameskip, budget));
      if (m.rfind("dinowm", 0) == 0) horizon = (m == "dinowm-open" ? *dwm_open : *dwm_mpc).options().horizon;
      TracingEpisodePlanner traced(planner_of(m), *env);
      const Eigen::VectorXd start_state = env->state();
      const RunResult r = run_episode(a.pictures.empty() ? planner_of(m) : traced, *env, goal_img, seed, run, ro);
      if (!r.success) spdlog::debug("{} episode {} (seed {}): {}", m, ep, seed, r.message);
      EpisodeRecord rec = episode_record(r, ep, seed);
      rec.goal_steps = goal.expert_steps;
      rec.horizon = horizon;
      if (!a.pictures.empty()) {
        EpisodePictureInput pic;
        pic.title = m + ", " + a.env + ", episode " + std::to_string(ep) + " (seed " + std::to_string(seed) + ")";
        pic.start_state = start_state;
        pic.goal_state = goal.state;
        pic.calls = traced.calls();
        pic.steps = r.steps;
        pic.success = r.success;
        pic.goal_steps = goal.expert_steps;
        pic.image_cost = [&traced](const cv::Mat& img) { return traced.cost_of(img); };
        pic.planner_view = ro;
        if (goal.expert_steps > 0)
          pic.notes.push_back("goal: " + std::to_string(goal.expert_steps) + " expert steps away (" + a.goals +
                              "); budget " + std::to_string(budget) + " steps");
        if (horizon > 0)
          pic.notes.push_back("plan: H " + std::to_string(horizon) + " x k " + std::to_string(frameskip) + " = " +
                              std::to_string(horizon * frameskip) + " steps" +
                              (run.mode == RunMode::kMpc ? ", " + std::to_string(run.replan_every * frameskip) +
                                                       " executed per call"
                                                 : ", executed once"));
        if (!r.success) pic.notes.push_back("ended: " + r.message.substr(0, 56));
        char name[128];  // the env in the name: one folder may hold several environments' runs
        std::snprintf(name, sizeof name, "%s_%s_episode%03d.png", a.env.c_str(), m.c_str(), ep);
        write_rgb(fs::path(a.pictures) / name, render_episode_picture(*env, pic), a.force);
      }
      mr.episodes.push_back(std::move(rec));
      bar.update(++done);
    }
  }
  bar.finish();

  // Predictor facts from the bundle (recorded by train-predictor), optionally recomputed.
  nlohmann::json pred_json = nlohmann::json::object();
  if (manifest.has_part("predictor")) {
    pred_json = nlohmann::json::parse(manifest.part("predictor").extra, nullptr, false);
    if (pred_json.is_discarded()) pred_json = nlohmann::json::object();
  }
  if (dwm && !a.data.empty()) {
    require_file(a.data, "dataset");
    data::Dataset ds(a.data);
    std::vector<data::Episode> eps;
    auto valid = dinowm_feature_episodes(dwm->encoder(), ds, ds.valid_indices(), &eps, false);
    const PredictorEval ev = evaluate_predictor(dwm->predictor(), valid, 5);
    double nn = 0, cp = 0;
    const cv::Mat pic = dinowm_nn_picture(dwm->predictor(), valid, eps, 6, 5, a.seed, &nn, &cp);
    pred_json["valid_one_step_mse"] = ev.one_step_mse;
    pred_json["valid_one_step_copy_mse"] = ev.one_step_copy_mse;
    pred_json["valid_5_step_mse"] = ev.multi_step_mse;
    pred_json["valid_5_step_copy_mse"] = ev.multi_step_copy_mse;
    pred_json["valid_nn_state_error_5_step"] = nn;
    pred_json["valid_copy_state_error_5_step"] = cp;
    pred_json["recomputed_on"] = a.data;
    if (!a.nn_out.empty()) write_rgb(a.nn_out, pic, a.force);
  }

  report.extra["predictor"] = pred_json;
  nlohmann::json j = report_to_json(report);
  std::string md = j["markdown"].get<std::string>();
  if (!pred_json.empty() && pred_json.contains("valid_one_step_mse")) {
    char line[512];
    std::snprintf(line, sizeof line,
                  "\nPredictor (held-out, normalised feature MSE): 1 chunk %.4f (copy last frame %.4f); 5 chunks "
                  "autoregressive %.4f (copy last %.4f)\n",
                  pred_json.value("valid_one_step_mse", 0.0), pred_json.value("valid_one_step_copy_mse", 0.0),
                  pred_json.value("valid_5_step_mse", 0.0), pred_json.value("valid_5_step_copy_mse", 0.0));
    md += line;
    j["markdown"] = md;
  }

  if (!a.out.empty()) write_rgb(a.out, chart(chart_title(report), report), a.force);
  if (!a.md.empty()) write_text_atomic(a.md, md, a.force);
  if (!a.json_out.empty()) write_text_atomic(a.json_out, j.dump(2) + "\n", a.force);
  if (g.json)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << md;
}

}  // namespace

void add_compare_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<CompareArgs>();
  auto* c = app.add_subcommand("compare",
                               "StaMo vs the DINO-WM baseline on identical start/goal pairs (success, latency, steps)");
  c->add_option("--env", a->env, "Built-in environment (required unless --chart-from)");
  c->add_option("--model", a->model, "Bundle with encoder, heads and predictor (default models/<env>)");
  c->add_option("--episodes", a->episodes, "Episodes (each method runs the same start/goal pairs)");
  c->add_option("--seed", a->seed,
                "Episode seeds: seed * 1000003 + i (refused where the bundle's training data was collected: see "
                "--allow-training-seeds)");
  c->add_option("--first-episode", a->first_episode,
                "Run episodes i = first .. first + episodes - 1 (split a long run; `stamo report merge` joins)");
  c->add_option("--out", a->out, "Chart (PNG)");
  c->add_option("--md", a->md, "Also write the Markdown report here");
  c->add_option("--json-out", a->json_out, "Also write the JSON report here");
  add_force_flag(c, a->force);
  c->add_option("--methods", a->methods, "Comma list of stamo-open, stamo-mpc, dinowm-open, dinowm-mpc");
  c->add_option("--goals", a->goals, "dset (end of an expert segment) or random");
  c->add_option("--budget", a->budget, "Environment step budget per episode (0: env default)");
  c->add_option("--replan-every", a->replan_every, "MPC: chunks executed between plans (both planners)");
  c->add_option("--cem-samples", a->cem_samples,
                "DINO-WM CEM samples per iteration (default: the bundle's \"dinowm\" section, else 300)");
  c->add_option("--cem-topk", a->cem_topk, "DINO-WM CEM elites (default: the bundle's, else 30)");
  c->add_option("--cem-iters", a->cem_iters,
                "DINO-WM CEM iterations (default: the bundle's, e.g. 10 on wall and point_maze as DINO-WM's "
                "authors, else 30)");
  c->add_option("--horizon", a->horizon,
                "DINO-WM horizon in chunks, or auto (default): open loop ceil(goal expert steps / frameskip) "
                "(at most the step budget), MPC the bundle's (else 5)");
  c->add_option("--dinowm-method", a->dinowm_method, "cem or gd (default: the bundle's, else cem)");
  c->add_option("--dinowm-objective", a->dinowm_objective,
                "last (final predicted features vs goal, DINO-WM's default) or all (every chunk, weighted 2^i) "
                "(default: the bundle's, else last)");
  c->add_option("--stamo-path", a->stamo_path, "StaMo's latent path planner (default: the planner's)")
      ->check(CLI::IsMember(path_planner_names()));
  c->add_option("--pictures", a->pictures,
                "Folder: one PNG per episode and method (<env>_<method>_episodeNNN.png): the path taken over the "
                "top-down view, each plan's end, start/goal/final frames, predicted cost against distance per call");
  c->add_option("--data", a->data, "Dataset: recompute the predictor's held-out errors and the NN picture");
  c->add_option("--nn-out", a->nn_out, "With --data: write the nearest-neighbour picture (PNG)");
  c->add_flag("--allow-training-seeds", a->allow_training_seeds,
              "Run episodes whose seeds the bundle's training data was collected from (warns loudly)");
  c->add_option("--chart-from", a->chart_from,
                "Run nothing: draw the chart (--out) of a report JSON (--json-out, or merged by `stamo report merge`)");
  c->callback([a, &g, c] {
    for (const char* f : {"--cem-samples", "--cem-topk", "--cem-iters", "--horizon", "--dinowm-method",
                          "--dinowm-objective"})
      if (c->get_option(f)->count() > 0) a->given.insert(f);
    // Before a comparison's long work; --chart-from (instant) reports a bad report first, the write checks.
    if (a->chart_from.empty()) check_outputs({a->out, a->md, a->json_out, a->nn_out}, a->force);
    run(*a, g);
  });
}

}  // namespace stamo::cli
