// `stamo compare`: StaMo (open loop, MPC) against the DINO-WM style baseline
// (CEM open loop, CEM MPC) on identical start/goal pairs with the same
// environment step budget. The execution loop is the same for every method
// (and mirrors run_episode in planner/runner.cc): render, plan, execute the
// whole plan (open) or `replan_every` chunks (MPC), stop at success or budget.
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
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "predictor_data.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/dinowm/dinowm_planner.h"
#include "stamo/planner/planner.h"
#include "stamo/planner/runner.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {


namespace {

using Clock = std::chrono::steady_clock;

/// The four compared methods, in report and chart order.
constexpr std::array<const char*, 4> kMethods = {"stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc"};
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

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
  std::string goals = "dset";
  int budget = 0;         // 0: the environment's max_episode_steps
  int replan_every = 1;   // chunks executed between MPC plans (both planners)
  int cem_samples = 300;
  int cem_topk = 30;
  int cem_iters = 30;
  int horizon = 5;
  std::string dinowm_method = "cem";
  std::string dinowm_objective = "last";
  std::string stamo_path = PlanOptions{}.path_planner;  // StaMo's latent path planner
  std::string data;       // optional: recompute predictor errors + NN picture
  std::string nn_out;
  std::string chart_from;  // re-draw the chart from this report JSON instead of running
};

/// One method's episode outcomes.
struct MethodStats {
  std::vector<double> call_ms, episode_ms, steps;
  std::vector<double> final_distance;
  int successes = 0, episodes = 0, failed_plans = 0, plans = 0;
  nlohmann::json per_episode = nlohmann::json::array();  ///< one record per episode (merge-compare.py)
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}
double mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

/// A planning function: current image -> plan (the caller times it).
using PlanFn = std::function<PlanResult(const cv::Mat& now)>;

/// Executes episode `episode` with `plan_fn`; the env is reset and its goal set.
void run_one(sim::Environment& env, const PlanFn& plan_fn, bool open, int replan_every, int budget,
             const sim::RenderOptions& ro, int episode, MethodStats& st) {
  const Eigen::VectorXd goal = env.goal();
  int steps = 0;
  double plan_total = 0;
  bool success = env.success();
  const size_t first_call = st.call_ms.size();
  while (!success && steps < budget) {
    const cv::Mat now = env.render(ro).clone();
    const auto t0 = Clock::now();
    PlanResult plan = plan_fn(now);
    const double ms = ms_since(t0);
    plan_total += ms;
    st.call_ms.push_back(ms);
    ++st.plans;
    if (!plan) {
      ++st.failed_plans;
      spdlog::debug("plan failed: {}", plan.message);
      break;
    }
    const int rows = static_cast<int>(plan.actions.rows());
    const int execute = open ? rows : std::min(rows, replan_every * std::max(1, plan.chunk));
    if (execute == 0) break;
    for (int t = 0; t < execute && steps < budget; ++t) {
      const sim::StepResult s = env.step(plan.actions.row(t).transpose());
      ++steps;
      if (s.success || env.success()) {
        success = true;
        break;
      }
    }
    spdlog::debug("plan {}: {} steps executed, goal distance {:.4f}, plan call {:.1f} ms", st.plans, steps,
                  goal_distance(env, goal), ms);
    if (open) break;
  }
  ++st.episodes;
  if (success) ++st.successes;
  st.episode_ms.push_back(plan_total);
  st.steps.push_back(steps);
  st.final_distance.push_back(goal_distance(env, goal));
  st.per_episode.push_back({{"episode", episode},
                            {"success", success},
                            {"steps", steps},
                            {"plan_ms", plan_total},
                            {"final_distance", st.final_distance.back()},
                            {"call_ms", std::vector<double>(st.call_ms.begin() + static_cast<long>(first_call),
                                                            st.call_ms.end())}});
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

/// Bar chart: success rate per method (left) and plan-call latency p50 on a log scale (right).
cv::Mat chart(const std::string& title, const std::vector<std::string>& names,
              const std::map<std::string, MethodStats>& stats) {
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
  const int n = static_cast<int>(names.size());
  const int bw = std::max(10, (panel_w - 40) / std::max(1, n) - 12);
  for (int i = 0; i < n; ++i) {
    const auto& s = stats.at(names[i]);
    const double rate = s.episodes ? static_cast<double>(s.successes) / s.episodes : 0;
    const int xs = x_s + 15 + i * (bw + 12);
    const int ys = bottom - static_cast<int>((bottom - top) * rate);
    cv::rectangle(img, {xs, ys}, {xs + bw, bottom}, colours[i % 4], cv::FILLED);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", rate);
    cv::putText(img, buf, cv::Point(xs, ys - 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const double p50 = percentile(s.call_ms, 0.5);
    const double l = std::clamp(std::log10(std::max(p50, 1e-2)), lmin, lmax);
    const int xl = x_l + 15 + i * (bw + 12);
    const int yl = bottom - static_cast<int>((bottom - top) * (l - lmin) / (lmax - lmin));
    cv::rectangle(img, {xl, yl}, {xl + bw, bottom}, colours[i % 4], cv::FILLED);
    std::snprintf(buf, sizeof buf, p50 < 10 ? "%.2f" : "%.0f", p50);
    cv::putText(img, buf, cv::Point(xl, yl - 4), cv::FONT_HERSHEY_PLAIN, 0.9, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    // legend
    cv::rectangle(img, {10 + i * 185, 325}, {24 + i * 185, 339}, colours[i % 4], cv::FILLED);
    cv::putText(img, names[i], cv::Point(30 + i * 185, 337), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  return img;
}

std::string chart_title(const std::string& env, int episodes, const std::string& stamo_path,
                        const std::string& dinowm_method, const std::string& objective) {
  return "stamo compare --env " + env + ", " + std::to_string(episodes) + " episodes, StaMo path " + stamo_path +
         ", DINO-WM " + dinowm_method + " \"" + objective + "\" objective";
}

/// --chart-from: the chart of a report written by --json-out or merged by scripts/merge-compare.py
/// (success counts and every plan call's latency from its per-episode records), nothing run.
void chart_from_report(const CompareArgs& a) {
  if (a.out.empty()) throw UsageError("--chart-from needs --out CHART.png");
  std::ifstream in(a.chart_from);
  if (!in) throw UsageError("--chart-from: cannot read " + a.chart_from);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw UsageError("--chart-from: " + a.chart_from + " is not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("methods") || !j["methods"].is_object() || j["methods"].empty())
    throw UsageError("--chart-from: " + a.chart_from + " is not a stamo compare report (no \"methods\")");
  std::vector<std::string> names;
  std::map<std::string, MethodStats> stats;
  try {
    for (const char* m : kMethods) {
      if (!j["methods"].contains(m)) continue;
      const auto& r = j["methods"][m];
      MethodStats st;
      st.successes = r.at("successes").get<int>();
      st.episodes = r.at("episodes").get<int>();
      for (const auto& e : r.value("per_episode", nlohmann::json::array()))
        for (const auto& ms : e.at("call_ms")) st.call_ms.push_back(ms.get<double>());
      if (st.call_ms.empty()) st.call_ms.push_back(r.at("plan_call_ms_p50").get<double>());
      names.emplace_back(m);
      stats[m] = std::move(st);
    }
    if (names.empty()) throw UsageError("--chart-from: " + a.chart_from + " has none of the four methods");
    const auto d = j.value("dinowm_options", nlohmann::json::object());
    write_rgb(a.out, chart(chart_title(j.at("env").get<std::string>(), j.at("episodes").get<int>(),
                                       j.value("stamo_path", std::string("rrtconnect")),
                                       d.value("method", std::string("cem")), d.value("objective", std::string("last"))),
                           names, stats),
              a.force);
  } catch (const nlohmann::json::exception& e) {
    throw UsageError("--chart-from: " + a.chart_from + ": " + e.what());
  }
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

  DynamicsSearchOptions dopt;
  dopt.method = a.dinowm_method;
  dopt.samples = a.cem_samples;
  dopt.topk = a.cem_topk;
  dopt.iterations = a.cem_iters;
  dopt.horizon = a.horizon;
  dopt.objective = a.dinowm_objective;
  dopt.validate();  // std::invalid_argument -> exit 2, naming the value
  if (a.goals != "dset" && a.goals != "random") throw UsageError("--goals must be dset or random, got '" + a.goals + "'");
  require_file(fs::path(model) / kManifestFileName, "bundle manifest");

  const Manifest manifest = read_manifest(model);
  auto env = sim::make_environment(a.env);
  if (!manifest.env.empty() && manifest.env != a.env)
    throw UsageError("bundle " + model + " is for env '" + manifest.env + "', not '" + a.env + "'");
  const sim::RenderOptions ro{manifest.image.width, manifest.image.height,
                              manifest.image.camera.empty() ? "top" : manifest.image.camera};
  const int budget = a.budget > 0 ? a.budget : env->max_episode_steps();

  bool need_stamo = false, need_dwm = false;
  for (const auto& m : methods) (m.rfind("stamo", 0) == 0 ? need_stamo : need_dwm) = true;
  std::unique_ptr<Planner> stamo;
  if (need_stamo) stamo = Planner::load(model);
  std::unique_ptr<DinoWmPlanner> dwm;
  if (need_dwm) dwm = std::make_unique<DinoWmPlanner>(load_dinowm_planner(model));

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
      po.path_planner = a.stamo_path;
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

  GoalOptions goals;
  goals.kind = a.goals;
  std::map<std::string, MethodStats> stats;
  for (const auto& m : methods) stats[m];
  ProgressBar bar("compare " + a.env, static_cast<long>(a.episodes) * static_cast<long>(methods.size()));
  long done = 0;
  for (int ep = a.first_episode; ep < a.first_episode + a.episodes; ++ep) {
    const uint64_t seed = a.seed * 1000003ull + static_cast<uint64_t>(ep);
    for (const auto& m : methods) {
      const Eigen::VectorXd goal_state = make_episode_goal(*env, seed, goals);
      const cv::Mat goal_img = render_state(*env, goal_state, ro);
      const bool open = m.find("open") != std::string::npos;
      if (m.rfind("stamo", 0) == 0) {
        PlanOptions po;
        po.seed = seed;
        po.path_planner = a.stamo_path;
        bool fallback_used = false;
        PlanFn fn = [&](const cv::Mat& now) {
          PlanResult r = stamo->plan(now, goal_img, po);
          if (!r && r.status == PlanStatus::kNoPath && !open) {  // as run_episode's straight_fallback
            PlanOptions p2 = po;
            p2.path_planner = "none";
            r = stamo->plan(now, goal_img, p2);
            fallback_used = true;
          }
          return r;
        };
        run_one(*env, fn, open, a.replan_every, budget, ro, ep, stats[m]);
      } else {
        std::mt19937_64 rng(seed ^ 0xD1B54A32D192ED03ull);
        const MatrixRowF goal_f = dwm->encoder().dense_features(goal_img);
        const int k = dwm->predictor().options().frameskip;
        const int hist_len = dwm->predictor().options().history;
        std::vector<MatrixRowF> history;
        Eigen::MatrixXd warm;
        bool have_warm = false;
        PlanFn fn = [&](const cv::Mat& now) {
          const auto t0 = Clock::now();
          history.push_back(dwm->encoder().dense_features(now));
          if (static_cast<int>(history.size()) > hist_len) history.erase(history.begin());
          const double enc_ms = ms_since(t0);
          PlanResult r = dwm->plan_features(history, goal_f, dopt, rng, nullptr, have_warm ? &warm : nullptr);
          r.timings.encode_ms = enc_ms;
          if (r && !open) {
            // MPC warm start: the rest of this plan, shifted by the executed chunks.
            const int shift = std::min<int>(static_cast<int>(r.actions.rows()) - 1, a.replan_every * k);
            warm = r.actions.bottomRows(r.actions.rows() - shift);
            have_warm = true;
          }
          return r;
        };
        run_one(*env, fn, open, a.replan_every, budget, ro, ep, stats[m]);
      }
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

  nlohmann::json j;
  j["env"] = a.env;
  j["model"] = model;
  j["episodes"] = a.episodes;
  j["first_episode"] = a.first_episode;
  j["seed"] = a.seed;
  j["stamo_path"] = a.stamo_path;
  if (stamo) j["stamo_refiner"] = stamo->refiner_options().algorithm;
  j["goals"] = a.goals;
  j["step_budget"] = budget;
  j["replan_every_chunks"] = a.replan_every;
  j["dinowm_options"] = {{"method", dopt.method},     {"horizon", dopt.horizon}, {"samples", dopt.samples},
                         {"topk", dopt.topk},         {"iterations", dopt.iterations},
                         {"objective", dopt.objective}};
  j["predictor"] = pred_json;
  std::ostringstream md;
  md << "### stamo compare --env " << a.env << " (" << a.episodes << " episodes"
     << (a.first_episode > 0 ? " from episode " + std::to_string(a.first_episode) : std::string()) << ", seed "
     << a.seed << ", goals "
     << a.goals << ", budget " << budget << " steps, StaMo path " << a.stamo_path
     << (stamo ? ", refiner " + stamo->refiner_options().algorithm : std::string()) << ")\n\n";
  md << "| method | success | plan call p50 / p95 (ms) | planning per episode p50 / p95 (ms) | env steps (mean) | "
        "plans / episode | final goal distance (mean) |\n|---|---|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const auto& s = stats[m];
    const double rate = s.episodes ? static_cast<double>(s.successes) / s.episodes : 0;
    j["methods"][m] = {{"success_rate", rate},
                       {"successes", s.successes},
                       {"episodes", s.episodes},
                       {"plan_call_ms_p50", percentile(s.call_ms, 0.5)},
                       {"plan_call_ms_p95", percentile(s.call_ms, 0.95)},
                       {"episode_plan_ms_p50", percentile(s.episode_ms, 0.5)},
                       {"episode_plan_ms_p95", percentile(s.episode_ms, 0.95)},
                       {"env_steps_mean", mean(s.steps)},
                       {"plans", s.plans},
                       {"failed_plans", s.failed_plans},
                       {"final_distance_mean", mean(s.final_distance)},
                       {"per_episode", s.per_episode}};
    char line[512];
    std::snprintf(line, sizeof line, "| %s | %d/%d (%.0f%%) | %.3g / %.3g | %.3g / %.3g | %.1f | %.1f | %.4f |\n",
                  m.c_str(), s.successes, s.episodes, 100 * rate, percentile(s.call_ms, 0.5),
                  percentile(s.call_ms, 0.95), percentile(s.episode_ms, 0.5), percentile(s.episode_ms, 0.95),
                  mean(s.steps), static_cast<double>(s.plans) / std::max(1, s.episodes), mean(s.final_distance));
    md << line;
  }
  auto ratio = [&](const std::string& slow, const std::string& fast) -> double {
    if (!stats.count(slow) || !stats.count(fast)) return 0;
    const double f = percentile(stats[fast].call_ms, 0.5);
    return f > 0 ? percentile(stats[slow].call_ms, 0.5) / f : 0;
  };
  const double r_open = ratio("dinowm-open", "stamo-open"), r_mpc = ratio("dinowm-mpc", "stamo-mpc");
  j["speed_ratio_open_p50"] = r_open;
  j["speed_ratio_mpc_p50"] = r_mpc;
  if (r_open > 0 || r_mpc > 0) {
    auto fmt = [](double r) {
      char b[32];
      if (r > 0) std::snprintf(b, sizeof b, "%.0fx", r);
      else std::snprintf(b, sizeof b, "n/a (not run)");
      return std::string(b);
    };
    md << "\nDINO-WM plan call / StaMo plan call (p50, same process): open " << fmt(r_open) << ", MPC "
       << fmt(r_mpc) << "\n";
  }
  if (!pred_json.empty() && pred_json.contains("valid_one_step_mse")) {
    char line[512];
    std::snprintf(line, sizeof line,
                  "\nPredictor (held-out, normalised feature MSE): 1 chunk %.4f (copy last frame %.4f); 5 chunks "
                  "autoregressive %.4f (copy last %.4f)\n",
                  pred_json.value("valid_one_step_mse", 0.0), pred_json.value("valid_one_step_copy_mse", 0.0),
                  pred_json.value("valid_5_step_mse", 0.0), pred_json.value("valid_5_step_copy_mse", 0.0));
    md << line;
  }
  md << "\nDINO-WM: " << dopt.method << ", H=" << dopt.horizon << ", " << dopt.samples << " samples, top-"
     << dopt.topk << ", " << dopt.iterations << " iterations, \"" << dopt.objective << "\" objective; MPC replans every " << a.replan_every
     << " chunk(s), warm-started.\n";
  j["markdown"] = md.str();

  if (!a.out.empty()) {
    std::vector<std::string> names = methods;
    write_rgb(a.out, chart(chart_title(a.env, a.episodes, a.stamo_path, dopt.method, dopt.objective), names, stats),
              a.force);
  }
  if (!a.md.empty()) write_text_atomic(a.md, md.str(), a.force);
  if (!a.json_out.empty()) write_text_atomic(a.json_out, j.dump(2) + "\n", a.force);
  if (g.json)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << md.str();
}

}  // namespace

void add_compare_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<CompareArgs>();
  auto* c = app.add_subcommand("compare",
                               "StaMo vs the DINO-WM baseline on identical start/goal pairs (success, latency, steps)");
  c->add_option("--env", a->env, "Built-in environment (required unless --chart-from)");
  c->add_option("--model", a->model, "Bundle with encoder, heads and predictor (default models/<env>)");
  c->add_option("--episodes", a->episodes, "Episodes (each method runs the same start/goal pairs)");
  c->add_option("--seed", a->seed, "Episode seeds: seed * 1000003 + i");
  c->add_option("--first-episode", a->first_episode,
                "Run episodes i = first .. first + episodes - 1 (split a long run; scripts/merge-compare.py joins)");
  c->add_option("--out", a->out, "Chart (PNG)");
  c->add_option("--md", a->md, "Also write the Markdown report here");
  c->add_option("--json-out", a->json_out, "Also write the JSON report here");
  add_force_flag(c, a->force);
  c->add_option("--methods", a->methods, "Comma list of stamo-open, stamo-mpc, dinowm-open, dinowm-mpc");
  c->add_option("--goals", a->goals, "dset (end of an expert segment) or random");
  c->add_option("--budget", a->budget, "Environment step budget per episode (0: env default)");
  c->add_option("--replan-every", a->replan_every, "MPC: chunks executed between plans (both planners)");
  c->add_option("--cem-samples", a->cem_samples, "DINO-WM CEM samples per iteration (default 300)");
  c->add_option("--cem-topk", a->cem_topk, "DINO-WM CEM elites (default 30)");
  c->add_option("--cem-iters", a->cem_iters, "DINO-WM CEM iterations (default 30)");
  c->add_option("--horizon", a->horizon, "DINO-WM horizon in chunks (default 5)");
  c->add_option("--dinowm-method", a->dinowm_method, "cem or gd");
  c->add_option("--dinowm-objective", a->dinowm_objective,
                "last (final predicted features vs goal, DINO-WM's default) or all (every chunk, weighted 2^i)");
  c->add_option("--stamo-path", a->stamo_path, "StaMo's latent path planner (default: the planner's)")
      ->check(CLI::IsMember(path_planner_names()));
  c->add_option("--data", a->data, "Dataset: recompute the predictor's held-out errors and the NN picture");
  c->add_option("--nn-out", a->nn_out, "With --data: write the nearest-neighbour picture (PNG)");
  c->add_option("--chart-from", a->chart_from,
                "Run nothing: draw the chart (--out) of a report JSON (--json-out, or merged by scripts/merge-compare.py)");
  c->callback([a, &g] {
    // Before a comparison's long work; --chart-from (instant) reports a bad report first, the write checks.
    if (a->chart_from.empty()) check_outputs({a->out, a->md, a->json_out, a->nn_out}, a->force);
    run(*a, g);
  });
}

}  // namespace stamo::cli
