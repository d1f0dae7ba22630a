#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <stdexcept>
#include <string>

namespace stamo {
struct BundleTarget;
}  // namespace stamo

namespace stamo::cli {

/// Options every subcommand sees.
struct GlobalOptions {
  int verbosity = 0;   ///< -v count
  bool json = false;   ///< --json where a command reports results
  std::string command_line;  ///< the program's arguments joined by spaces (reports record it)
};

/// Bad usage or bad input: exit code 2 with a one-line message.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The command ran but did not achieve its job (e.g. no plan found): exit code 1 with a one-line
/// message, not reported as an internal error.
struct CommandFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The environment, camera and action space of the built-in environment `env` (for init_bundle;
/// throws std::invalid_argument naming the known environments). In cmd_init_bundle.cc.
BundleTarget bundle_target_of_env(const std::string& env);

/// Each subcommand file defines one `add_<name>_command(app, globals)` that
/// registers its CLI11 subcommand and callback. Callbacks throw UsageError or
/// std::invalid_argument for bad input (exit 2), anything else for internal
/// failure (exit 1).
void add_collect_command(CLI::App& app, GlobalOptions& g);
void add_dataset_command(CLI::App& app, GlobalOptions& g);
void add_bench_command(CLI::App& app, GlobalOptions& g);
// Added by later parts (keep one line each; main.cc calls them in this order):
void add_encode_command(CLI::App& app, GlobalOptions& g);
void add_bundle_command(CLI::App& app, GlobalOptions& g);
void add_train_encoder_command(CLI::App& app, GlobalOptions& g);
void add_reconstruct_command(CLI::App& app, GlobalOptions& g);
void add_interpolate_command(CLI::App& app, GlobalOptions& g);
void add_encoder_report_command(CLI::App& app, GlobalOptions& g);
void add_train_head_command(CLI::App& app, GlobalOptions& g);
void add_probe_command(CLI::App& app, GlobalOptions& g);
void add_serve_command(CLI::App& app, GlobalOptions& g);
void add_request_command(CLI::App& app, GlobalOptions& g);
void add_status_command(CLI::App& app, GlobalOptions& g);
void add_train_predictor_command(CLI::App& app, GlobalOptions& g);
void add_compare_command(CLI::App& app, GlobalOptions& g);
void add_plan_command(CLI::App& app, GlobalOptions& g);
void add_eval_command(CLI::App& app, GlobalOptions& g);
void add_build_manifold_command(CLI::App& app, GlobalOptions& g);
void add_build_transitions_command(CLI::App& app, GlobalOptions& g);
void add_init_bundle_command(CLI::App& app, GlobalOptions& g);
void add_render_command(CLI::App& app, GlobalOptions& g);
void add_report_command(CLI::App& app, GlobalOptions& g);
// STAMO_CLI_COMMANDS

}  // namespace stamo::cli
