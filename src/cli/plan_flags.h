// The planning flags `stamo plan` and `stamo eval` share.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "stamo/models/plan.h"

namespace stamo::cli {

/// What the shared planning flags hold, as given on the command line ("" for a flag not given
/// whose default is the bundle's).
struct PlanFlags {
  std::string head;                                     ///< --head: linear, mlp, or "" (the bundle's)
  std::string path{to_string(kDefaultPathPlanner)};     ///< --path: a path planner's name
  std::string search;                                   ///< --search: none, cem, or "" (the bundle's)
  std::string search_seed;                              ///< --search-seed: line, graph, or "" (the bundle's)
  bool no_refine = false;                               ///< --no-refine
};

/// Adds --no-refine, --head, --path, --search and --search-seed to `cmd`, each checked against
/// its allowed names (CLI11 refuses any other value with exit 2).
void add_plan_flags(CLI::App* cmd, PlanFlags& flags);

/// Sets refine, head, path_planner, search and search_seed of `options` from `flags` (names the
/// flags' checks allowed; the others keep their values).
void apply_plan_flags(const PlanFlags& flags, PlanOptions& options);

}  // namespace stamo::cli
