// `stamo build-manifold`: encode a dataset's frames with a bundle's encoder and store the
// data manifold (a subsample of the latents, the validity radius from their leave-one-out
// k-NN distances, the typical latent motion of one action chunk) as the bundle's
// "latents" part, used by the latent path planner (OMPL detours) and for K.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/manifold.h"
#include "stamo/planner/planner.h"

namespace stamo::cli {

namespace {

struct ManifoldArgs {
  std::string model, data;
  int max_points = 4000;
  int k = 5;
  double quantile = 0.95;
  double scale = 1.5;
  uint64_t seed = 1;
  bool force = false;
};

}  // namespace

void add_build_manifold_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<ManifoldArgs>();
  CLI::App* c = app.add_subcommand(
      "build-manifold", "Store the data manifold (dataset latents, validity radius, motion length) in a bundle");
  c->add_option("--model", a->model, "Model bundle directory (its encoder is used)")->required();
  c->add_option("--data", a->data, "HDF5 dataset (train episodes are used)")->required();
  c->add_option("--max-points", a->max_points, "Latents kept")->check(CLI::PositiveNumber);
  c->add_option("--k", a->k, "k of the k-NN distance")->check(CLI::PositiveNumber);
  c->add_option("--quantile", a->quantile, "Radius = this quantile of leave-one-out k-NN distances")
      ->check(CLI::Range(0.01, 1.0));
  c->add_option("--scale", a->scale, "Radius multiplier")->check(CLI::PositiveNumber);
  c->add_option("--seed", a->seed, "Subsampling seed");
  c->add_flag("--force", a->force, "Replace the bundle's manifold if it has one");
  c->add_flag("--json", g.json, "Print the result as JSON");
  c->callback([a, &g] {
    require_file(a->data, "dataset");
    check_new_part(a->model, kLatentsPart, a->force);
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
    std::vector<LatentState> all;
    ProgressBar bar("encode", static_cast<long>(train.size()));
    for (size_t i = 0; i < train.size(); ++i) {
      const data::Episode ep = ds->episode(train[i]);
      episodes.push_back(enc->encode_batch(ep.images));
      all.insert(all.end(), episodes.back().begin(), episodes.back().end());
      bar.update(static_cast<long>(i + 1));
    }
    bar.finish();
    const double motion = median_motion_length(episodes, m.chunk);
    ManifoldOptions o;
    o.max_points = a->max_points;
    o.k = a->k;
    o.quantile = a->quantile;
    o.radius_scale = a->scale;
    std::mt19937_64 rng(a->seed);
    const LatentManifold man = LatentManifold::build(all, o, rng, m.chunk, motion);
    BundleUpdate up(a->model);
    const StagedFile file = up.stage(kManifoldFile, [&](const std::filesystem::path& p) { man.save(p); });
    const nlohmann::json extra = {{"points", man.size()},     {"k", man.k()},
                                  {"radius", man.radius()},   {"quantile", man.quantile()},
                                  {"scale", a->scale},        {"motion_length", motion},
                                  {"chunk", m.chunk},         {"data", a->data},
                                  {"frames", all.size()}};
    up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
      if (cur.encoder.id != m.encoder.id)
        throw std::runtime_error("the encoder of bundle '" + a->model + "' changed while building (" +
                                 m.encoder.id + " -> " + cur.encoder.id + "); nothing written");
      add_part(a->model, cur, kLatentsPart, file.name, extra.dump());
    });
    if (g.json) {
      std::printf("%s\n", extra.dump(2).c_str());
    } else {
      std::printf("manifold    %s/%s: %d of %zu latents, k %d, radius %.5g (q%.2f x %.2f), motion length %.5g per %d steps\n",
                  a->model.c_str(), file.name.c_str(), man.size(), all.size(), man.k(), man.radius(), a->quantile,
                  a->scale, motion, m.chunk);
    }
  });
}

}  // namespace stamo::cli
