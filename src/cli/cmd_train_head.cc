// `stamo train-head --model DIR --data FILE --horizon k`: fits the linear and
// MLP action heads and the forward model on a dataset's training episodes,
// reports held-out MSE, and writes them into the bundle (train_bundle_heads).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/latent/bundle.h"
#include "stamo/models/head_training.h"

namespace stamo::cli {
namespace {
namespace fs = std::filesystem;

struct TrainHeadArgs {
  std::string model, data;
  HeadTrainingOptions options;
  bool force = false;
};

void run(const TrainHeadArgs& a, const GlobalOptions& g) {
  const HeadTrainingOptions& o = a.options;
  if (o.horizon < 1) throw UsageError("--horizon must be >= 1, got " + std::to_string(o.horizon));
  const fs::path dir(a.model);
  require_file(dir / kManifestFileName, "model bundle manifest");
  require_file(a.data, "dataset");
  if (!o.dry_run)
    for (const char* part : {"head_linear", "head_mlp", "forward"}) check_new_part(dir, part, a.force);
  HeadTrainingReport r;
  {
    LazyProgress bar("encode");
    r = train_bundle_heads(dir, a.data, o, bar.callback());
    bar.finish();
  }
  if (g.json) {
    nlohmann::json j;
    j["model"] = a.model;
    j["data"] = a.data;
    j["horizon"] = o.horizon;
    j["with_state"] = o.with_state;
    j["seed"] = o.seed;
    j["tuples"] = {{"fit", r.fit_tuples}, {"validation", r.validation_tuples}, {"test", r.test_tuples}};
    j["units"] = "MSE per action element (raw action units squared), held-out episodes";
    j["mean_action_mse"] = r.mean_action_mse;
    j["mean_action_mse_per_dim"] = r.mean_action_mse_per_dim;
    j["linear"] = {{"test_mse", r.linear.test_mse}, {"per_dim", r.linear.per_dim},
                   {"lambda", r.linear_lambda}, {"seconds", r.linear.seconds}};
    j["mlp"] = {{"test_mse", r.mlp.test_mse}, {"per_dim", r.mlp.per_dim},
                {"epochs", r.mlp_epochs}, {"seconds", r.mlp.seconds}};
    j["forward"] = {{"test_mse", r.forward_test_mse}, {"motion_variance", r.forward_motion_variance},
                    {"lambda", r.forward_lambda}};
    j["default_head"] = r.default_head;
    j["written"] = r.written;
    j["files"] = r.files;
    j["seconds"] = r.seconds;
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  const double floor = r.mean_action_mse;
  std::printf("train-head %s on %s, k=%d%s, seed %llu: %ld fit / %ld validation / %ld held-out tuples\n",
              a.model.c_str(), a.data.c_str(), o.horizon, o.with_state ? " [z, dz]" : "",
              static_cast<unsigned long long>(o.seed), r.fit_tuples, r.validation_tuples, r.test_tuples);
  std::printf("held-out MSE per action element (raw action units^2; per action dim in brackets)\n");
  auto row = [&](const char* name, double v, const std::vector<double>& d, const std::string& note) {
    std::printf("  %-12s %.4e  [", name, v);
    for (size_t i = 0; i < d.size(); ++i) std::printf("%s%.3e", i ? ", " : "", d[i]);
    std::printf("]  %.2fx floor  %s\n", v / floor, note.c_str());
  };
  row("mean action", floor, r.mean_action_mse_per_dim, "(the floor to beat)");
  char buf[96];
  std::snprintf(buf, sizeof buf, "lambda %.3g, %.1f s", r.linear_lambda, r.linear.seconds);
  row("linear", r.linear.test_mse, r.linear.per_dim, buf);
  std::snprintf(buf, sizeof buf, "%d epochs, %.1f s", r.mlp_epochs, r.mlp.seconds);
  row("mlp", r.mlp.test_mse, r.mlp.per_dim, buf);
  std::printf("forward model: held-out MSE per latent element %.4e (motion variance %.4e, R^2 %.3f)\n",
              r.forward_test_mse, r.forward_motion_variance, 1 - r.forward_test_mse / r.forward_motion_variance);
  const std::string wrote =
      o.dry_run ? "; --dry-run: nothing written" : "; wrote " + r.files[0] + ", " + r.files[1] + ", " + r.files[2];
  std::printf("default head: %s%s (%.0f s total)\n", r.default_head.c_str(), wrote.c_str(), r.seconds);
}

}  // namespace

void add_train_head_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<TrainHeadArgs>();
  HeadTrainingOptions& o = a->options;
  CLI::App* c = app.add_subcommand(
      "train-head", "Fit the linear and MLP action heads and the forward model on a dataset; write them into the bundle");
  c->add_option("--model", a->model, "Model bundle directory (manifest.json with an encoder)")->required();
  c->add_option("--data", a->data, "Dataset (HDF5, robomimic layout)")->required();
  c->add_option("--horizon,-k", o.horizon, "Chunk length k: actions per latent motion")->default_val(4);
  c->add_flag("--with-state", o.with_state, "Head input [dz, z] instead of dz");
  c->add_option("--seed", o.seed, "Seed of the MLP head")->default_val(0);
  c->add_option("--max-epochs", o.max_epochs, "MLP epochs at most (early stopping)")->default_val(300);
  c->add_option("--max-seconds", o.max_seconds, "MLP training time budget")->default_val(300);
  c->add_option("--threads", o.threads, "Torch threads for MLP training")->default_val(2);
  c->add_option("--obs-key", o.obs_key, "Image dataset under obs/ (default: the camera's)");
  c->add_flag("--dry-run", o.dry_run, "Fit and report, write nothing");
  c->add_flag("--force", a->force, "Replace the bundle's heads and forward model if it has them");
  c->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
