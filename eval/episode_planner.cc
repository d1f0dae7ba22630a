#include "stamo/eval/episode_planner.h"

#include <algorithm>
#include <chrono>

#include "stamo/common/timing.h"
#include "stamo/dinowm/dinowm_planner.h"
#include "stamo/planner/planner.h"
#include "stamo/eval/runner.h"

namespace stamo {

nlohmann::json search_settings(const DynamicsSearchOptions& o) {
  return {{"method", o.method},         {"horizon", o.horizon},     {"samples", o.samples},
          {"topk", o.topk},             {"iterations", o.iterations}, {"init_std", o.init_std},
          {"min_std", o.min_std},       {"gd_steps", o.gd_steps},   {"gd_lr", o.gd_lr},
          {"gd_restarts", o.gd_restarts}, {"objective", o.objective}, {"objective_base", o.objective_base}};
}

StamoEpisodePlanner::StamoEpisodePlanner(const Planner& planner, StamoEpisodeOptions options)
    : planner_(planner), options_(std::move(options)), episode_plan_(options_.plan) {
  options_.validate();
}

void StamoEpisodeOptions::validate() const { plan.validate(); }

void StamoEpisodePlanner::begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) {
  goal_ = goal_image;
  episode_plan_ = options_.plan;
  if (options_.seed_per_episode) episode_plan_.seed = episode_seed;
  fallback_ = options_.straight_fallback && run.mode == RunMode::kMpc;
}

PlanResult StamoEpisodePlanner::plan(const cv::Mat& current_image) {
  PlanResult r = planner_.plan(current_image, goal_, episode_plan_);
  if (!r && r.status == PlanStatus::kNoPath && fallback_) {
    PlanOptions straight = episode_plan_;
    straight.path_planner = PathPlanner::kNone;
    r = planner_.plan(current_image, goal_, straight);
  }
  return r;
}

nlohmann::json StamoEpisodePlanner::settings() const {
  const PlanOptions& p = options_.plan;
  const std::string search(to_string(p.search.value_or(planner_.default_search())));
  nlohmann::json j = {{"planner", "stamo"},
                      {"path_planner", p.path_planner},
                      {"head", p.head.empty() ? planner_.default_head() : p.head},
                      {"refine", p.refine},
                      {"refiner", planner_.refiner_options().algorithm},
                      {"search", search},
                      {"max_waypoints", p.max_waypoints},
                      {"straight_fallback", options_.straight_fallback}};
  if (search == "cem") {
    j["search_options"] = search_settings(planner_.search_options());
    j["search_seed"] = std::string(to_string(p.search_seed.value_or(planner_.default_search_seed())));
  }
  if (options_.seed_per_episode) j["seed"] = "episode";
  else j["seed"] = p.seed;
  return j;
}

DinoWmEpisodePlanner::DinoWmEpisodePlanner(const DinoWmPlanner& planner, DynamicsSearchOptions options)
    : planner_(planner), options_(std::move(options)) {
  options_.validate();
}

void DinoWmEpisodePlanner::begin_episode(const cv::Mat& goal_image, uint64_t episode_seed, const RunOptions& run) {
  rng_.seed(episode_seed ^ 0xD1B54A32D192ED03ull);
  goal_ = planner_.encoder().dense_features(goal_image);
  history_.clear();
  warm_.resize(0, 0);
  have_warm_ = false;
  last_cost_ = std::numeric_limits<double>::quiet_NaN();
  open_ = run.mode == RunMode::kOpen;
  replan_every_ = run.replan_every;
}

PlanResult DinoWmEpisodePlanner::plan(const cv::Mat& current_image) {
  const auto t0 = std::chrono::steady_clock::now();
  history_.push_back(planner_.encoder().dense_features(current_image));
  const int hist_len = planner_.predictor().options().history;
  if (static_cast<int>(history_.size()) > hist_len) history_.erase(history_.begin());
  const double enc_ms = ms_since(t0);
  DynamicsSearchInfo info;
  PlanResult r = planner_.plan_features(history_, goal_, options_, rng_, &info, have_warm_ ? &warm_ : nullptr);
  r.timings.encode_ms = enc_ms;
  last_cost_ = r ? info.cost : std::numeric_limits<double>::quiet_NaN();
  if (r && !open_) {
    // MPC warm start: the rest of this plan, shifted by the chunks the loop executes.
    const int k = planner_.predictor().options().frameskip;
    const int shift = std::min<int>(static_cast<int>(r.actions.rows()) - 1, replan_every_ * k);
    warm_ = r.actions.bottomRows(r.actions.rows() - shift);
    have_warm_ = true;
  }
  return r;
}

}  // namespace stamo

namespace stamo {

double DinoWmEpisodePlanner::cost_of(const cv::Mat& image) const {
  if (goal_.size() == 0) return std::numeric_limits<double>::quiet_NaN();
  return planner_.predictor().feature_mse(planner_.encoder().dense_features(image), goal_);
}

void DinoWmEpisodePlanner::set_horizon(int chunks) {
  DynamicsSearchOptions o = options_;
  o.horizon = chunks;
  o.validate();
  options_ = o;
}

nlohmann::json DinoWmEpisodePlanner::settings() const {
  nlohmann::json j = search_settings(options_);
  if (episode_horizons_) j["horizon"] = "auto";
  j["planner"] = "dinowm";
  j["history"] = planner_.predictor().options().history;
  j["frameskip"] = planner_.predictor().options().frameskip;
  j["seed"] = "episode";
  return j;
}

}  // namespace stamo
