// `stamo train-predictor`: train the DINO-WM style dynamics predictor on a
// bundle's dense encoder features (the baseline's "predictor" part) or on its
// compact latents (the planner's "latent_predictor" part, used by its "cem"
// search) and register it in the bundle manifest.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <random>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "predictor_data.h"
#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/latent_dynamics.h"

namespace stamo::cli {

std::vector<FeatureEpisode> dinowm_feature_episodes(const Encoder& enc, const data::Dataset& ds,
                                                    const std::vector<int>& indices,
                                                    std::vector<data::Episode>* keep, bool latent) {
  std::vector<FeatureEpisode> out;
  ProgressBar bar("features", static_cast<long>(indices.size()));
  for (size_t i = 0; i < indices.size(); ++i) {
    data::Episode ep = ds.episode(indices[i]);
    FeatureEpisode fe;
    if (latent) {
      for (const LatentState& z : enc.encode_batch(ep.images)) fe.features.push_back(z.matrix());
    } else {
      fe.features = enc.dense_features_batch(ep.images);
    }
    fe.actions = ep.actions;
    out.push_back(std::move(fe));
    if (keep) keep->push_back(std::move(ep));
    bar.update(static_cast<long>(i + 1));
  }
  bar.finish();
  return out;
}

cv::Mat dinowm_nn_picture(const LatentDynamics& p, const std::vector<FeatureEpisode>& feats,
                          const std::vector<data::Episode>& eps, int rows, int multi, uint64_t seed,
                          double* nn_state_err, double* copy_state_err) {
  const int k = p.options().frameskip;
  // Candidate pool: every held-out frame.
  std::vector<std::pair<int, int>> pool;
  for (size_t e = 0; e < feats.size(); ++e)
    for (size_t t = 0; t < feats[e].features.size(); ++t) pool.emplace_back(static_cast<int>(e), static_cast<int>(t));
  auto nearest = [&](const MatrixRowF& f) {
    double best = std::numeric_limits<double>::max();
    std::pair<int, int> arg{0, 0};
    for (const auto& [e, t] : pool) {
      const double d = (feats[e].features[t] - f).squaredNorm();
      if (d < best) {
        best = d;
        arg = {e, t};
      }
    }
    return arg;
  };
  std::mt19937_64 rng(seed);
  std::vector<std::pair<int, int>> picks;
  std::vector<int> long_eps;
  for (size_t e = 0; e < feats.size(); ++e)
    if (static_cast<int>(feats[e].features.size()) > multi * k + 1) long_eps.push_back(static_cast<int>(e));
  if (long_eps.empty()) throw std::invalid_argument("no held-out episode longer than " + std::to_string(multi * k + 1));
  for (int r = 0; r < std::max(rows, 24); ++r) {
    const int e = long_eps[std::uniform_int_distribution<size_t>(0, long_eps.size() - 1)(rng)];
    const int T = static_cast<int>(feats[e].features.size());
    const int t = std::uniform_int_distribution<int>(0, T - 1 - multi * k)(rng);
    picks.emplace_back(e, t);
  }
  const int cell = 64, pad = 4;
  const int cols = 5;
  cv::Mat canvas(24 + rows * (cell + pad), cols * (cell + pad) + pad, CV_8UC3, cv::Scalar(255, 255, 255));
  const char* titles[cols] = {"frame t", "true t+k", "NN(pred)", "true t+5k", "NN(pred5)"};
  for (int c = 0; c < cols; ++c)
    cv::putText(canvas, titles[c], cv::Point(pad + c * (cell + pad), 15), cv::FONT_HERSHEY_PLAIN, 0.8,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  double nn_err = 0, copy_err = 0;
  int n = 0;
  for (size_t r = 0; r < picks.size(); ++r) {
    const auto [e, t] = picks[r];
    const auto& fe = feats[e];
    const Eigen::RowVectorXf chunk1 = Eigen::Map<const Eigen::RowVectorXf>(fe.actions.row(t).data(), k * fe.actions.cols());
    // Actions rows t..t+k*multi-1 are contiguous in the row-major matrix.
    const Eigen::RowVectorXf planm =
        Eigen::Map<const Eigen::RowVectorXf>(fe.actions.row(t).data(), multi * k * fe.actions.cols());
    const MatrixRowF p1 = p.rollout({fe.features[t]}, chunk1, 1);
    const MatrixRowF pm = p.rollout({fe.features[t]}, planm, multi);
    const auto nn1 = nearest(p1), nnm = nearest(pm);
    const auto& s_true = eps[e].states.row(t + multi * k);
    nn_err += (eps[nnm.first].states.row(nnm.second) - s_true).norm();
    copy_err += (eps[e].states.row(t) - s_true).norm();
    ++n;
    if (static_cast<int>(r) >= rows) continue;
    const cv::Mat* imgs[cols] = {&eps[e].images[t], &eps[e].images[t + k], &eps[nn1.first].images[nn1.second],
                                 &eps[e].images[t + multi * k], &eps[nnm.first].images[nnm.second]};
    for (int c = 0; c < cols; ++c) {
      cv::Mat dst = canvas(cv::Rect(pad + c * (cell + pad), 24 + static_cast<int>(r) * (cell + pad), cell, cell));
      cv::resize(*imgs[c], dst, cv::Size(cell, cell), 0, 0, cv::INTER_NEAREST);
    }
  }
  if (nn_state_err) *nn_state_err = nn_err / n;
  if (copy_state_err) *copy_state_err = copy_err / n;
  return canvas;
}

namespace {

struct TrainPredictorArgs {
  std::string model;
  std::string data;
  int frameskip = 0;  // 0: the bundle's chunk
  int history = 1;
  int steps = 3000;
  int batch = 64;
  double lr = 1e-3;
  uint64_t seed = 0;
  int embed = 64;
  int layers = 3;
  int threads = 2;
  std::string features = "dense";
  std::string viz;
  bool force = false;
};

void run(const TrainPredictorArgs& a, const GlobalOptions& g) {
  namespace fs = std::filesystem;
  require_file(fs::path(a.model) / kManifestFileName, "bundle manifest");
  require_file(a.data, "dataset");
  if (a.history != 1 && a.history != 3)
    throw UsageError("--history must be 1 or 3, got " + std::to_string(a.history));
  if (a.steps < 1) throw UsageError("--steps must be >= 1, got " + std::to_string(a.steps));
  if (a.frameskip < 0) throw UsageError("--frameskip must be >= 1, got " + std::to_string(a.frameskip));
  check_new_part(a.model, a.features == "latent" ? kLatentPredictorPart : "predictor", a.force);
  check_outputs({a.viz}, a.force);
  Manifest m = read_manifest(a.model);
  auto enc = load_encoder(a.model, m);
  const EncoderInfo info = enc->info();
  const bool latent = a.features == "latent";
  if (!latent && (info.dense_tokens <= 0 || info.dense_dim <= 0))
    throw UsageError("the encoder of " + a.model + " has no dense features (dense_tokens " +
                     std::to_string(info.dense_tokens) + ")");
  data::Dataset ds(a.data);
  if (!m.env.empty() && !ds.meta().env.empty() && m.env != ds.meta().env)
    throw UsageError("dataset " + a.data + " is for env '" + ds.meta().env + "' but bundle " + a.model +
                     " is for '" + m.env + "'");
  if (ds.meta().action_low.size() != m.action.dim)
    throw UsageError("dataset " + a.data + " has action dim " + std::to_string(ds.meta().action_low.size()) +
                     " but bundle " + a.model + " has " + std::to_string(m.action.dim));

  LatentDynamicsOptions po;
  po.tokens = latent ? info.tokens : info.dense_tokens;
  po.feature_dim = latent ? info.dim : info.dense_dim;
  po.action_dim = m.action.dim;
  po.frameskip = a.frameskip > 0 ? a.frameskip : m.chunk;
  po.history = a.history;
  po.embed_dim = a.embed;
  po.layers = a.layers;
  po.mlp_dim = 2 * a.embed;
  po.validate();
  LatentDynamics pred(po, a.seed);
  Eigen::VectorXf lo(m.action.dim), hi(m.action.dim);
  for (int i = 0; i < m.action.dim; ++i) {
    lo[i] = static_cast<float>(m.action.low[i]);
    hi[i] = static_cast<float>(m.action.high[i]);
  }
  pred.set_action_bounds(lo, hi);
  pred.set_encoder_hash(m.encoder.id);  // the identity parts name (docs/bundle-format.md)

  spdlog::info("train-predictor: {} ({} train / {} held-out episodes), features {}x{}, k={}, history {}, {} params",
               a.data, ds.train_indices().size(), ds.valid_indices().size(), po.tokens, po.feature_dim, po.frameskip,
               po.history, pred.parameter_count());
  const auto t0 = std::chrono::steady_clock::now();
  double loss = 0;
  {
    auto train = dinowm_feature_episodes(*enc, ds, ds.train_indices(), nullptr, latent);
    PredictorTrainOptions to;
    to.steps = a.steps;
    to.batch = a.batch;
    to.lr = a.lr;
    to.seed = a.seed;
    to.threads = a.threads;
    ProgressBar bar("train-predictor", a.steps);
    loss = train_predictor(pred, train, to, [&](int s, int, double l) {
      if (s % 10 == 0 || s == a.steps) {
        char buf[48];
        std::snprintf(buf, sizeof buf, "loss %.4f", l);
        bar.update(s, buf);
      }
    });
    bar.finish();
  }
  const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<data::Episode> valid_eps;
  auto valid = dinowm_feature_episodes(*enc, ds, ds.valid_indices(), &valid_eps, latent);
  const PredictorEval ev = evaluate_predictor(pred, valid, 5);
  double nn_err = 0, copy_err = 0;
  const cv::Mat pic = dinowm_nn_picture(pred, valid, valid_eps, 6, 5, a.seed + 1, &nn_err, &copy_err);

  BundleUpdate up(a.model);
  const StagedFile staged =
      up.stage(latent ? kLatentPredictorFile : kPredictorFile, [&](const fs::path& p) { pred.save(p); });
  const std::string& file = staged.name;
  nlohmann::json extra = {{"kind", "dinowm-vit"},
                          {"features", a.features},
                          {"tokens", po.tokens},
                          {"feature_dim", po.feature_dim},
                          {"frameskip", po.frameskip},
                          {"history", po.history},
                          {"params", pred.parameter_count()},
                          {"steps", a.steps},
                          {"seed", a.seed},
                          {"dataset", fs::path(a.data).filename().string()},
                          {"train_seconds", train_s},
                          {"final_train_loss", loss},
                          {"valid_one_step_mse", ev.one_step_mse},
                          {"valid_one_step_copy_mse", ev.one_step_copy_mse},
                          {"valid_5_step_mse", ev.multi_step_mse},
                          {"valid_5_step_copy_mse", ev.multi_step_copy_mse},
                          {"valid_nn_state_error_5_step", nn_err},
                          {"valid_copy_state_error_5_step", copy_err}};
  up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
    if (cur.encoder.id != m.encoder.id)
      throw std::runtime_error("the encoder of bundle '" + a.model + "' changed while training (" + m.encoder.id +
                               " -> " + cur.encoder.id + "); nothing written");
    add_part(a.model, cur, latent ? kLatentPredictorPart : "predictor", file, extra.dump());
  });
  if (!a.viz.empty()) write_rgb(a.viz, pic, a.force);

  if (g.json) {
    std::cout << extra.dump(2) << "\n";
  } else {
    std::printf("predictor: %s (%d params, %.0f s training, 2 threads)\n",
                (fs::path(a.model) / file).string().c_str(), pred.parameter_count(), train_s);
    std::printf("| held-out error (normalised feature MSE) | predictor | copy last frame |\n|---|---|---|\n");
    std::printf("| 1 chunk (k=%d) | %.4f | %.4f |\n", po.frameskip, ev.one_step_mse, ev.one_step_copy_mse);
    std::printf("| 5 chunks, autoregressive | %.4f | %.4f |\n", ev.multi_step_mse, ev.multi_step_copy_mse);
    std::printf("state error of the nearest held-out frame to the 5-chunk prediction: %.4f (copy last: %.4f)\n",
                nn_err, copy_err);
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
  c->add_option("--frameskip", a->frameskip, "Actions per chunk k (default: the bundle's chunk)");
  c->add_option("--history", a->history, "Frames of context: 1 or 3");
  c->add_option("--steps", a->steps, "Optimiser steps");
  c->add_option("--batch", a->batch, "Batch size");
  c->add_option("--lr", a->lr, "Peak learning rate");
  c->add_option("--seed", a->seed, "Seed of initialisation and batch sampling");
  c->add_option("--embed", a->embed, "Transformer width");
  c->add_option("--layers", a->layers, "Transformer blocks");
  c->add_option("--threads", a->threads, "Torch threads");
  c->add_option("--features", a->features,
                "dense: the encoder's patch features (the DINO-WM baseline, predictor.pt); latent: the "
                "T x D StaMo latent (the planner's cem search, latent_predictor.pt)")
      ->check(CLI::IsMember({"dense", "latent"}));
  c->add_option("--viz", a->viz, "Write the nearest-neighbour picture (PNG) here");
  c->add_flag("--force", a->force, "Replace the bundle's predictor (and the --viz picture) if there");
  c->callback([a, &g] { run(*a, g); });
}

}  // namespace stamo::cli
