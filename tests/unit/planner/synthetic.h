#pragma once
// Synthetic data for the planner tests: a 2-D point that moves by its
// actions, seen through a fake encoder (a fixed random linear map of the true
// state plus Gaussian noise) standing in for a trained StaMo encoder.

#include <Eigen/Core>
#include <random>
#include <vector>

#include "stamo/models/tuples.h"

namespace stamo::testing {

struct SyntheticWorld {
  int tokens = 2, dim = 8;
  Eigen::MatrixXd map;  // (tokens*dim) x 2
  Eigen::VectorXd offset;
  double noise = 0.0;

  SyntheticWorld(int tokens_, int dim_, double noise_, uint64_t seed)
      : tokens(tokens_), dim(dim_), noise(noise_) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0, 1);
    map.resize(tokens * dim, 2);
    offset.resize(tokens * dim);
    for (Eigen::Index i = 0; i < map.size(); ++i) map.data()[i] = n01(rng);
    for (Eigen::Index i = 0; i < offset.size(); ++i) offset[i] = n01(rng);
  }

  /// `count` episodes of `length` steps: actions uniform in [-0.05, 0.05]^2
  /// (a smoothed random walk), state += action, latent = map * state + offset + noise.
  /// states_out (if not null) receives the true-state features.
  std::vector<EpisodeFeatures> episodes(int count, int length, uint64_t seed,
                                        std::vector<EpisodeFeatures>* states_out = nullptr) const {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.05, 0.05);
    std::normal_distribution<double> n01(0, 1);
    std::vector<EpisodeFeatures> out;
    for (int e = 0; e < count; ++e) {
      EpisodeFeatures ep, st;
      ep.features.resize(length, tokens * dim);
      ep.actions.resize(length, 2);
      st.features.resize(length, 2);
      Eigen::Vector2d s(u(rng) * 10, u(rng) * 10), a(u(rng), u(rng));
      for (int t = 0; t < length; ++t) {
        a = 0.5 * a + 0.5 * Eigen::Vector2d(u(rng), u(rng));
        Eigen::VectorXd z = map * s + offset;
        for (Eigen::Index i = 0; i < z.size(); ++i) z[i] += noise * n01(rng);
        ep.features.row(t) = z.transpose().cast<float>();
        st.features.row(t) = s.transpose().cast<float>();
        ep.actions.row(t) = a.transpose().cast<float>();
        s += a;
      }
      st.actions = ep.actions;
      out.push_back(std::move(ep));
      if (states_out) states_out->push_back(std::move(st));
    }
    return out;
  }
};

}  // namespace stamo::testing
