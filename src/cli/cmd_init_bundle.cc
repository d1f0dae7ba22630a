// `stamo init-bundle`: writes the manifest.json of a bundle folder that holds a trained
// built-in encoder (encoder.pt from `stamo train-encoder`), taking the action space and
// camera from the built-in environment. Later parts (heads, manifold, predictor) add
// themselves to that manifest.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>

#include "cli_util.h"
#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/sim/environment.h"

namespace stamo::cli {

namespace {
struct InitArgs {
  std::string model, env;
  int chunk = 4;
  bool force = false;
};
}  // namespace

void add_init_bundle_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<InitArgs>();
  CLI::App* c = app.add_subcommand(
      "init-bundle", "Write manifest.json for a folder holding a trained encoder.pt");
  c->add_option("--model", a->model, "Bundle directory holding encoder.pt")->required();
  c->add_option("--env", a->env, "Built-in environment the bundle is for")->required();
  c->add_option("--chunk", a->chunk, "k: actions per latent motion (action chunk length)")
      ->check(CLI::Range(1, 64));
  c->add_flag("--force", a->force,
              "Replace an existing manifest.json (drops its parts and deletes the files they listed)");
  c->callback([a, &g] {
    namespace fs = std::filesystem;
    const fs::path dir(a->model);
    require_file(dir / kStamoEncoderFile, "encoder");
    if (fs::exists(dir / kManifestFileName) && !a->force)
      throw UsageError("'" + (dir / kManifestFileName).string() +
                       "' exists already (use --force to overwrite it)");
    auto env = sim::make_environment(a->env);  // throws invalid_argument naming known envs
    const sim::ActionSpec spec = env->action_spec();
    std::unique_ptr<Encoder> enc;
    try {
      enc = load_stamo_encoder(dir / kStamoEncoderFile);
    } catch (const std::exception& e) {
      throw UsageError(std::string("cannot load encoder: ") + e.what());
    }
    Manifest m;
    m.env = a->env;
    m.image.camera = "top";
    set_encoder(dir, m, enc->info(), kStamoEncoderFile);
    m.action.dim = spec.dim;
    for (int i = 0; i < spec.dim; ++i) {
      m.action.low.push_back(spec.low[i]);
      m.action.high.push_back(spec.high[i]);
      m.action.meaning += (i ? ", " : "") + spec.meaning[i];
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
      std::printf("wrote %s: env %s, encoder %s %dx%d (hash %s), %d-D actions, chunk %d\n",
                  (dir / kManifestFileName).string().c_str(), m.env.c_str(),
                  m.encoder.kind.c_str(), m.encoder.tokens, m.encoder.dim, m.encoder.hash.c_str(),
                  m.action.dim, m.chunk);
    }
  });
}

}  // namespace stamo::cli
