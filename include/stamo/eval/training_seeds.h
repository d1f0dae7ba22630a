#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace stamo {

struct Manifest;

/// The environment seeds a dataset was collected from: `stamo collect --seed S`
/// starts episode i (0 <= i < episodes) from seed S x 1000003 + i, the rule
/// `stamo eval` and `stamo compare` use for their episodes.
struct TrainingSeeds {
  uint64_t seed = 0;   ///< the collection's --seed
  int episodes = 0;    ///< episodes collected
  std::string source;  ///< where this was read: the dataset file, or "bundle manifest"
};

/// The manifest record of a bundle's training data ({"seed", "episodes", "file"}),
/// for bundle writers to store as the manifest's top-level "training_data".
nlohmann::json training_data_record(const TrainingSeeds& seeds);

/// The records of `seeds` as a JSON array (training_data_record each), for report headers.
nlohmann::json training_json(const std::vector<TrainingSeeds>& seeds);

/// The collection seeds of the dataset file at `path` (its /data attributes), or
/// nullopt when it was not collected by `stamo collect` (no episode seed rule).
/// Throws std::runtime_error naming the file when it cannot be read.
std::optional<TrainingSeeds> dataset_training_seeds(const std::filesystem::path& path);

/// The training data of the bundle in `bundle_dir`: the manifest's
/// "training_data" record if present, else every dataset the manifest's parts
/// name ("data") that exists (as named, relative to the bundle, under data/, or relative to
/// the bundle's grandparent, as models/<env> in a checkout with data/),
/// once each. Empty when nothing is known.
std::vector<TrainingSeeds> bundle_training_seeds(const Manifest& manifest, const std::filesystem::path& bundle_dir);

/// Episodes of `stamo eval --seed seed --first-episode first --episodes episodes`
/// that start from a seed `data` collected from (the overlap of the two seed ranges).
long long overlapping_episodes(const TrainingSeeds& data, uint64_t seed, int first, int episodes);

/// Throws std::invalid_argument (one line naming both seeds and the overlapping
/// episode count, and --allow-training-seeds) when episodes first .. first +
/// episodes - 1 of `seed` overlap any of `data`; with `allow`, writes a loud
/// warning to stderr instead. Returns the overlapping count.
long long check_training_seeds(const std::vector<TrainingSeeds>& data, uint64_t seed, int first, int episodes,
                               bool allow);

}  // namespace stamo
