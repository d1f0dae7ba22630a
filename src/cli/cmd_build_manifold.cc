// `stamo build-manifold`: encode a dataset's frames with a bundle's encoder and store the
// data manifold (a subsample of the latents, the validity radius from their leave-one-out
// k-NN distances, the typical latent motion of one action chunk) as the bundle's
// "latents" part, used by the latent path planner (OMPL detours) and for K.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/path/manifold_build.h"
#include "stamo/planner/planner.h"

namespace stamo::cli {

namespace {

struct ManifoldArgs {
  std::string model, data;
  ManifoldBuildOptions options;
  bool force = false;
};

}  // namespace

void add_build_manifold_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<ManifoldArgs>();
  CLI::App* c = app.add_subcommand(
      "build-manifold", "Store the data manifold (dataset latents, validity radius, motion length) in a bundle");
  c->add_option("--model", a->model, "Model bundle directory (its encoder is used)")->required();
  c->add_option("--data", a->data, "HDF5 dataset (train episodes are used)")->required();
  c->add_option("--max-points", a->options.manifold.max_points, "Latents kept")->check(CLI::PositiveNumber);
  c->add_option("--k", a->options.manifold.k, "k of the k-NN distance")->check(CLI::PositiveNumber);
  c->add_option("--quantile", a->options.manifold.quantile, "Radius = this quantile of leave-one-out k-NN distances")
      ->check(CLI::Range(0.01, 1.0));
  c->add_option("--scale", a->options.manifold.radius_scale, "Radius multiplier")->check(CLI::PositiveNumber);
  c->add_option("--seed", a->options.seed, "Subsampling seed");
  c->add_flag("--force", a->force, "Replace the bundle's manifold if it has one");
  c->add_flag("--json", g.json, "Print the result as JSON");
  c->callback([a, &g] {
    require_file(a->data, "dataset");
    check_new_part(a->model, kLatentsPart, a->force);
    LazyProgress bar("encode");
    const ManifoldBuildReport r = build_bundle_manifold(a->model, a->data, a->options, bar.callback());
    bar.finish();
    if (g.json) {
      std::printf("%s\n", nlohmann::json::parse(r.extra).dump(2).c_str());
    } else {
      std::printf("manifold    %s/%s: %d of %zu latents, k %d, radius %.5g (q%.2f x %.2f), motion length %.5g per %d steps\n",
                  a->model.c_str(), r.file.c_str(), r.points, r.frames, r.k, r.radius, a->options.manifold.quantile,
                  r.scale, r.motion_length, r.chunk);
    }
  });
}

}  // namespace stamo::cli
