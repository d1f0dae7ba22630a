#include "stamo/models/predictor_training.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/common/timing.h"

namespace stamo {
namespace fs = std::filesystem;

std::string_view to_string(PredictorFeatures f) { return f == PredictorFeatures::kLatent ? "latent" : "dense"; }

PredictorFeatures parse_predictor_features(std::string_view name) {
  if (name == "dense") return PredictorFeatures::kDense;
  if (name == "latent") return PredictorFeatures::kLatent;
  throw std::invalid_argument("unknown predictor features '" + std::string(name) + "' (valid: dense, latent)");
}

void PredictorTrainingOptions::validate() const {
  if (history != 1 && history != 3) throw std::invalid_argument("--history must be 1 or 3, got " + std::to_string(history));
  if (steps < 1) throw std::invalid_argument("--steps must be >= 1, got " + std::to_string(steps));
  if (frameskip < 0) throw std::invalid_argument("--frameskip must be >= 1, got " + std::to_string(frameskip));
}

std::vector<FeatureEpisode> dynamics_feature_episodes(const Encoder& enc, const data::Dataset& ds,
                                                      const std::vector<int>& indices,
                                                      std::vector<data::Episode>* keep, PredictorFeatures features,
                                                      const std::function<void(int, int)>& progress) {
  std::vector<FeatureEpisode> out;
  for (size_t i = 0; i < indices.size(); ++i) {
    data::Episode ep = ds.episode(indices[i]);
    FeatureEpisode fe;
    if (features == PredictorFeatures::kLatent) {
      for (const LatentState& z : enc.encode_batch(ep.images)) fe.features.push_back(z.matrix());
    } else {
      fe.features = enc.dense_features_batch(ep.images);
    }
    fe.actions = ep.actions;
    out.push_back(std::move(fe));
    if (keep) keep->push_back(std::move(ep));
    if (progress) progress(static_cast<int>(i + 1), static_cast<int>(indices.size()));
  }
  return out;
}

cv::Mat dynamics_nn_picture(const LatentDynamics& p, const std::vector<FeatureEpisode>& feats,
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

PredictorTrainingReport train_bundle_predictor(const fs::path& dir, const fs::path& data,
                                               const PredictorTrainingOptions& a,
                                               const std::function<void(int, int)>& encode_progress,
                                               const std::function<void(int, int, double)>& train_progress) {
  a.validate();
  const bool latent = a.features == PredictorFeatures::kLatent;
  const TrainingInputs in = open_training_inputs(dir, data);
  const Manifest& m = in.manifest;
  const Encoder* enc = in.encoder.get();
  const data::Dataset& ds = *in.dataset;
  const EncoderInfo info = enc->info();
  if (!latent && (info.dense_tokens <= 0 || info.dense_dim <= 0))
    throw std::invalid_argument("the encoder of " + dir.string() + " has no dense features (dense_tokens " +
                                std::to_string(info.dense_tokens) + ")");
  if (ds.meta().action_low.size() != m.action.dim)
    throw std::invalid_argument("dataset " + data.string() + " has action dim " +
                                std::to_string(ds.meta().action_low.size()) + " but bundle " + dir.string() +
                                " has " + std::to_string(m.action.dim));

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
               data.string(), ds.train_indices().size(), ds.valid_indices().size(), po.tokens, po.feature_dim,
               po.frameskip, po.history, pred.parameter_count());
  PredictorTrainingReport r;
  const auto t0 = std::chrono::steady_clock::now();
  {
    auto train = dynamics_feature_episodes(*enc, ds, ds.train_indices(), nullptr, a.features, encode_progress);
    PredictorTrainOptions to;
    to.steps = a.steps;
    to.batch = a.batch;
    to.lr = a.lr;
    to.seed = a.seed;
    to.threads = a.threads;
    r.final_train_loss = train_predictor(pred, train, to, train_progress);
  }
  r.train_seconds = seconds_since(t0);
  std::vector<data::Episode> valid_eps;
  auto valid = dynamics_feature_episodes(*enc, ds, ds.valid_indices(), &valid_eps, a.features, encode_progress);
  r.eval = evaluate_predictor(pred, valid, 5);
  r.picture = dynamics_nn_picture(pred, valid, valid_eps, 6, 5, a.seed + 1, &r.nn_state_error, &r.copy_state_error);

  r.part = latent ? kLatentPredictorPart : "predictor";
  BundleUpdate up(dir);
  const StagedFile staged =
      up.stage(latent ? kLatentPredictorFile : kPredictorFile, [&](const fs::path& p) { pred.save(p); });
  r.file = staged.name;
  r.model = po;
  r.params = pred.parameter_count();
  const nlohmann::json extra = {{"kind", "dinowm-vit"},
                                {"features", std::string(to_string(a.features))},
                                {"tokens", po.tokens},
                                {"feature_dim", po.feature_dim},
                                {"frameskip", po.frameskip},
                                {"history", po.history},
                                {"params", pred.parameter_count()},
                                {"steps", a.steps},
                                {"seed", a.seed},
                                {"dataset", data.filename().string()},
                                {"train_seconds", r.train_seconds},
                                {"final_train_loss", r.final_train_loss},
                                {"valid_one_step_mse", r.eval.one_step_mse},
                                {"valid_one_step_copy_mse", r.eval.one_step_copy_mse},
                                {"valid_5_step_mse", r.eval.multi_step_mse},
                                {"valid_5_step_copy_mse", r.eval.multi_step_copy_mse},
                                {"valid_nn_state_error_5_step", r.nn_state_error},
                                {"valid_copy_state_error_5_step", r.copy_state_error}};
  r.extra = extra.dump();
  up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
    if (cur.encoder.id != m.encoder.id)
      throw std::runtime_error("the encoder of bundle '" + dir.string() + "' changed while training (" +
                               m.encoder.id + " -> " + cur.encoder.id + "); nothing written");
    add_part(dir, cur, r.part, r.file, r.extra);
  });
  return r;
}

}  // namespace stamo
