#include "stamo/eval/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "stamo/common/json_options.h"
#include "stamo/eval/episode_goal.h"
#include "stamo/eval/episode_planner.h"
#include "stamo/planner/planner.h"

namespace stamo {

std::string_view to_string(RunMode mode) { return mode == RunMode::kOpen ? "open" : "mpc"; }

RunMode parse_run_mode(std::string_view name) {
  if (name == "open") return RunMode::kOpen;
  if (name == "mpc") return RunMode::kMpc;
  throw std::invalid_argument("unknown mode '" + printable(std::string(name)) + "' (open, mpc)");
}

void to_json(nlohmann::json& j, RunMode v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, RunMode& v) { v = parse_run_mode(json_name(j, "mode")); }

std::string_view to_string(GoalKind kind) { return kind == GoalKind::kRandom ? "random" : "dset"; }

GoalKind parse_goal_kind(std::string_view name) {
  if (name == "dset") return GoalKind::kDset;
  if (name == "random") return GoalKind::kRandom;
  throw std::invalid_argument("unknown goals '" + printable(std::string(name)) + "' (dset, random)");
}

cv::Mat render_state(sim::Environment& env, const Eigen::VectorXd& state, const sim::RenderOptions& render) {
  const Eigen::VectorXd now = env.state();
  env.set_state(state);
  cv::Mat img = env.render(render).clone();
  env.set_state(now);
  return img;
}

double goal_distance(const sim::Environment& env, const Eigen::VectorXd& goal_state) {
  const Eigen::VectorXd s = env.state();
  double d2 = 0;
  for (int i : env.goal_indices()) d2 += (s[i] - goal_state[i]) * (s[i] - goal_state[i]);
  return std::sqrt(d2);
}

void RunOptions::validate() const {
  if (mode != RunMode::kOpen && mode != RunMode::kMpc)
    throw std::invalid_argument("run_episode: mode must be open or mpc, got " + std::to_string(static_cast<int>(mode)));
  if (replan_every < 1)
    throw std::invalid_argument("run_episode: replan_every must be >= 1, got " + std::to_string(replan_every));
  if (max_steps < 0) throw std::invalid_argument("run_episode: max_steps must be >= 0, got " + std::to_string(max_steps));
  plan.validate();
}

void GoalOptions::validate() const {
  if (kind != GoalKind::kDset && kind != GoalKind::kRandom)
    throw std::invalid_argument("make_episode_goal: goals must be dset or random, got " +
                                std::to_string(static_cast<int>(kind)));
  if (segment_steps < 0)
    throw std::invalid_argument("make_episode_goal: segment_steps must be >= 0, got " + std::to_string(segment_steps));
  if (!(expert_noise >= 0) || !std::isfinite(expert_noise))
    throw std::invalid_argument("make_episode_goal: expert_noise must be finite and >= 0, got " + std::to_string(expert_noise));
}

RunResult run_episode(EpisodePlanner& planner, sim::Environment& env, const cv::Mat& goal_image,
                      uint64_t episode_seed, const RunOptions& o, const sim::RenderOptions& render) {
  o.validate();
  RunResult r;
  const int budget = o.max_steps > 0 ? o.max_steps : env.max_episode_steps();
  const Eigen::VectorXd goal = env.goal();
  planner.begin_episode(goal_image, episode_seed, o);
  auto finish = [&](std::string msg) {
    if (o.keep_frames) r.frames.push_back(env.render(render).clone());
    r.success = env.success();
    if (!r.success) r.message = std::move(msg);
    r.final_distance = goal_distance(env, goal);
    return r;
  };
  if (env.success()) return finish("");
  while (r.steps < budget) {
    const cv::Mat now = env.render(render).clone();
    if (o.keep_frames) r.frames.push_back(now);
    const auto t0 = std::chrono::steady_clock::now();
    const PlanResult plan = planner.plan(now);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++r.plans;
    r.call_ms.push_back(ms);
    r.plan_ms += ms;
    if (!plan.message.empty())  // why a detour fell back or failed (stamo -v)
      spdlog::debug("runner: plan {} ({}, {:.0f} ms): {}", r.plans, to_string(plan.status), ms, plan.message);
    if (!plan) {
      ++r.failed_plans;
      return finish(std::string("plan failed: ") + to_string(plan.status) + ": " + plan.message);
    }
    if (plan.mode != PathMode::kStraight) ++r.ompl_plans;
    const int rows = static_cast<int>(plan.actions.rows());
    const int execute = o.mode == RunMode::kOpen ? rows : std::min(rows, o.replan_every * std::max(1, plan.chunk));
    if (execute == 0) return finish("plan has no actions");
    for (int t = 0; t < execute && r.steps < budget; ++t) {
      const sim::StepResult s = env.step(plan.actions.row(t).transpose());
      ++r.steps;
      if (s.success || env.success()) return finish("");
    }
    spdlog::debug("runner: plan {}: {} steps executed, goal distance {:.4f}", r.plans, r.steps,
                  goal_distance(env, goal));
    if (o.mode == RunMode::kOpen) return finish("open-loop plan executed without reaching the goal");
  }
  return finish("step budget of " + std::to_string(budget) + " used up");
}

RunResult run_episode(const Planner& planner, sim::Environment& env, const cv::Mat& goal_image,
                      const RunOptions& o, const sim::RenderOptions& render) {
  StamoEpisodePlanner stamo(planner, StamoEpisodeOptions{o.plan, o.straight_fallback, false});
  return run_episode(stamo, env, goal_image, 0, o, render);
}

namespace {

/// The goal of make_episode_goal; with `max_steps` > 0 also the expert steps to it (see EpisodeGoal).
EpisodeGoal episode_goal(sim::Environment& env, uint64_t seed, const GoalOptions& g, int max_steps) {
  g.validate();
  EpisodeGoal out;
  env.reset(seed);
  if (g.kind == GoalKind::kRandom) {
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 17);
    out.state = env.sample_goal(rng);
    env.set_goal(out.state);
    if (max_steps > 0) {
      auto expert = sim::make_policy(env, "expert", g.expert_noise, seed + 1000003ull);
      expert->reset();
      while (out.expert_steps < max_steps && !env.success()) {
        (void)env.step(expert->act(env));
        ++out.expert_steps;
      }
      env.reset(seed);  // back at the start (and step counter at 0)
      env.set_goal(out.state);
    }
    return out;
  }
  const Eigen::VectorXd start = env.state();
  const int steps = g.segment_steps > 0 ? g.segment_steps : std::max(1, env.max_episode_steps() / 2);
  auto expert = sim::make_policy(env, "expert", g.expert_noise, seed + 1000003ull);
  expert->reset();
  for (int t = 0; t < steps; ++t) {
    const sim::StepResult s = env.step(expert->act(env));
    ++out.expert_steps;
    if (s.success) break;  // the expert reached its own goal: the segment ends here
  }
  out.state = env.state();
  env.reset(seed);  // the same start (and step counter at 0)
  env.set_state(start);
  env.set_goal(out.state);
  return out;
}

}  // namespace

Eigen::VectorXd make_episode_goal(sim::Environment& env, uint64_t seed, const GoalOptions& g) {
  return episode_goal(env, seed, g, 0).state;
}

EpisodeGoal make_episode_goal_measured(sim::Environment& env, uint64_t seed, const GoalOptions& g, int max_steps) {
  if (max_steps < 1)
    throw std::invalid_argument("make_episode_goal_measured: max_steps must be >= 1, got " + std::to_string(max_steps));
  return episode_goal(env, seed, g, max_steps);
}

}  // namespace stamo
