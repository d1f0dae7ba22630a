#include "stamo/planner/transition_build.h"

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
  const auto& train = in.dataset->train_indices();
  std::vector<std::vector<LatentState>> episodes;
  for (size_t i = 0; i < train.size(); ++i) {
    episodes.push_back(in.encoder->encode_batch(in.dataset->episode(train[i]).images));
    if (progress) progress(static_cast<int>(i + 1), static_cast<int>(train.size()));
  }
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
  up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
    if (cur.encoder.id != m.encoder.id)
      throw std::runtime_error("the encoder of bundle '" + dir.string() + "' changed while building (" +
                               m.encoder.id + " -> " + cur.encoder.id + "); nothing written");
    add_part(dir, cur, kTransitionsPart, file.name, extra.dump());
  });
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
