#include "stamo/models/head_training.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/models/action_head.h"
#include "stamo/models/features.h"
#include "stamo/models/forward_model.h"
#include "stamo/common/timing.h"
#include "stamo/models/mlp_head.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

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

/// Fits a head with `fit_head()`, measures it on the held-out tuples `test` (recording its test MSE on
/// the head) and fills `report`: fitting time, test MSE, MSE per action dimension.
template <class Fit>
auto fit_and_measure(Fit&& fit_head, const Tuples& test, int action_dim, HeadFitReport& report) {
  const auto t0 = std::chrono::steady_clock::now();
  auto head = fit_head();
  report.seconds = seconds_since(t0);
  const Eigen::MatrixXd pred = head->predict_rows(test.inputs);
  head->set_test_mse(mean_squared_error(pred, test.targets));
  report.test_mse = head->spec().test_mse;
  report.per_dim = per_dim_mse(pred, test.targets, action_dim);
  return head;
}

}  // namespace

void HeadTrainingOptions::validate() const {
  if (horizon < 1) throw std::invalid_argument("--horizon must be >= 1, got " + std::to_string(horizon));
  if (max_epochs < 1) throw std::invalid_argument("--max-epochs must be >= 1, got " + std::to_string(max_epochs));
  if (!(max_seconds > 0)) throw std::invalid_argument("--max-seconds must be > 0, got " + std::to_string(max_seconds));
  if (threads < 1) throw std::invalid_argument("--threads must be >= 1, got " + std::to_string(threads));
}

HeadTrainingReport train_bundle_heads(const fs::path& dir, const fs::path& data, const HeadTrainingOptions& a,
                                      const std::function<void(int, int)>& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  a.validate();
  // The fits' options, checked before any episode is encoded.
  TupleOptions to;
  to.horizon = a.horizon;
  to.with_state = a.with_state;
  to.validate();
  MlpOptions mo;
  mo.seed = a.seed;
  mo.max_epochs = a.max_epochs;
  mo.max_seconds = a.max_seconds;
  mo.threads = a.threads;
  mo.validate();
  const TrainingInputs in = open_training_inputs(dir, data, a.obs_key);
  const Manifest& m = in.manifest;
  const Encoder* enc = in.encoder.get();
  const data::Dataset& ds = *in.dataset;
  const data::DatasetMeta& meta = ds.meta();
  const int adim = static_cast<int>(ds.episode_actions(0).cols());
  if (m.action.dim > 0 && m.action.dim != adim)
    throw std::invalid_argument("dataset " + data.string() + " has " + std::to_string(adim) + "-D actions, the bundle " +
                                dir.string() + " " + std::to_string(m.action.dim) + "-D");

  // Encode every frame of the training and held-out episodes once.
  std::vector<int> episodes = ds.train_indices();
  const size_t n_train = episodes.size();
  episodes.insert(episodes.end(), ds.valid_indices().begin(), ds.valid_indices().end());
  if (n_train < 2 || episodes.size() == n_train)
    throw std::invalid_argument("dataset " + data.string() + " needs >= 2 training and >= 1 held-out episodes (has " +
                                std::to_string(n_train) + " / " + std::to_string(episodes.size() - n_train) + ")");
  std::vector<EpisodeFeatures> feats =
      std::move(extract_features(ds, episodes, enc, {FeatureKind::kLatent}, {}, progress)[FeatureKind::kLatent]);
  std::vector<EpisodeFeatures> train(feats.begin(), feats.begin() + static_cast<long>(n_train));
  std::vector<EpisodeFeatures> test(feats.begin() + static_cast<long>(n_train), feats.end());
  std::vector<int> fit_idx, val_idx;
  split_every(static_cast<int>(train.size()), 10, &fit_idx, &val_idx);
  const auto fit_eps = select(train, fit_idx), val_eps = select(train, val_idx);

  const Tuples fit = make_tuples(fit_eps, to), val = make_tuples(val_eps, to), tst = make_tuples(test, to);
  to.with_state = true;
  const Tuples fit_s = make_tuples(fit_eps, to), val_s = make_tuples(val_eps, to), tst_s = make_tuples(test, to);
  if (fit.rows() == 0 || val.rows() == 0 || tst.rows() == 0)
    throw std::invalid_argument("dataset " + data.string() + ": no tuples at horizon " + std::to_string(a.horizon) +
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

  HeadTrainingReport r;
  r.fit_tuples = fit.rows();
  r.validation_tuples = val.rows();
  r.test_tuples = tst.rows();
  r.input_dim = spec.input_dim;
  r.chunk = spec.chunk;
  r.action_dim = spec.action_dim;
  spdlog::info("train-head: {} fit / {} validation / {} held-out tuples, input {} -> {}x{}", fit.rows(),
               val.rows(), tst.rows(), spec.input_dim, spec.chunk, spec.action_dim);
  auto lin = fit_and_measure([&] { return LinearHead::fit(fit, val, spec); }, tst, adim, r.linear);
  spdlog::info("train-head: fitting the MLP head (2 x {} {}, Adam, early stopping; up to {} epochs / {:.0f} s)",
               mo.hidden, to_string(mo.activation), mo.max_epochs, mo.max_seconds);
  auto mlp = fit_and_measure([&] { return MlpHead::fit(fit, val, spec, mo); }, tst, adim, r.mlp);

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

  if (!a.dry_run) {
    // All or nothing: the three files are staged under fresh names, the manifest naming them is the
    // commit point, the files it no longer names are removed after (docs/bundle-format.md).
    BundleUpdate up(dir);
    const StagedFile lin_f = up.stage("head_linear.json", [&](const fs::path& p) { lin->save(p); });
    const StagedFile mlp_f = up.stage("head_mlp.bin", [&](const fs::path& p) { mlp->save(p); });
    const StagedFile fwd_f = up.stage("forward.json", [&](const fs::path& p) { fwd->save(p); });
    r.files = {lin_f.name, mlp_f.name, fwd_f.name};
    auto head_extra = [&](const ActionHead& h, bool is_default) {
      return nlohmann::json{{"kind", h.kind()}, {"test_mse", h.spec().test_mse},
                            {"mean_action_mse", floor}, {"chunk", a.horizon},
                            {"with_state", a.with_state}, {"default", is_default},
                            {"seed", a.seed}, {"data", data.filename().string()}}
          .dump();
    };
    try {
      up.commit([&](Manifest& cur) {  // `cur` is re-read under the bundle's lock: parts others wrote are kept
        if (cur.encoder.id != m.encoder.id)
          throw std::runtime_error("the encoder of bundle '" + dir.string() + "' changed while training (" +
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
    r.written = true;
  }

  r.linear_lambda = lin->ridge().lambda();
  r.mlp_epochs = mlp->epochs();
  r.forward_test_mse = fwd_mse;
  r.forward_motion_variance = dz_var;
  r.forward_lambda = fwd->ridge().lambda();
  r.mean_action_mse = floor;
  const Eigen::RowVectorXd mean = fit.targets.colwise().mean();
  const Eigen::MatrixXd mean_pred = mean.replicate(tst.targets.rows(), 1);
  r.mean_action_mse_per_dim = per_dim_mse(mean_pred, tst.targets, adim);
  r.default_head = best;
  r.seconds = seconds_since(t_start);
  return r;
}

}  // namespace stamo
