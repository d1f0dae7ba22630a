// `stamo build-transitions`: encode a dataset's training episodes with a bundle's encoder and store
// the data's transition graph (every frame a node, every recorded step an edge, links between nodes
// closer than one typical step) as the bundle's "transitions" part. With planner.search_seed "graph"
// the planner's CEM search starts from the head's actions along the graph's shortest path.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/transition_graph.h"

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
    try {
      a->options.validate();
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    Manifest m;
    std::unique_ptr<Encoder> enc;
    try {
      m = read_manifest(a->model);
      enc = load_encoder(a->model, m);
    } catch (const std::exception& e) {
      throw UsageError(std::string("cannot load model: ") + e.what());
    }
    std::unique_ptr<data::Dataset> ds;
    try {
      ds = std::make_unique<data::Dataset>(a->data);
    } catch (const std::exception& e) {
      throw UsageError(e.what());
    }
    if (!m.env.empty() && !ds->meta().env.empty() && m.env != ds->meta().env)
      throw UsageError("dataset " + a->data + " is from '" + ds->meta().env + "', the model " + a->model +
                       " from '" + m.env + "'");
    const auto& train = ds->train_indices();
    std::vector<std::vector<LatentState>> episodes;
    ProgressBar bar("encode", static_cast<long>(train.size()));
    for (size_t i = 0; i < train.size(); ++i) {
      episodes.push_back(enc->encode_batch(ds->episode(train[i]).images));
      bar.update(static_cast<long>(i + 1));
    }
    bar.finish();
    TransitionGraph graph;
    try {
      graph = TransitionGraph::build(episodes, a->options);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    BundleUpdate up(a->model);
    const StagedFile file = up.stage(kTransitionsFile, [&](const std::filesystem::path& p) { graph.save(p); });
    const nlohmann::json extra = {{"nodes", graph.nodes()},
                                  {"edges", graph.edges()},
                                  {"transition_edges", graph.transition_edges()},
                                  {"stride", a->options.stride},
                                  {"link_scale", a->options.link_scale},
                                  {"max_links", a->options.max_links},
                                  {"step_length", graph.step_length()},
                                  {"link_radius", graph.link_radius()},
                                  {"episodes", episodes.size()},
                                  {"data", a->data}};
    up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
      if (cur.encoder.id != m.encoder.id)
        throw std::runtime_error("the encoder of bundle '" + a->model + "' changed while building (" +
                                 m.encoder.id + " -> " + cur.encoder.id + "); nothing written");
      add_part(a->model, cur, kTransitionsPart, file.name, extra.dump());
    });
    if (g.json) {
      std::printf("%s\n", extra.dump(2).c_str());
    } else {
      std::printf("transitions %s/%s: %d nodes of %zu episodes, %ld transitions, %ld link edges (radius %.4g = %.2f x step %.4g)\n",
                  a->model.c_str(), file.name.c_str(), graph.nodes(), episodes.size(), graph.transition_edges(),
                  graph.edges() - graph.transition_edges(), graph.link_radius(), a->options.link_scale,
                  graph.step_length());
    }
  });
}

}  // namespace stamo::cli
