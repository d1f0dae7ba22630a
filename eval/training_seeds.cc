#include "stamo/eval/training_seeds.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"

namespace stamo {
namespace {

constexpr uint64_t kSeedMultiplier = 1000003ull;

}  // namespace

nlohmann::json training_data_record(const TrainingSeeds& s) {
  return {{"seed", s.seed}, {"episodes", s.episodes}, {"file", s.source}};
}

nlohmann::json training_json(const std::vector<TrainingSeeds>& seeds) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& s : seeds) j.push_back(training_data_record(s));
  return j;
}

std::optional<TrainingSeeds> dataset_training_seeds(const std::filesystem::path& path) {
  const data::Dataset ds(path);
  const auto& meta = ds.meta();
  const nlohmann::json extra = nlohmann::json::parse(meta.extra_json.empty() ? "{}" : meta.extra_json, nullptr, false);
  if (!extra.is_object() || !extra.contains("episode_seed_rule")) return std::nullopt;  // not from stamo collect
  return TrainingSeeds{meta.seed, ds.num_episodes(), path.string()};
}

std::vector<TrainingSeeds> bundle_training_seeds(const Manifest& m, const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::vector<TrainingSeeds> out;
  const nlohmann::json extra = nlohmann::json::parse(m.extra, nullptr, false);
  if (extra.is_object() && extra.contains("training_data") && extra["training_data"].is_object()) {
    const auto& t = extra["training_data"];
    try {
      out.push_back({t.at("seed").get<uint64_t>(), t.at("episodes").get<int>(), "bundle manifest"});
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error("bundle " + dir.string() + ": manifest training_data is malformed: " + e.what());
    }
    return out;
  }
  std::set<std::string> seen;
  for (const auto& [name, part] : m.parts) {
    const nlohmann::json p = nlohmann::json::parse(part.extra.empty() ? "{}" : part.extra, nullptr, false);
    if (!p.is_object() || !p.contains("data") || !p["data"].is_string()) continue;
    const fs::path named = p["data"].get<std::string>();
    if (named.empty()) continue;
    const fs::path root = dir / ".." / "..";  // a bundle in models/<env> of a checkout with data/
    for (const fs::path& c : {named, dir / named, fs::path("data") / named.filename(), root / named,
                              root / "data" / named.filename()}) {
      std::error_code ec;
      if (!fs::is_regular_file(c, ec)) continue;
      const std::string key = fs::weakly_canonical(c, ec).string();
      if (!seen.insert(key).second) break;
      try {
        if (auto s = dataset_training_seeds(c)) out.push_back(*s);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "stamo: warning: training data %s of bundle %s unreadable, its seeds are not checked: %s\n",
                     c.string().c_str(), dir.string().c_str(), e.what());
      }
      break;
    }
  }
  return out;
}

long long overlapping_episodes(const TrainingSeeds& data, uint64_t seed, int first, int episodes) {
  if (data.episodes <= 0 || episodes <= 0 || first < 0) return 0;
  // Seeds in uint64 arithmetic, as collect and eval compute them: offset k of the run starts from
  // d + k past the data's first seed (mod 2^64); it is a training start when that is < data.episodes.
  const uint64_t n = static_cast<uint64_t>(episodes), m = static_cast<uint64_t>(data.episodes);
  const uint64_t d = seed * kSeedMultiplier + static_cast<uint64_t>(first) - data.seed * kSeedMultiplier;
  if (d < m) return static_cast<long long>(std::min(n, m - d));
  const uint64_t e = uint64_t{0} - d;  // the run reaches the data's first seed at offset e
  if (e < n) return static_cast<long long>(std::min(n - e, m));
  return 0;
}

long long check_training_seeds(const std::vector<TrainingSeeds>& data, uint64_t seed, int first, int episodes,
                               bool allow) {
  long long total = 0;
  for (const auto& d : data) {
    const long long n = overlapping_episodes(d, seed, first, episodes);
    if (n == 0) continue;
    total += n;
    const std::string what = "episode seed " + std::to_string(seed) + " overlaps the training data's seed " +
                             std::to_string(d.seed) + " (" + d.source + ", " + std::to_string(d.episodes) +
                             " episodes): " + std::to_string(n) + " of the " + std::to_string(episodes) +
                             " episodes start from training episodes";
    if (!allow) throw std::invalid_argument(what + "; pick another --seed or pass --allow-training-seeds");
    // stderr, never stdout: --json reports go there.
    std::fprintf(stderr, "stamo: WARNING: --allow-training-seeds: %s; these results are NOT held-out\n", what.c_str());
  }
  return total;
}

}  // namespace stamo
