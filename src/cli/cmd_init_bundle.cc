// `stamo init-bundle`: writes the manifest.json of a bundle folder that holds an encoder:
// the built-in one (encoder.pt from `stamo train-encoder`) or one exported from PyTorch
// (TorchScript + its JSON sidecar, docs/bring-your-own-encoder.md), taking the action space
// and camera from the built-in environment. Later parts (heads, manifold, predictor) add
// themselves to that manifest.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>

#include "cli_util.h"
#include "commands.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {

namespace {
struct InitArgs {
  std::string model, env, data, kind{to_string(BundleEncoderKind::kAuto)};
  BundleInitOptions options;
};
}  // namespace

/// The environment, camera and action space of the built-in environment `env` (throws
/// std::invalid_argument naming the known environments).
BundleTarget bundle_target_of_env(const std::string& env_name) {
  auto env = sim::make_environment(env_name);
  const sim::ActionSpec spec = env->action_spec();
  BundleTarget t;
  t.env = env_name;
  t.camera = "top";
  t.action.dim = spec.dim;
  for (int i = 0; i < spec.dim; ++i) {
    t.action.low.push_back(spec.low[i]);
    t.action.high.push_back(spec.high[i]);
    t.action.meaning += (i ? ", " : "") + spec.meaning[i];
  }
  return t;
}

void add_init_bundle_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<InitArgs>();
  CLI::App* c = app.add_subcommand(
      "init-bundle",
      "Write manifest.json for a folder holding an encoder: the built-in encoder.pt, or a TorchScript export "
      "with its JSON sidecar (docs/bring-your-own-encoder.md)");
  c->add_option("--model", a->model, "Bundle directory holding encoder.pt")->required();
  auto* env_opt = c->add_option("--env", a->env, "Built-in environment the bundle is for (its action space and camera)");
  auto* data_opt = c->add_option("--data", a->data,
                                 "Or: an HDF5 dataset (robomimic/LIBERO layout) whose actions, bounds and camera the "
                                 "bundle is for (bounds: the file's action_low/high, else the actions' min/max)");
  env_opt->excludes(data_opt);
  data_opt->excludes(env_opt);
  c->add_option("--encoder", a->options.encoder,
                 "Encoder file name inside the bundle directory (default encoder.pt): the built-in encoder, or "
                 "a TorchScript export with its sidecar")
      ->capture_default_str();
  c->add_option("--sidecar", a->options.sidecar,
                "TorchScript sidecar file name inside the bundle directory (default: <encoder>.json)");
  c->add_option("--kind", a->kind,
                "Encoder kind: auto (torchscript when the sidecar exists, else stamo-builtin), torchscript, "
                "stamo-builtin")
      ->check(CLI::IsMember({"auto", "torchscript", "stamo-builtin"}))
      ->capture_default_str();
  c->add_option("--chunk", a->options.chunk, "k: actions per latent motion (action chunk length)")
      ->check(CLI::Range(1, 64));
  c->add_flag("--force", a->options.force,
              "Replace an existing manifest.json (drops its parts and deletes the files they listed)");
  c->callback([a, &g] {
    if (a->env.empty() == a->data.empty()) throw UsageError("give --env NAME (a built-in environment) or --data FILE");
    a->options.kind = parse_bundle_encoder_kind(a->kind);  // the flag's check allows only names that parse
    const BundleTarget target = a->env.empty() ? bundle_target_of_dataset(a->data) : bundle_target_of_env(a->env);
    const BundleInitResult r = init_bundle(a->model, target, a->options);
    const Manifest& m = r.manifest;
    for (const auto& f : r.removed) spdlog::info("init-bundle: removed {} (listed by the old manifest)", f);
    if (g.json) {
      std::printf("%s\n", m.to_json().c_str());
    } else {
      std::printf("wrote %s: env %s, encoder %s %dx%d on %dx%d images (hash %s), %d-D actions, chunk %d\n",
                  (std::filesystem::path(a->model) / kManifestFileName).string().c_str(), m.env.c_str(),
                  m.encoder.kind.c_str(), m.encoder.tokens, m.encoder.dim, m.image.width, m.image.height,
                  m.encoder.hash.c_str(), m.action.dim, m.chunk);
    }
  });
}

}  // namespace stamo::cli
