#include "stamo/path/manifold_build.h"

#include "bundle_part.h"

#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>
#include <vector>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/planner.h"

namespace stamo {

void ManifoldBuildOptions::validate() const {
  if (manifold.max_points < 1)
    throw std::invalid_argument("--max-points must be >= 1, got " + std::to_string(manifold.max_points));
  if (manifold.k < 1) throw std::invalid_argument("--k must be >= 1, got " + std::to_string(manifold.k));
  if (!(manifold.quantile >= 0.01 && manifold.quantile <= 1.0))
    throw std::invalid_argument("--quantile must be in [0.01, 1], got " + std::to_string(manifold.quantile));
  if (!(manifold.radius_scale > 0))
    throw std::invalid_argument("--scale must be > 0, got " + std::to_string(manifold.radius_scale));
}

ManifoldBuildReport build_bundle_manifold(const std::filesystem::path& dir, const std::filesystem::path& data,
                                          const ManifoldBuildOptions& o, const std::function<void(int, int)>& progress) {
  o.validate();
  const TrainingInputs in = open_training_inputs(dir, data);
  const Manifest& m = in.manifest;
  const std::vector<std::vector<LatentState>> episodes = encode_training_episodes(in, progress);
  std::vector<LatentState> all;
  for (const auto& ep : episodes) all.insert(all.end(), ep.begin(), ep.end());
  const double motion = median_motion_length(episodes, m.chunk);
  std::mt19937_64 rng(o.seed);
  const LatentManifold man = LatentManifold::build(all, o.manifold, rng, m.chunk, motion);
  BundleUpdate up(dir);
  const StagedFile file = up.stage(kManifoldFile, [&](const std::filesystem::path& p) { man.save(p); });
  const nlohmann::json extra = {{"points", man.size()},       {"k", man.k()},
                                {"radius", man.radius()},     {"quantile", man.quantile()},
                                {"scale", o.manifold.radius_scale}, {"motion_length", motion},
                                {"chunk", m.chunk},           {"data", data.string()},
                                {"frames", all.size()}};
  commit_encoder_part(up, dir, m, kLatentsPart, file, extra.dump());
  ManifoldBuildReport r;
  r.file = file.name;
  r.points = man.size();
  r.frames = all.size();
  r.k = man.k();
  r.radius = man.radius();
  r.quantile = man.quantile();
  r.scale = o.manifold.radius_scale;
  r.motion_length = motion;
  r.chunk = m.chunk;
  r.extra = extra.dump();
  return r;
}

}  // namespace stamo
