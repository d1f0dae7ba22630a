#pragma once
// Synthetic world for the DINO-WM tests: a white disc on a black 64x64 image,
// moved by 2-D actions; a fake dense encoder whose patch features are the
// 8x8 area-averaged RGB of the image (N = 64 tokens x d = 3).

#include <Eigen/Core>
#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "stamo/latent/encoder.h"
#include "stamo/models/latent_dynamics.h"

namespace stamo::testing {

inline constexpr float kDiscStep = 0.05f;  ///< action bound per step (image fractions)

/// Position update of the disc world (clipped to the image).
inline Eigen::Vector2d disc_step(const Eigen::Vector2d& p, const Eigen::Vector2d& a) {
  Eigen::Vector2d c = a.cwiseMax(-kDiscStep).cwiseMin(kDiscStep);
  return (p + c).cwiseMax(0.1f).cwiseMin(0.9f);
}

/// Renders the disc at position p (fractions of the image) as RGB CV_8UC3.
inline cv::Mat disc_image(const Eigen::Vector2d& p) {
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::circle(img, cv::Point2f(p.x() * 64.f, p.y() * 64.f), 12, cv::Scalar(255, 255, 255), -1, cv::LINE_AA);
  return img;
}

/// Dense features: 8x8 grid of mean RGB in [0, 1] (row r = patch (r / 8, r % 8)).
class PooledEncoder : public Encoder {
 public:
  EncoderInfo info() const override {
    EncoderInfo i;
    i.kind = "test-pooled";
    i.tokens = 1;
    i.dim = 3;
    i.dense_tokens = 64;
    i.dense_dim = 3;
    i.hash = "pooled";
    return i;
  }
  LatentState encode(const cv::Mat& rgb) const override {
    MatrixRowF f = dense_features(rgb);
    return LatentState(MatrixRowF(f.colwise().mean()));
  }
  MatrixRowF dense_features(const cv::Mat& rgb) const override {
    if (rgb.empty() || rgb.type() != CV_8UC3) throw std::invalid_argument("PooledEncoder: bad image");
    cv::Mat small;
    cv::resize(rgb, small, cv::Size(8, 8), 0, 0, cv::INTER_AREA);
    MatrixRowF f(64, 3);
    for (int r = 0; r < 8; ++r)
      for (int c = 0; c < 8; ++c) {
        const auto& v = small.at<cv::Vec3b>(r, c);
        for (int ch = 0; ch < 3; ++ch) f(r * 8 + c, ch) = v[ch] / 255.f;
      }
    return f;
  }
};

/// Random-action episodes in the disc world, encoded by PooledEncoder.
inline std::vector<FeatureEpisode> disc_episodes(int episodes, int length, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> pos(0.15f, 0.85f), act(-kDiscStep, kDiscStep);
  PooledEncoder enc;
  std::vector<FeatureEpisode> out;
  for (int e = 0; e < episodes; ++e) {
    FeatureEpisode ep;
    ep.actions.resize(length, 2);
    Eigen::Vector2d p(pos(rng), pos(rng));
    // Piecewise-constant actions (as an expert moving towards sub-goals) plus noise.
    Eigen::Vector2d dir(act(rng), act(rng));
    for (int t = 0; t < length; ++t) {
      if (t % 6 == 0) dir = Eigen::Vector2d(act(rng), act(rng));
      ep.features.push_back(enc.dense_features(disc_image(p)));
      ep.actions.row(t) = dir.cast<float>().transpose();
      p = disc_step(p, dir);
    }
    out.push_back(std::move(ep));
  }
  return out;
}

/// Predictor options for the disc world (small, CPU-fast).
inline LatentDynamicsOptions disc_predictor_options(int frameskip = 2, int history = 1) {
  LatentDynamicsOptions o;
  o.tokens = 64;
  o.feature_dim = 3;
  o.action_dim = 2;
  o.frameskip = frameskip;
  o.history = history;
  o.embed_dim = 32;
  o.layers = 2;
  o.heads = 4;
  o.mlp_dim = 64;
  return o;
}

/// Keeps memory freed by libtorch inside the process. Every training step and
/// every batched rollout frees and re-allocates activations of 0.1-7 MB; with
/// glibc's default thresholds they are unmapped (or the heap top is trimmed)
/// and faulted in again each time, which made the fixture training 3-4x slower
/// on the shared 2-core machine (600 steps: 40 s -> 13 s, 300k -> 26k page
/// faults per 100 steps). Results are unchanged. Once per process.
inline void keep_freed_memory() {
#if defined(__GLIBC__)
  static const bool once = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // the documented maximum on 64-bit
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    return true;
  }();
  (void)once;
#endif
}

/// A predictor trained on the disc world (seeded). The default (600 steps at
/// lr 2e-3) is enough for the predictor tests (better than copying the last
/// frame), not for planning: see planning_disc_predictor.
inline LatentDynamics trained_disc_predictor(int steps = 600, int frameskip = 2, int history = 1, double lr = 2e-3) {
  keep_freed_memory();
  LatentDynamics p(disc_predictor_options(frameskip, history), 3);
  p.set_action_bounds(Eigen::VectorXf::Constant(2, -kDiscStep), Eigen::VectorXf::Constant(2, kDiscStep));
  PredictorTrainOptions t;
  t.steps = steps;
  t.batch = 32;
  t.lr = lr;
  t.seed = 5;
  t.threads = 1;
  train_predictor(p, disc_episodes(60, 30, 11), t);
  return p;
}

/// The predictor the planner tests plan with: one that has learned the disc
/// dynamics over several chunks, since CEM / GD can only be as right as the
/// model they minimise. Training has a plateau (the learned position embedding
/// must first acquire the 8x8 layout, as the pooled features carry no position;
/// a 2-D sin-cos initialisation cut the 600-step error below from 0.158 to
/// 0.045) and the default 600 steps end inside it. Measured on 10 held-out
/// episodes (normalised MSE, copy-last-frame baseline 0.245 one chunk / 1.31
/// five chunks), and the CEM test's trials (4, and 4 more starts):
///   600 steps, lr 2e-3:  0.158 / 0.99 -- for the plan that truly reaches the
///     goal the model predicts cost 0.35-0.39, CEM finds plans of predicted
///     cost 0.13-0.26 that miss: 1 of 4 (3 of 8) goals reached;
///   1500 steps, lr 3e-3: 0.021 / 0.14 -- the model's and the world's best
///     constant plan coincide: 8 of 8 goals (with four other training and data
///     seeds: 0.021-0.046 / 0.24-0.89, 8 of 8 each).
inline LatentDynamics planning_disc_predictor() { return trained_disc_predictor(1500, 2, 1, 3e-3); }

}  // namespace stamo::testing
