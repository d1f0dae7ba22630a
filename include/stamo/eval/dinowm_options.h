#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "stamo/dinowm/dinowm_defaults.h"
#include "stamo/optimize/dynamics_search.h"

namespace stamo {

/// DINO-WM's effective search options of a run and where each one came from.
struct DinoWmResolvedOptions {
  DynamicsSearchOptions options;
  /// {key: "flag" | "bundle" | "default"} for every key of search_settings(options).
  nlohmann::json source = nlohmann::json::object();
  /// Throws std::invalid_argument as options.validate() does, or when `source` is not an object.
  void validate() const;
};

/// DynamicsSearchOptions{}, then the bundle's keys over them, then the keys of `flags` (a JSON
/// object of DynamicsSearchOptions keys the user gave explicitly) over those; validated. Throws
/// std::invalid_argument naming the key or value (from_json, validate).
DinoWmResolvedOptions resolve_dinowm_options(const DinoWmBundleDefaults& bundle, const nlohmann::json& flags);

/// Largest horizon (chunks) `--horizon auto` gives: DynamicsSearchOptions::validate's bound.
inline constexpr int kMaxAutoHorizon = 50;

/// The open-loop horizon that covers a goal `goal_steps` expert steps away with chunks of
/// `frameskip` steps: ceil(goal_steps / frameskip), at least 1 and at most
/// min(kMaxAutoHorizon, ceil(step_budget / frameskip)) (a plan longer than the budget is never
/// executed). Throws std::invalid_argument for frameskip < 1, goal_steps < 0 or step_budget < 1.
int auto_horizon(int goal_steps, int frameskip, int step_budget);

/// The text a report records for the auto rule with these `frameskip` and `step_budget`.
std::string auto_horizon_rule(int frameskip, int step_budget);

}  // namespace stamo
