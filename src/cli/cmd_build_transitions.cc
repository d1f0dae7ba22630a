// `stamo build-transitions`: store the data's transition graph (every training frame a node, every
// recorded step an edge, links between nodes closer than one typical step) as the bundle's
// "transitions" part. With planner.search_seed "graph" the planner's CEM search starts from the
// head's actions along the graph's shortest path.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/path/transition_build.h"

namespace stamo::cli {

namespace {

struct TransitionArgs {
  std::string model, data;
  TransitionGraphOptions options;
  bool force = false;
};

}  // namespace

void add_build_transitions_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<TransitionArgs>();
  CLI::App* c = app.add_subcommand(
      "build-transitions",
      "Store the data's transition graph (frames as nodes, recorded steps and near-duplicate links as edges) in a bundle");
  c->add_option("--model", a->model, "Model bundle directory (its encoder is used)")->required();
  c->add_option("--data", a->data, "HDF5 dataset (train episodes are used)")->required();
  c->add_option("--stride", a->options.stride, "Every stride-th frame of an episode is a node")
      ->check(CLI::PositiveNumber);
  c->add_option("--link-scale", a->options.link_scale,
                "Links join nodes closer than this x the median step length (0: no links)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--max-links", a->options.max_links, "Links kept per node (its nearest)")->check(CLI::Range(0, 128));
  c->add_flag("--force", a->force, "Replace the bundle's transition graph if it has one");
  c->add_flag("--json", g.json, "Print the result as JSON");
  c->callback([a, &g] {
    require_file(a->data, "dataset");
    check_new_part(a->model, kTransitionsPart, a->force);
    LazyProgress bar("encode");
    TransitionBuildReport r;
    try {
      r = build_bundle_transitions(a->model, a->data, a->options, bar.callback());
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    bar.finish();
    if (g.json) {
      std::printf("%s\n", nlohmann::json::parse(r.extra).dump(2).c_str());
    } else {
      std::printf("transitions %s/%s: %d nodes of %zu episodes, %ld transitions, %ld link edges (radius %.4g = %.2f x step %.4g)\n",
                  a->model.c_str(), r.file.c_str(), r.nodes, r.episodes, r.transition_edges,
                  r.edges - r.transition_edges, r.link_radius, a->options.link_scale, r.step_length);
    }
  });
}

}  // namespace stamo::cli
