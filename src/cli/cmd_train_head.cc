// `stamo train-head --model DIR --data FILE --horizon k`: fits the linear and
// MLP action heads and the forward model on a dataset's training episodes,
// reports held-out MSE, and writes them into the bundle.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/action_head.h"
#include "stamo/planner/features.h"
#include "stamo/planner/forward_model.h"
#include "stamo/planner/mlp_head.h"

namespace stamo::cli {
namespace {
namespace fs = std::filesystem;

struct TrainHeadArgs {
  std::string model, data, obs_key;
  int horizon = 4;
  bool with_state = false;
  uint64_t seed = 0;
  int max_epochs = 300;
  double max_seconds = 300;
  int threads = 2;
  bool dry_run = false;
  bool force = false;
};

double mean_floor(const Tuples& fit, const Tuples& test) {
  const Eigen::RowVectorXd mean = fit.targets.colwise().mean();
  return (test.targets.rowwise() - mean).squaredNorm() / static_cast<double>(test.targets.size());
}

/// MSE per action dimension (averaged over the k steps of the chunk).
std::vector<double> per_dim_mse(const Eigen::MatrixXd& pred, const Eigen::MatrixXd& truth, int a) {
  std::vector<double> out(static_cast<size_t>(a), 0.0);
  const Eigen::MatrixXd d = pred - truth;
  for (Eigen::Index c = 0; c < d.cols(); ++c) out[static_cast<size_t>(c % a)] += d.col(c).squaredNorm();
  const double n = static_cast<double>(d.rows()) * static_cast<double>(d.cols() / a);
  for (double& v : out) v /= n;
  return out;
}

void run(const TrainHeadArgs& a, const GlobalOptions& g) {
  const auto t_start = std::chrono::steady_clock::now();
  if (a.horizon < 1) throw UsageError("--horizon must be >= 1, got " + std::to_string(a.horizon));
  const fs::path dir(a.model);
  require_file(dir / kManifestFileName, "model bundle manifest");
  require_file(a.data, "dataset");
  if (!a.dry_run)
    for (const char* part : {"head_linear", "head_mlp", "forward"}) check_new_part(dir, part, a.force);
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
  const data::DatasetMeta& meta = ds->meta();
  if (!m.env.empty() && !meta.env.empty() && m.env != meta.env)
    throw UsageError("dataset " + a.data + " is for env '" + meta.env + "', the bundle " + a.model +
                     " for '" + m.env + "'");
  const int adim = static_cast<int>(ds->episode_actions(0).cols());
  if (m.action.dim > 0 && m.action.dim != adim)
    throw UsageError("dataset " + a.data + " has " + std::to_string(adim) + "-D actions, the bundle " +
                     a.model + " " + std::to_string(m.action.dim) + "-D");

  // Encode every frame of the training and held-out episodes once.
  std::vector<int> episodes = ds->train_indices();
  const size_t n_train = episodes.size();
  episodes.insert(episodes.end(), ds->valid_indices().begin(), ds->valid_indices().end());
  if (n_train < 2 || episodes.size() == n_train)
    throw UsageError("dataset " + a.data + " needs >= 2 training and >= 1 held-out episodes (has " +
                     std::to_string(n_train) + " / " + std::to_string(episodes.size() - n_train) + ")");
  std::vector<EpisodeFeatures> feats;
  {
    ProgressBar bar("encode", static_cast<long>(episodes.size()));
    auto all = extract_features(*ds, episodes, enc.get(), {FeatureKind::kLatent}, {},
                                [&](int done, int) { bar.update(done); });
    bar.finish();
    feats = std::move(all[FeatureKind::kLatent]);
  }
  std::vector<EpisodeFeatures> train(feats.begin(), feats.begin() + static_cast<long>(n_train));
  std::vector<EpisodeFeatures> test(feats.begin() + static_cast<long>(n_train), feats.end());
  std::vector<int> fit_idx, val_idx;
  split_every(static_cast<int>(train.size()), 10, &fit_idx, &val_idx);
  const auto fit_eps = select(train, fit_idx), val_eps = select(train, val_idx);

  TupleOptions to;
  to.horizon = a.horizon;
  to.with_state = a.with_state;
  const Tuples fit = make_tuples(fit_eps, to), val = make_tuples(val_eps, to), tst = make_tuples(test, to);
  to.with_state = true;
  const Tuples fit_s = make_tuples(fit_eps, to), val_s = make_tuples(val_eps, to), tst_s = make_tuples(test, to);
  if (fit.rows() == 0 || val.rows() == 0 || tst.rows() == 0)
    throw UsageError("dataset " + a.data + ": no tuples at horizon " + std::to_string(a.horizon) +
                     " (episodes too short?)");

  const EncoderInfo info = enc->info();
  HeadSpec spec;
  spec.tokens = info.tokens;
  spec.dim = info.dim;
  spec.input_dim = static_cast<int>(fit.inputs.cols());
  spec.chunk = a.horizon;
  spec.action_dim = adim;
  spec.with_state = a.with_state;
  spec.encoder_hash = info.hash;  // the head file is tied to the encoder weights (Planner checks EncoderInfo::hash)

  spdlog::info("train-head: {} fit / {} validation / {} held-out tuples, input {} -> {}x{}", fit.rows(),
               val.rows(), tst.rows(), spec.input_dim, spec.chunk, spec.action_dim);
  auto t0 = std::chrono::steady_clock::now();
  auto lin = LinearHead::fit(fit, val, spec);
  const double lin_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::MatrixXd lin_pred = lin->predict_rows(tst.inputs);
  lin->set_test_mse(mean_squared_error(lin_pred, tst.targets));

  MlpOptions mo;
  mo.seed = a.seed;
  mo.max_epochs = a.max_epochs;
  mo.max_seconds = a.max_seconds;
  mo.threads = a.threads;
  t0 = std::chrono::steady_clock::now();
  spdlog::info("train-head: fitting the MLP head (2 x {} {}, Adam, early stopping; up to {} epochs / {:.0f} s)",
               mo.hidden, mo.activation, mo.max_epochs, mo.max_seconds);
  auto mlp = MlpHead::fit(fit, val, spec, mo);
  const double mlp_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::MatrixXd mlp_pred = mlp->predict_rows(tst.inputs);
  mlp->set_test_mse(mean_squared_error(mlp_pred, tst.targets));

  ForwardModelSpec fspec;
  fspec.tokens = info.tokens;
  fspec.dim = info.dim;
  fspec.chunk = a.horizon;
  fspec.action_dim = adim;
  fspec.encoder_hash = info.hash;
  auto fwd = ForwardModel::fit(fit_s, val_s, fspec);
  const Eigen::MatrixXd dz_true = tst_s.inputs.leftCols(info.tokens * info.dim);
  const double fwd_mse = mean_squared_error(fwd->predict_tuples(tst_s), dz_true);
  fwd->set_test_mse(fwd_mse);
  const double dz_var =
      (dz_true.rowwise() - dz_true.colwise().mean()).squaredNorm() / static_cast<double>(dz_true.size());

  const double floor = mean_floor(fit, tst);
  const std::string best = mlp->spec().test_mse < lin->spec().test_mse ? "mlp" : "linear";

  std::vector<std::string> written;
  if (!a.dry_run) {
    // All or nothing: the three files are staged under fresh names, the manifest naming them is the
    // commit point, the files it no longer names are removed after (docs/bundle-format.md).
    BundleUpdate up(dir);
    const StagedFile lin_f = up.stage("head_linear.json", [&](const fs::path& p) { lin->save(p); });
    const StagedFile mlp_f = up.stage("head_mlp.bin", [&](const fs::path& p) { mlp->save(p); });
    const StagedFile fwd_f = up.stage("forward.json", [&](const fs::path& p) { fwd->save(p); });
    written = {lin_f.name, mlp_f.name, fwd_f.name};
    auto head_extra = [&](const ActionHead& h, bool is_default) {
      return nlohmann::json{{"kind", h.kind()}, {"test_mse", h.spec().test_mse},
                            {"mean_action_mse", floor}, {"chunk", a.horizon},
                            {"with_state", a.with_state}, {"default", is_default},
                            {"seed", a.seed}, {"data", fs::path(a.data).filename().string()}}
          .dump();
    };
    try {
      up.commit([&](Manifest& cur) {  // `cur` is re-read under the bundle's lock: parts others wrote are kept
        if (cur.encoder.id != m.encoder.id)
          throw std::runtime_error("the encoder of bundle '" + a.model + "' changed while training (" +
                                   m.encoder.id + " -> " + cur.encoder.id + "); nothing written");
        if (cur.action.dim == 0) {
          cur.action.dim = adim;
          cur.action.low.assign(meta.action_low.data(), meta.action_low.data() + meta.action_low.size());
          cur.action.high.assign(meta.action_high.data(), meta.action_high.data() + meta.action_high.size());
        }
        cur.chunk = a.horizon;
        add_part(dir, cur, "head_linear", lin_f.name, head_extra(*lin, best == "linear"));
        add_part(dir, cur, "head_mlp", mlp_f.name, head_extra(*mlp, best == "mlp"));
        add_part(dir, cur, "forward", fwd_f.name,
                 nlohmann::json{{"kind", "ridge"}, {"test_mse", fwd_mse}, {"motion_variance", dz_var},
                                {"chunk", a.horizon}}
                     .dump());
      });
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("writing the manifest: ") + e.what());
    }
  }

  const auto lin_dim = per_dim_mse(lin_pred, tst.targets, adim);
  const auto mlp_dim = per_dim_mse(mlp_pred, tst.targets, adim);
  const Eigen::RowVectorXd mean = fit.targets.colwise().mean();
  const Eigen::MatrixXd mean_pred = mean.replicate(tst.targets.rows(), 1);
  const auto floor_dim = per_dim_mse(mean_pred, tst.targets, adim);
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (g.json) {
    nlohmann::json j;
    j["model"] = a.model;
    j["data"] = a.data;
    j["horizon"] = a.horizon;
    j["with_state"] = a.with_state;
    j["seed"] = a.seed;
    j["tuples"] = {{"fit", fit.rows()}, {"validation", val.rows()}, {"test", tst.rows()}};
    j["units"] = "MSE per action element (raw action units squared), held-out episodes";
    j["mean_action_mse"] = floor;
    j["mean_action_mse_per_dim"] = floor_dim;
    j["linear"] = {{"test_mse", lin->spec().test_mse}, {"per_dim", lin_dim},
                   {"lambda", lin->ridge().lambda()}, {"seconds", lin_s}};
    j["mlp"] = {{"test_mse", mlp->spec().test_mse}, {"per_dim", mlp_dim},
                {"epochs", mlp->epochs()}, {"seconds", mlp_s}};
    j["forward"] = {{"test_mse", fwd_mse}, {"motion_variance", dz_var}, {"lambda", fwd->ridge().lambda()}};
    j["default_head"] = best;
    j["written"] = !a.dry_run;
    j["files"] = written;
    j["seconds"] = total_s;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("train-head %s on %s, k=%d%s, seed %llu: %d fit / %d validation / %d held-out tuples\n",
              a.model.c_str(), a.data.c_str(), a.horizon, a.with_state ? " [z, dz]" : "",
              static_cast<unsigned long long>(a.seed), fit.rows(), val.rows(), tst.rows());
  std::printf("held-out MSE per action element (raw action units^2; per action dim in brackets)\n");
  auto row = [&](const char* name, double v, const std::vector<double>& d, const std::string& note) {
    std::printf("  %-12s %.4e  [", name, v);
    for (size_t i = 0; i < d.size(); ++i) std::printf("%s%.3e", i ? ", " : "", d[i]);
    std::printf("]  %.2fx floor  %s\n", v / floor, note.c_str());
  };
  row("mean action", floor, floor_dim, "(the floor to beat)");
  char buf[96];
  std::snprintf(buf, sizeof buf, "lambda %.3g, %.1f s", lin->ridge().lambda(), lin_s);
  row("linear", lin->spec().test_mse, lin_dim, buf);
  std::snprintf(buf, sizeof buf, "%d epochs, %.1f s", mlp->epochs(), mlp_s);
  row("mlp", mlp->spec().test_mse, mlp_dim, buf);
  std::printf("forward model: held-out MSE per latent element %.4e (motion variance %.4e, R^2 %.3f)\n",
              fwd_mse, dz_var, 1 - fwd_mse / dz_var);
  const std::string wrote =
      a.dry_run ? "; --dry-run: nothing written" : "; wrote " + written[0] + ", " + written[1] + ", " + written[2];
  std::printf("default head: %s%s (%.0f s total)\n", best.c_str(), wrote.c_str(), total_s);
}

}  // namespace

void add_train_head_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<TrainHeadArgs>();
  CLI::App* c = app.add_subcommand(
      "train-head", "Fit the linear and MLP action heads and the forward model on a dataset; write them into the bundle");
  c->add_option("--model", a->model, "Model bundle directory (manifest.json with an encoder)")->required();
  c->add_option("--data", a->data, "Dataset (HDF5, robomimic layout)")->required();
  c->add_option("--horizon,-k", a->horizon, "Chunk length k: actions per latent motion")->default_val(4);
  c->add_flag("--with-state", a->with_state, "Head input [dz, z] instead of dz");
  c->add_option("--seed", a->seed, "Seed of the MLP head")->default_val(0);
  c->add_option("--max-epochs", a->max_epochs, "MLP epochs at most (early stopping)")->default_val(300);
  c->add_option("--max-seconds", a->max_seconds, "MLP training time budget")->default_val(300);
  c->add_option("--threads", a->threads, "Torch threads for MLP training")->default_val(2);
  c->add_option("--obs-key", a->obs_key, "Image dataset under obs/ (default: the camera's)");
  c->add_flag("--dry-run", a->dry_run, "Fit and report, write nothing");
  c->add_flag("--force", a->force, "Replace the bundle's heads and forward model if it has them");
  c->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
