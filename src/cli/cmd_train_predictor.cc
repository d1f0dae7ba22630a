// `stamo train-predictor`: train the DINO-WM style dynamics predictor on a
// bundle's dense encoder features (the baseline's "predictor" part) or on its
// compact latents (the planner's "latent_predictor" part, used by its "cem"
// search) and register it in the bundle manifest (train_bundle_predictor).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "predictor_data.h"
#include "stamo/latent/bundle.h"
#include "stamo/models/predictor_training.h"

namespace stamo::cli {

std::vector<FeatureEpisode> dinowm_feature_episodes(const Encoder& enc, const data::Dataset& ds,
                                                    const std::vector<int>& indices,
                                                    std::vector<data::Episode>* keep, bool latent) {
  LazyProgress bar("features");
  auto out = dynamics_feature_episodes(enc, ds, indices, keep,
                                       latent ? PredictorFeatures::kLatent : PredictorFeatures::kDense, bar.callback());
  bar.finish();
  return out;
}

cv::Mat dinowm_nn_picture(const LatentDynamics& p, const std::vector<FeatureEpisode>& feats,
                          const std::vector<data::Episode>& eps, int rows, int multi, uint64_t seed,
                          double* nn_state_err, double* copy_state_err) {
  return dynamics_nn_picture(p, feats, eps, rows, multi, seed, nn_state_err, copy_state_err);
}

namespace {

struct TrainPredictorArgs {
  std::string model;
  std::string data;
  PredictorTrainingOptions options;
  std::string features = "dense";
  std::string viz;
  bool force = false;
};

void run(TrainPredictorArgs a, const GlobalOptions& g) {
  namespace fs = std::filesystem;
  require_file(fs::path(a.model) / kManifestFileName, "bundle manifest");
  require_file(a.data, "dataset");
  a.options.features = parse_predictor_features(a.features);
  try {
    a.options.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  check_new_part(a.model, a.options.features == PredictorFeatures::kLatent ? kLatentPredictorPart : "predictor",
                 a.force);
  check_outputs({a.viz}, a.force);
  const int steps = a.options.steps;
  PredictorTrainingReport r;
  {
    LazyProgress features("features"), train("train-predictor");
    r = train_bundle_predictor(a.model, a.data, a.options, features.callback(), [&](int s, int total, double l) {
      if (s % 10 == 0 || s == steps) {
        char buf[48];
        std::snprintf(buf, sizeof buf, "loss %.4f", l);
        train.update(s, total, buf);
      }
    });
  }
  if (!a.viz.empty()) write_rgb(a.viz, r.picture, a.force);

  if (g.json) {
    std::cout << nlohmann::json::parse(r.extra).dump(2) << "\n";
  } else {
    std::printf("predictor: %s (%d params, %.0f s training, 2 threads)\n",
                (fs::path(a.model) / r.file).string().c_str(), r.params, r.train_seconds);
    std::printf("| held-out error (normalised feature MSE) | predictor | copy last frame |\n|---|---|---|\n");
    std::printf("| 1 chunk (k=%d) | %.4f | %.4f |\n", r.model.frameskip, r.eval.one_step_mse, r.eval.one_step_copy_mse);
    std::printf("| 5 chunks, autoregressive | %.4f | %.4f |\n", r.eval.multi_step_mse, r.eval.multi_step_copy_mse);
    std::printf("state error of the nearest held-out frame to the 5-chunk prediction: %.4f (copy last: %.4f)\n",
                r.nn_state_error, r.copy_state_error);
    if (!a.viz.empty()) std::printf("picture: %s\n", a.viz.c_str());
  }
}

}  // namespace

void add_train_predictor_command(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<TrainPredictorArgs>();
  auto* c = app.add_subcommand("train-predictor",
                               "Train the DINO-WM style dynamics predictor on a bundle's dense features "
                               "(--features latent: on its compact latents, for the planner's --search cem)");
  c->add_option("--model", a->model, "Model bundle folder (manifest.json with an encoder)")->required();
  c->add_option("--data", a->data, "HDF5 dataset (train split used for training, held-out for the report)")
      ->required();
  c->add_option("--frameskip", a->options.frameskip, "Actions per chunk k (default: the bundle's chunk)");
  c->add_option("--history", a->options.history, "Frames of context: 1 or 3");
  c->add_option("--steps", a->options.steps, "Optimiser steps");
  c->add_option("--batch", a->options.batch, "Batch size");
  c->add_option("--lr", a->options.lr, "Peak learning rate");
  c->add_option("--seed", a->options.seed, "Seed of initialisation and batch sampling");
  c->add_option("--embed", a->options.embed, "Transformer width");
  c->add_option("--layers", a->options.layers, "Transformer blocks");
  c->add_option("--threads", a->options.threads, "Torch threads");
  c->add_option("--features", a->features,
                "dense: the encoder's patch features (the DINO-WM baseline, predictor.pt); latent: the "
                "T x D StaMo latent (the planner's cem search, latent_predictor.pt)")
      ->check(CLI::IsMember({"dense", "latent"}));
  c->add_option("--viz", a->viz, "Write the nearest-neighbour picture (PNG) here");
  c->add_flag("--force", a->force, "Replace the bundle's predictor (and the --viz picture) if there");
  c->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
