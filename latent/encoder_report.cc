#include "stamo/latent/encoder_report.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <stdexcept>

#include "stamo/common/text.h"
#include "stamo/latent/image_metrics.h"
#include "stamo/common/timing.h"

namespace stamo {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

/// Ridge fitted through one eigendecomposition, for many lambdas.
struct RidgeFit {
  VectorXd mu, sd, ymu;
  MatrixXd v, b;  // eigenvectors, V^T X^T Y
  VectorXd s;
  RidgeFit(const MatrixXd& x, const MatrixXd& y) {
    mu = x.colwise().mean();
    sd = ((x.rowwise() - mu.transpose()).array().square().colwise().mean()).sqrt();
    for (int i = 0; i < sd.size(); ++i)
      if (sd[i] < 1e-8) sd[i] = 1;
    ymu = y.colwise().mean();
    const MatrixXd xs = standardise(x);
    const MatrixXd g = xs.transpose() * xs;
    Eigen::SelfAdjointEigenSolver<MatrixXd> es(g);
    v = es.eigenvectors();
    s = es.eigenvalues().cwiseMax(0.0);
    b = v.transpose() * (xs.transpose() * (y.rowwise() - ymu.transpose()));
  }
  MatrixXd standardise(const MatrixXd& x) const {
    return (x.rowwise() - mu.transpose()).array().rowwise() / sd.transpose().array();
  }
  MatrixXd weights(double lambda) const {
    const VectorXd inv = (s.array() + lambda).inverse();
    return v * (inv.asDiagonal() * b);
  }
  MatrixXd predict(const MatrixXd& x, const MatrixXd& w) const {
    return (standardise(x) * w).rowwise() + ymu.transpose();
  }
};

std::vector<double> r2_per_column(const MatrixXd& y, const MatrixXd& pred) {
  std::vector<double> r2;
  for (int c = 0; c < y.cols(); ++c) {
    const double m = y.col(c).mean();
    const double sst = (y.col(c).array() - m).square().sum();
    const double sse = (y.col(c) - pred.col(c)).squaredNorm();
    r2.push_back(sst > 0 ? 1.0 - sse / sst : 0.0);
  }
  return r2;
}

MatrixXd stack(const std::vector<MatrixXd>& parts) {
  int rows = 0;
  for (const auto& p : parts) rows += static_cast<int>(p.rows());
  MatrixXd out(rows, parts.empty() ? 0 : parts.front().cols());
  int r = 0;
  for (const auto& p : parts) {
    out.middleRows(r, p.rows()) = p;
    r += static_cast<int>(p.rows());
  }
  return out;
}

/// Per-episode features, states and the horizon-k differences.
struct EpisodeData {
  MatrixXd latent, dense, pooled, state;  // rows: time
};

MatrixXd diffs(const MatrixXd& m, int k) {
  const int n = static_cast<int>(m.rows()) - k;
  if (n <= 0) return MatrixXd(0, m.cols());
  return m.bottomRows(n) - m.topRows(n);
}

}  // namespace

std::vector<std::string> default_readout_names(const std::vector<std::string>& state_names) {
  std::vector<std::string> out;
  for (const auto& n : state_names) {
    if (n.size() < 3) continue;
    const std::string tail = n.substr(n.size() - 2);
    if (tail == "_x" || tail == "_y" || tail == "_z") out.push_back(n);
  }
  return out;
}

Readout ridge_readout(const MatrixXd& x_train, const MatrixXd& y_train, const std::vector<int>& groups,
                      const MatrixXd& x_valid, const MatrixXd& y_valid, uint64_t seed) {
  if (x_train.rows() != y_train.rows() || static_cast<size_t>(x_train.rows()) != groups.size() ||
      x_valid.rows() != y_valid.rows() || x_train.cols() != x_valid.cols() || x_train.rows() < 4)
    throw std::invalid_argument("ridge_readout: inconsistent shapes (train " + std::to_string(x_train.rows()) +
                                "x" + std::to_string(x_train.cols()) + ", valid " + std::to_string(x_valid.rows()) +
                                "x" + std::to_string(x_valid.cols()) + ")");
  // lambda split: 20% of the groups
  std::vector<int> ids(groups.begin(), groups.end());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::mt19937_64 rng(seed);
  std::shuffle(ids.begin(), ids.end(), rng);
  const std::set<int> held(ids.begin(), ids.begin() + std::max<size_t>(1, ids.size() / 5));
  std::vector<int> fit_rows, val_rows;
  for (size_t i = 0; i < groups.size(); ++i) (held.count(groups[i]) ? val_rows : fit_rows).push_back(int(i));
  if (fit_rows.empty()) fit_rows = val_rows;
  auto rows = [](const MatrixXd& m, const std::vector<int>& r) {
    MatrixXd out(r.size(), m.cols());
    for (size_t i = 0; i < r.size(); ++i) out.row(long(i)) = m.row(r[i]);
    return out;
  };
  const MatrixXd xf = rows(x_train, fit_rows), yf = rows(y_train, fit_rows);
  const MatrixXd xv = rows(x_train, val_rows), yv = rows(y_train, val_rows);
  double best_lambda = 1, best_err = 1e300;
  {
    RidgeFit fit(xf, yf);
    for (int e = -6; e <= 2; ++e) {
      const double lambda = double(xf.rows()) * std::pow(10.0, e);
      const auto r2 = r2_per_column(yv, fit.predict(xv, fit.weights(lambda)));
      double err = 0;
      for (double v : r2) err += 1 - v;
      if (err < best_err) best_err = err, best_lambda = lambda / double(xf.rows());
    }
  }
  RidgeFit fit(x_train, y_train);
  const double lambda = best_lambda * double(x_train.rows());
  Readout out;
  out.r2 = r2_per_column(y_valid, fit.predict(x_valid, fit.weights(lambda)));
  out.lambda = lambda;
  out.feature_dim = static_cast<int>(x_train.cols());
  out.train_samples = static_cast<int>(x_train.rows());
  out.valid_samples = static_cast<int>(x_valid.rows());
  if (!out.r2.empty()) {
    out.mean_r2 = std::accumulate(out.r2.begin(), out.r2.end(), 0.0) / double(out.r2.size());
    out.min_r2 = *std::min_element(out.r2.begin(), out.r2.end());
  }
  return out;
}

std::string_view to_string(ForegroundBackground b) {
  switch (b) {
    case ForegroundBackground::kDataset: return "dataset";
    case ForegroundBackground::kEpisode: return "episode";
  }
  return "unknown";
}

ForegroundBackground parse_foreground_background(std::string_view name) {
  if (name == "dataset") return ForegroundBackground::kDataset;
  if (name == "episode") return ForegroundBackground::kEpisode;
  throw std::invalid_argument("unknown background '" + escape_for_message(name, 64) + "' (dataset, episode)");
}

void EncoderReportOptions::validate() const {
  if (max_train_episodes < 1)
    throw std::invalid_argument("encoder-report: max_train_episodes must be >= 1, got " + std::to_string(max_train_episodes));
  if (max_valid_episodes < 1)
    throw std::invalid_argument("encoder-report: max_valid_episodes must be >= 1, got " + std::to_string(max_valid_episodes));
  if (horizons.empty()) throw std::invalid_argument("encoder-report: horizons must not be empty");
  for (int k : horizons)
    if (k < 1) throw std::invalid_argument("encoder-report: every horizon must be >= 1, got " + std::to_string(k));
  if (!(fg_threshold >= 0 && fg_threshold <= 1))
    throw std::invalid_argument("encoder-report: fg_threshold must be in [0, 1], got " + std::to_string(fg_threshold));
  if (background != ForegroundBackground::kDataset && background != ForegroundBackground::kEpisode)
    throw std::invalid_argument("encoder-report: background must be dataset or episode, got " +
                                std::to_string(static_cast<int>(background)));
}

EncoderReport encoder_report(const StamoEncoder& encoder, const data::Dataset& dataset,
                             const EncoderReportOptions& o, const std::function<void(const std::string&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  o.validate();
  EncoderReport rep;
  rep.background = o.background;
  rep.dataset = dataset.path().string();
  rep.env = dataset.meta().env;
  const EncoderInfo info = encoder.info();
  rep.encoder_hash = info.hash;
  rep.tokens = info.tokens;
  rep.dim = info.dim;

  // readout coordinates
  const auto& names = dataset.meta().state_names;
  std::vector<std::string> want = o.state_names.empty() ? default_readout_names(names) : o.state_names;
  std::vector<int> cols;
  for (const auto& w : want) {
    auto it = std::find(names.begin(), names.end(), w);
    if (it == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ",") + n;
      throw std::invalid_argument("encoder-report: state '" + w + "' is not in " + dataset.path().string() +
                                  " (known: " + known + ")");
    }
    cols.push_back(static_cast<int>(it - names.begin()));
  }
  if (cols.empty()) throw std::invalid_argument("encoder-report: no state coordinates to read out in " + rep.dataset);

  std::vector<int> train(dataset.train_indices()), valid(dataset.valid_indices());
  if (static_cast<int>(train.size()) > o.max_train_episodes) train.resize(size_t(o.max_train_episodes));
  if (static_cast<int>(valid.size()) > o.max_valid_episodes) valid.resize(size_t(o.max_valid_episodes));
  if (train.empty() || valid.empty())
    throw std::invalid_argument("encoder-report: " + rep.dataset + " needs train and held-out episodes (has " +
                                std::to_string(train.size()) + " / " + std::to_string(valid.size()) + ")");
  rep.train_episodes = static_cast<int>(train.size());
  rep.valid_episodes = static_cast<int>(valid.size());

  const int size = info.width;
  auto featurise = [&](const data::Episode& ep) {
    EpisodeData d;
    std::vector<cv::Mat> imgs;
    for (const auto& im : ep.images) {
      if (im.cols != size || im.rows != size) {
        cv::Mat r;
        cv::resize(im, r, cv::Size(size, size), 0, 0, cv::INTER_AREA);
        imgs.push_back(r);
      } else {
        imgs.push_back(im);
      }
    }
    const int t = static_cast<int>(imgs.size());
    const auto z = encoder.encode_batch(imgs);
    const auto f = encoder.dense_features_batch(imgs);
    const int g = encoder.options().grid, fd = encoder.options().feature_dim, pg = std::max(1, g / 2);
    d.latent.resize(t, info.tokens * info.dim);
    d.dense.resize(t, pg * pg * fd);
    d.pooled.resize(t, 8 * 8 * 3);
    d.state.resize(t, long(cols.size()));
    for (int i = 0; i < t; ++i) {
      d.latent.row(i) = z[size_t(i)].flat().cast<double>().transpose();
      // dense features average-pooled 2x2 (g x g -> g/2 x g/2 patches) to keep ridge tractable
      const MatrixRowF& fm = f[size_t(i)];
      Eigen::VectorXd pooled = Eigen::VectorXd::Zero(pg * pg * fd);
      for (int r = 0; r < g; ++r)
        for (int c = 0; c < g; ++c) {
          const int cell = std::min(pg - 1, r * pg / g) * pg + std::min(pg - 1, c * pg / g);
          pooled.segment(cell * fd, fd) += fm.row(r * g + c).cast<double>().transpose();
        }
      d.dense.row(i) = pooled.transpose() / double((g / pg) * (g / pg));
      cv::Mat p;
      cv::resize(imgs[size_t(i)], p, cv::Size(8, 8), 0, 0, cv::INTER_AREA);
      for (int k = 0; k < 64 * 3; ++k) d.pooled(i, k) = p.data[k] / 255.0;
      for (size_t c = 0; c < cols.size(); ++c) d.state(i, long(c)) = ep.states(i, cols[c]);
    }
    return std::make_pair(d, imgs);
  };

  std::vector<EpisodeData> tr, va;
  std::vector<cv::Mat> bg_frames;
  for (size_t e = 0; e < train.size(); ++e) {
    if (e % 20 == 0) say("train episodes " + std::to_string(e) + "/" + std::to_string(train.size()));
    auto [d, imgs] = featurise(dataset.episode(train[e]));
    for (size_t i = 0; i < imgs.size(); i += 4) bg_frames.push_back(imgs[i]);
    tr.push_back(std::move(d));
  }
  const cv::Mat background = estimate_background(bg_frames, 1000, o.seed);
  bg_frames.clear();

  SquaredError whole, fg;
  double ssim_sum = 0, fg_pixels = 0, all_pixels = 0;
  for (size_t e = 0; e < valid.size(); ++e) {
    if (e % 10 == 0) say("held-out episodes " + std::to_string(e) + "/" + std::to_string(valid.size()));
    auto [d, imgs] = featurise(dataset.episode(valid[e]));
    std::vector<LatentState> zs;
    for (int i = 0; i < d.latent.rows(); ++i)
      zs.push_back(LatentState::from_flat(d.latent.row(i).transpose().cast<float>(), info.tokens, info.dim));
    const auto rec = encoder.decode_batch(zs);
    const cv::Mat ep_background =
        o.background == ForegroundBackground::kEpisode ? estimate_background(imgs, 1000, o.seed + e) : background;
    for (size_t i = 0; i < imgs.size(); ++i) {
      whole += squared_error(imgs[i], rec[i]);
      const cv::Mat m = foreground_mask(imgs[i], ep_background, o.fg_threshold);
      fg += squared_error(imgs[i], rec[i], m);
      fg_pixels += cv::countNonZero(m);
      all_pixels += m.total();
      ssim_sum += ssim(imgs[i], rec[i]);
      ++rep.valid_frames;
    }
    va.push_back(std::move(d));
  }
  rep.psnr = whole.psnr();
  rep.fg_psnr = fg.psnr();
  rep.ssim = rep.valid_frames ? ssim_sum / rep.valid_frames : 0;
  rep.fg_fraction = all_pixels > 0 ? fg_pixels / all_pixels : 0;

  // drop coordinates that hardly vary (e.g. a cube's height on a table)
  const MatrixXd all_states = [&] {
    std::vector<MatrixXd> p;
    for (const auto& d : tr) p.push_back(d.state);
    return stack(p);
  }();
  const VectorXd mu = all_states.colwise().mean();
  const VectorXd sd = ((all_states.rowwise() - mu.transpose()).array().square().colwise().mean()).sqrt();
  std::vector<int> keep;
  std::vector<std::string> keep_names;
  for (int c = 0; c < sd.size(); ++c)
    if (sd[c] > 1e-3 * sd.maxCoeff() && sd[c] > 1e-9) keep.push_back(c), keep_names.push_back(want[size_t(c)]);
  auto pick = [&](const MatrixXd& m) {
    MatrixXd out(m.rows(), long(keep.size()));
    for (size_t i = 0; i < keep.size(); ++i) out.col(long(i)) = m.col(keep[i]);
    return out;
  };

  const std::vector<std::pair<std::string, MatrixXd EpisodeData::*>> kinds = {
      {"latent", &EpisodeData::latent}, {"dense", &EpisodeData::dense}, {"pooled_pixels", &EpisodeData::pooled}};
  for (const auto& [kind, member] : kinds) {
    say("ridge readouts: " + kind);
    FeatureReadouts fr;
    fr.features = kind;
    const int fdim = static_cast<int>((tr.front().*member).cols());
    fr.description = kind == "latent" ? std::to_string(info.tokens) + "x" + std::to_string(info.dim) + " latent"
                     : kind == "dense"
                         ? "backbone patch features, 2x2 average-pooled (" + std::to_string(fdim) + " dims)"
                         : "8x8 area-pooled RGB pixels (192 dims)";
    for (int k : std::vector<int>{0}) {
      (void)k;
      std::vector<MatrixXd> xt, yt, xv, yv;
      std::vector<int> groups;
      for (size_t e = 0; e < tr.size(); ++e) {
        xt.push_back(tr[e].*member);
        yt.push_back(pick(tr[e].state));
        groups.insert(groups.end(), size_t(tr[e].state.rows()), int(e));
      }
      for (const auto& d : va) xv.push_back(d.*member), yv.push_back(pick(d.state));
      fr.state = ridge_readout(stack(xt), stack(yt), groups, stack(xv), stack(yv), o.seed);
      fr.state.names = keep_names;
    }
    for (int k : o.horizons) {
      std::vector<MatrixXd> xt, yt, xv, yv;
      std::vector<int> groups;
      for (size_t e = 0; e < tr.size(); ++e) {
        xt.push_back(diffs(tr[e].*member, k));
        yt.push_back(diffs(pick(tr[e].state), k));
        groups.insert(groups.end(), size_t(xt.back().rows()), int(e));
      }
      for (const auto& d : va) xv.push_back(diffs(d.*member, k)), yv.push_back(diffs(pick(d.state), k));
      Readout r = ridge_readout(stack(xt), stack(yt), groups, stack(xv), stack(yv), o.seed);
      r.names = keep_names;
      fr.motion[k] = r;
    }
    rep.readouts.push_back(std::move(fr));
  }
  rep.seconds = seconds_since(t0);
  return rep;
}

}  // namespace stamo
