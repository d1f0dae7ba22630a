#include "stamo/path/transition_build.h"

#include "bundle_part.h"

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"

namespace stamo {

TransitionBuildReport build_bundle_transitions(const std::filesystem::path& dir, const std::filesystem::path& data,
                                               const TransitionGraphOptions& o,
                                               const std::function<void(int, int)>& progress) {
  o.validate();
  const TrainingInputs in = open_training_inputs(dir, data);
  const Manifest& m = in.manifest;
  const std::vector<std::vector<LatentState>> episodes = encode_training_episodes(in, progress);
  const TransitionGraph graph = TransitionGraph::build(episodes, o);
  BundleUpdate up(dir);
  const StagedFile file = up.stage(kTransitionsFile, [&](const std::filesystem::path& p) { graph.save(p); });
  const nlohmann::json extra = {{"nodes", graph.nodes()},
                                {"edges", graph.edges()},
                                {"transition_edges", graph.transition_edges()},
                                {"stride", o.stride},
                                {"link_scale", o.link_scale},
                                {"max_links", o.max_links},
                                {"step_length", graph.step_length()},
                                {"link_radius", graph.link_radius()},
                                {"episodes", episodes.size()},
                                {"data", data.string()}};
  commit_encoder_part(up, dir, m, kTransitionsPart, file, extra.dump());
  TransitionBuildReport r;
  r.file = file.name;
  r.nodes = graph.nodes();
  r.edges = graph.edges();
  r.transition_edges = graph.transition_edges();
  r.episodes = episodes.size();
  r.step_length = graph.step_length();
  r.link_radius = graph.link_radius();
  r.extra = extra.dump();
  return r;
}

}  // namespace stamo
