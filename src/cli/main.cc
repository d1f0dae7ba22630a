// The `stamo` program: one binary, subcommands registered by src/cli/cmd_*.cc.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "commands.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/service/dds.h"

int main(int argc, char** argv) {
  using namespace stamo::cli;
  stamo::configure_tensor_allocator();  // before any tensor is allocated
  CLI::App app{"stamo: goal-conditioned planning over a compact latent state (StaMo)"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Help for every subcommand");
  GlobalOptions g;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = i == 0 ? std::string("stamo") : std::string(argv[i]);
    g.command_line += (i ? " " : "") + (arg.find_first_of(" \t\"'") == std::string::npos ? arg : "'" + arg + "'");
  }
  app.add_flag("-v,--verbose", g.verbosity, "More logging (repeat for more)");
  app.add_flag("--json", g.json, "Machine-readable output where a command reports results");
  app.fallthrough();

  add_collect_command(app, g);
  add_dataset_command(app, g);
  add_bench_command(app, g);
  add_encode_command(app, g);
  add_bundle_command(app, g);
  add_train_encoder_command(app, g);
  add_reconstruct_command(app, g);
  add_interpolate_command(app, g);
  add_encoder_report_command(app, g);
  add_train_head_command(app, g);
  add_probe_command(app, g);
  add_serve_command(app, g);
  add_request_command(app, g);
  add_status_command(app, g);
  add_train_predictor_command(app, g);
  add_compare_command(app, g);
  add_plan_command(app, g);
  add_eval_command(app, g);
  add_build_manifold_command(app, g);
  add_build_transitions_command(app, g);
  add_init_bundle_command(app, g);
  add_render_command(app, g);
  add_report_command(app, g);
  // STAMO_CLI_REGISTER

  app.parse_complete_callback([&] {
    spdlog::set_level(g.verbosity >= 2 ? spdlog::level::trace
                      : g.verbosity == 1 ? spdlog::level::debug
                                         : spdlog::level::info);
    spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    stamo::service::dds::set_log_verbosity(g.verbosity);  // Cyclone's warnings only with -v
  });
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --help-all
    std::fprintf(stderr, "stamo: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "stamo: error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "stamo: error: %s\n", e.what());
    return 2;
  } catch (const CommandFailed& e) {
    std::fprintf(stderr, "stamo: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stamo: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
