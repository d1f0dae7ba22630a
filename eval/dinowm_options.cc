#include "stamo/eval/dinowm_options.h"

#include <algorithm>
#include <stdexcept>

#include "stamo/eval/episode_planner.h"

namespace stamo {

void DinoWmResolvedOptions::validate() const {
  options.validate();
  if (!source.is_object()) throw std::invalid_argument("DinoWmResolvedOptions: source must be a JSON object");
}

DinoWmResolvedOptions resolve_dinowm_options(const DinoWmBundleDefaults& bundle, const nlohmann::json& flags) {
  DinoWmResolvedOptions r;
  r.options = bundle.search;
  from_json(flags, r.options);
  r.options.validate();
  const nlohmann::json all = search_settings(r.options);
  for (const auto& [k, v] : all.items()) {
    const bool from_bundle = std::find(bundle.keys.begin(), bundle.keys.end(), k) != bundle.keys.end();
    r.source[k] = flags.contains(k) ? "flag" : from_bundle ? "bundle" : "default";
  }
  r.validate();
  return r;
}

int auto_horizon(int goal_steps, int frameskip, int step_budget) {
  if (frameskip < 1) throw std::invalid_argument("auto horizon: frameskip must be >= 1, got " + std::to_string(frameskip));
  if (goal_steps < 0) throw std::invalid_argument("auto horizon: goal steps must be >= 0, got " + std::to_string(goal_steps));
  if (step_budget < 1) throw std::invalid_argument("auto horizon: step budget must be >= 1, got " + std::to_string(step_budget));
  const long long cover = (static_cast<long long>(goal_steps) + frameskip - 1) / frameskip;
  const long long budget = (static_cast<long long>(step_budget) + frameskip - 1) / frameskip;
  const long long cap = std::min<long long>(kMaxAutoHorizon, budget);
  return static_cast<int>(std::clamp<long long>(cover, 1, std::max<long long>(1, cap)));
}

std::string auto_horizon_rule(int frameskip, int step_budget) {
  return "ceil(goal expert steps / frameskip " + std::to_string(frameskip) + "), at most " +
         std::to_string(auto_horizon(1 << 30, frameskip, step_budget)) + " chunks";
}

}  // namespace stamo
