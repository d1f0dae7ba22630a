// `stamo probe --model DIR --data FILE --horizons 1,2,4,8`: the paper's
// linear-probing figure. Fits identical heads on the StaMo latent motion, the
// dense backbone feature difference and the 8x8 pooled pixel difference (plus
// the mean-action floor and the true state difference), and reports held-out
// MSE per action element per horizon as a Markdown table (or JSON) and a plot.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/models/features.h"
#include "stamo/eval/probe.h"
#include "stamo/common/timing.h"

namespace stamo::cli {
namespace {
namespace fs = std::filesystem;

struct ProbeArgs {
  std::string model, data, obs_key, out, horizons = "1,2,4,8";
  bool with_state = false, no_mlp = false, no_dense = false, force = false;
  uint64_t seed = 0;
  int max_epochs = 200, max_episodes = 0;
  double max_seconds = 120;
};

std::vector<int> parse_horizons(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      const int k = std::stoi(item, &used);
      if (used != item.size() || k < 1) throw std::invalid_argument(item);
      out.push_back(k);
    } catch (const std::exception&) {
      throw UsageError("--horizons: '" + item + "' is not a positive integer (e.g. 1,2,4,8)");
    }
  }
  if (out.empty()) throw UsageError("--horizons: empty list");
  return out;
}

void run(const ProbeArgs& a, const GlobalOptions& g) {
  const auto t_start = std::chrono::steady_clock::now();
  const std::vector<int> horizons = parse_horizons(a.horizons);
  const fs::path dir(a.model);
  require_file(dir / kManifestFileName, "model bundle manifest");
  require_file(a.data, "dataset");
  if (!a.out.empty()) {
    const auto ext = fs::path(a.out).extension().string();
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg")
      throw UsageError("--out " + a.out + ": expected a .png or .jpg file name");
    check_outputs({a.out}, a.force);
  }
  Manifest m;
  std::unique_ptr<Encoder> enc;
  try {
    m = read_manifest(dir);
    enc = load_encoder(dir, m);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  std::unique_ptr<data::Dataset> ds;
  try {
    ds = std::make_unique<data::Dataset>(a.data, a.obs_key);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  const EncoderInfo info = enc->info();
  std::vector<FeatureKind> kinds = {FeatureKind::kLatent};
  const bool dense = info.dense_tokens > 0 && !a.no_dense;
  if (dense) kinds.push_back(FeatureKind::kDense);
  kinds.push_back(FeatureKind::kPixels);
  const bool has_state = ds->meta().state_names.size() > 0 || ds->episode(0).states.cols() > 0;
  if (has_state) kinds.push_back(FeatureKind::kState);

  std::vector<int> train = ds->train_indices(), test = ds->valid_indices();
  if (a.max_episodes > 0) {
    // Keep the 9:1 proportion of the file's split.
    const size_t nt = std::min(train.size(), static_cast<size_t>(a.max_episodes));
    const size_t nv = std::min(test.size(), std::max<size_t>(1, nt / 9));
    train.resize(nt);
    test.resize(nv);
  }
  if (train.size() < 2 || test.empty())
    throw UsageError("dataset " + a.data + " needs >= 2 training and >= 1 held-out episodes");
  std::vector<int> all = train;
  all.insert(all.end(), test.begin(), test.end());
  std::map<FeatureKind, std::vector<EpisodeFeatures>> feats;
  {
    ProgressBar bar("features", static_cast<long>(all.size()));
    feats = extract_features(*ds, all, enc.get(), kinds, {}, [&](int done, int) { bar.update(done); });
    bar.finish();
  }
  std::vector<FeatureSet> sets;
  for (FeatureKind k : kinds) {
    FeatureSet s;
    s.name = to_string(k);
    auto& v = feats[k];
    s.train.assign(v.begin(), v.begin() + static_cast<long>(train.size()));
    s.test.assign(v.begin() + static_cast<long>(train.size()), v.end());
    sets.push_back(std::move(s));
  }
  feats.clear();

  ProbeOptions po;
  po.horizons = horizons;
  po.with_state = a.with_state;
  po.mlp = !a.no_mlp;
  po.seed = a.seed;
  po.mlp_options.max_epochs = a.max_epochs;
  po.mlp_options.max_seconds = a.max_seconds;
  const long fits = static_cast<long>(horizons.size() * sets.size() * (po.mlp ? 2 : 1));
  ProgressBar bar("probe", fits);
  long done = 0;
  const ProbeReport report = run_probe(sets, po, [&](const std::string& msg) {
    spdlog::debug("probe: {}", msg);
    bar.update(++done, msg);
  });
  bar.finish();

  std::string units = "(action units)^2";
  if (m.action.meaning.find("(m)") != std::string::npos) units = "m^2";
  const std::string title = "Linear probing, " + (m.env.empty() ? a.model : m.env) +
                            " (" + std::to_string(info.tokens) + "x" + std::to_string(info.dim) +
                            " latent), held-out episodes";
  if (!a.out.empty()) write_rgb(a.out, plot_probe(report, title, units), a.force);
  const double secs = seconds_since(t_start);
  if (g.json) {
    nlohmann::json j = report.to_json();
    j["model"] = a.model;
    j["data"] = a.data;
    j["env"] = m.env;
    j["with_state"] = a.with_state;
    j["seed"] = a.seed;
    j["episodes"] = {{"train", train.size()}, {"test", test.size()}};
    j["feature_notes"] = {{"stamo", "flat latent T*D difference"},
                          {"dense", "encoder dense features avg-pooled to 4x4 grid, difference"},
                          {"pixels", "8x8 area-resized RGB /255, difference"},
                          {"state", "true state vector difference (reference)"}};
    j["action_units"] = units;
    j["plot"] = a.out;
    j["seconds"] = secs;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("probe %s on %s (%zu train / %zu held-out episodes%s, seed %llu)\n", a.model.c_str(),
              a.data.c_str(), train.size(), test.size(), a.with_state ? ", input [dz, z]" : "",
              static_cast<unsigned long long>(a.seed));
  std::printf("features: stamo = latent difference (%dx%d), dense = backbone features pooled to 4x4 "
              "(difference), pixels = 8x8 RGB /255 (difference), state = true state difference\n",
              info.tokens, info.dim);
  std::printf("%s", report.markdown(units).c_str());
  if (!a.out.empty()) std::printf("plot: %s\n", a.out.c_str());
  std::printf("(%.0f s)\n", secs);
}

}  // namespace

void add_probe_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<ProbeArgs>();
  CLI::App* c = app.add_subcommand(
      "probe", "Linear probing: held-out action MSE of heads on latent motion vs dense features vs pixels");
  c->add_option("--model", a->model, "Model bundle directory (manifest.json with an encoder)")->required();
  c->add_option("--data", a->data, "Dataset (HDF5, robomimic layout)")->required();
  c->add_option("--horizons", a->horizons, "Comma-separated horizons k")->default_val("1,2,4,8");
  c->add_option("--out", a->out, "Write the plot (PNG)");
  add_force_flag(c, a->force);
  c->add_flag("--with-state", a->with_state, "Head input [dz, z] instead of dz");
  c->add_flag("--no-mlp", a->no_mlp, "Fit only the linear (ridge) head");
  c->add_flag("--no-dense", a->no_dense, "Skip the dense feature row");
  c->add_option("--seed", a->seed, "Seed of the MLP heads")->default_val(0);
  c->add_option("--max-epochs", a->max_epochs, "MLP epochs at most (early stopping)")->default_val(200);
  c->add_option("--max-seconds", a->max_seconds, "MLP time budget per fit")->default_val(120);
  c->add_option("--max-episodes", a->max_episodes, "Use at most this many training episodes (0: all)")
      ->default_val(0);
  c->add_option("--obs-key", a->obs_key, "Image dataset under obs/ (default: the camera's)");
  c->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
