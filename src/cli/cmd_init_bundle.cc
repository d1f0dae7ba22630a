// `stamo init-bundle`: writes the manifest.json of a bundle folder that holds an encoder:
// the built-in one (encoder.pt from `stamo train-encoder`) or one exported from PyTorch
// (TorchScript + its JSON sidecar, docs/bring-your-own-encoder.md), taking the action space
// and camera from the built-in environment. Later parts (heads, manifold, predictor) add
// themselves to that manifest.
#include <spdlog/spdlog.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli_util.h"
#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {

namespace {
struct InitArgs {
  std::string model, env, data, encoder = kStamoEncoderFile, sidecar, kind = "auto";
  int chunk = 4;
  bool force = false;
};
/// The double whose shortest decimal form is the float's (0.008f -> 0.008, not 0.00800000037997961).
double as_decimal(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf - 1, v);
  *r.ptr = '\0';
  return std::strtod(buf, nullptr) + 0.0;  // + 0.0: -0 becomes 0
}
}  // namespace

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
  c->add_option("--encoder", a->encoder,
                 "Encoder file name inside the bundle directory (default encoder.pt): the built-in encoder, or "
                 "a TorchScript export with its sidecar")
      ->capture_default_str();
  c->add_option("--sidecar", a->sidecar,
                "TorchScript sidecar file name inside the bundle directory (default: <encoder>.json)");
  c->add_option("--kind", a->kind,
                "Encoder kind: auto (torchscript when the sidecar exists, else stamo-builtin), torchscript, "
                "stamo-builtin")
      ->check(CLI::IsMember({"auto", "torchscript", "stamo-builtin"}))
      ->capture_default_str();
  c->add_option("--chunk", a->chunk, "k: actions per latent motion (action chunk length)")
      ->check(CLI::Range(1, 64));
  c->add_flag("--force", a->force,
              "Replace an existing manifest.json (drops its parts and deletes the files they listed)");
  c->callback([a, &g] {
    namespace fs = std::filesystem;
    const fs::path dir(a->model);
    for (const std::string* name : {&a->encoder, &a->sidecar}) {
      if (!name->empty() && fs::path(*name).filename() != fs::path(*name))
        throw UsageError("--encoder/--sidecar take a file name inside the bundle directory '" + dir.string() +
                         "', got '" + *name + "' (copy the file into the directory first)");
    }
    require_file(dir / a->encoder, "encoder");
    const std::string sidecar = a->sidecar.empty() ? a->encoder + ".json" : a->sidecar;
    const bool torchscript =
        a->kind == "torchscript" || (a->kind == "auto" && fs::exists(dir / sidecar));
    if (torchscript) require_file(dir / sidecar, "TorchScript sidecar");
    if (fs::exists(dir / kManifestFileName) && !a->force)
      throw UsageError("'" + (dir / kManifestFileName).string() +
                       "' exists already (use --force to overwrite it)");
    if (a->env.empty() == a->data.empty()) throw UsageError("give --env NAME (a built-in environment) or --data FILE");
    std::unique_ptr<Encoder> enc;
    try {
      if (torchscript)
        enc = load_torchscript_encoder(dir / a->encoder, dir / sidecar);
      else
        enc = load_stamo_encoder(dir / a->encoder);
    } catch (const std::exception& e) {
      throw UsageError(std::string("cannot load encoder: ") + e.what() +
                       (torchscript ? "" : " (a TorchScript export needs its sidecar: --sidecar, or <encoder>.json)"));
    }
    Manifest m;
    set_encoder(dir, m, enc->info(), a->encoder, torchscript ? sidecar : "");
    if (!a->env.empty()) {
      auto env = sim::make_environment(a->env);  // throws invalid_argument naming known envs
      const sim::ActionSpec spec = env->action_spec();
      m.env = a->env;
      m.image.camera = "top";
      m.action.dim = spec.dim;
      for (int i = 0; i < spec.dim; ++i) {
        m.action.low.push_back(spec.low[i]);
        m.action.high.push_back(spec.high[i]);
        m.action.meaning += (i ? ", " : "") + spec.meaning[i];
      }
    } else {
      // The action space of a dataset (e.g. a LIBERO file): dimension from its actions, bounds
      // from its metadata when complete, else the actions' range; names from action_meaning.
      data::DatasetSummary sum;
      data::DatasetMeta meta;
      try {
        const data::Dataset ds(a->data);
        sum = ds.summary();
        meta = ds.meta();
      } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
      }
      const int dim = static_cast<int>(sum.action_mean.size());
      const bool bounds = meta.action_low.size() == dim && meta.action_high.size() == dim;
      m.env = meta.env;
      m.image.camera = meta.camera;
      m.action.dim = dim;
      for (int i = 0; i < dim; ++i) {
        m.action.low.push_back(as_decimal(bounds ? meta.action_low(i) : sum.action_min(i)));
        m.action.high.push_back(as_decimal(bounds ? meta.action_high(i) : sum.action_max(i)));
        m.action.meaning += (i ? ", " : "") + (static_cast<size_t>(dim) == meta.action_meaning.size()
                                                   ? meta.action_meaning[static_cast<size_t>(i)]
                                                   : "a" + std::to_string(i));
      }
    }
    m.chunk = a->chunk;
    std::vector<std::string> removed;
    if (fs::exists(dir / kManifestFileName)) {
      // --force on a bundle: one all-or-nothing change; the files of the dropped parts are deleted after it.
      BundleUpdate up(dir);
      removed = up.commit([&](Manifest& cur) { cur = m; }).removed;
    } else {
      write_file_atomic(dir / kManifestFileName, m.to_json());  // refuses a manifest that appeared meanwhile
    }
    for (const auto& f : removed) spdlog::info("init-bundle: removed {} (listed by the old manifest)", f);
    if (g.json) {
      std::printf("%s\n", m.to_json().c_str());
    } else {
      std::printf("wrote %s: env %s, encoder %s %dx%d on %dx%d images (hash %s), %d-D actions, chunk %d\n",
                  (dir / kManifestFileName).string().c_str(), m.env.c_str(), m.encoder.kind.c_str(),
                  m.encoder.tokens, m.encoder.dim, m.image.width, m.image.height, m.encoder.hash.c_str(),
                  m.action.dim, m.chunk);
    }
  });
}

}  // namespace stamo::cli
