#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <string>

#include "stamo/path/transition_graph.h"

namespace stamo {

/// What build_bundle_transitions stored.
struct TransitionBuildReport {
  std::string file;          ///< file name of the "transitions" part inside the bundle
  int nodes = 0;
  long edges = 0, transition_edges = 0;
  std::size_t episodes = 0;  ///< training episodes encoded
  double step_length = 0, link_radius = 0;
  std::string extra;         ///< the part's manifest entry (JSON object text)
};

/// Encodes the training episodes of the dataset `data` with the encoder of the bundle in `bundle`,
/// builds the data's transition graph (TransitionGraph::build) and commits it as the bundle's
/// "transitions" part (replacing one it has) in one BundleUpdate. Throws std::invalid_argument for
/// bad options, an unreadable bundle or dataset, or a dataset of another environment;
/// std::runtime_error on I/O or an encoder that changed meanwhile. `progress(done, total)` after each
/// episode encoded. Deterministic: the same bundle and dataset give the same file.
TransitionBuildReport build_bundle_transitions(const std::filesystem::path& bundle, const std::filesystem::path& data,
                                               const TransitionGraphOptions& options,
                                               const std::function<void(int, int)>& progress = {});

}  // namespace stamo
