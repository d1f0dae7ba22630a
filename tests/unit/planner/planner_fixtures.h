#pragma once
// Synthetic latents for planner tests: a 2-D "wall" world embedded in T x D
// latents by a fixed orthonormal map, so distances are preserved.

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/path/manifold.h"

namespace stamo::testing {

/// Maps 2-D points into 2 x 4 latents (an isometry into R^8 plus an offset).
class Embedding {
 public:
  explicit Embedding(unsigned seed = 7) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n;
    Eigen::MatrixXd a(8, 8);
    for (int i = 0; i < a.size(); ++i) a(i) = n(rng);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    q_ = (qr.householderQ() * Eigen::MatrixXd::Identity(8, 2)).cast<float>();
    offset_ = Eigen::VectorXf::Constant(8, 0.3f);
  }
  LatentState operator()(double x, double y) const {
    Eigen::VectorXf v = q_ * Eigen::Vector2f(static_cast<float>(x), static_cast<float>(y)) + offset_;
    return LatentState::from_flat(v, 2, 4);
  }
  /// Inverse on the plane (least squares).
  Eigen::Vector2d inverse(const LatentState& z) const {
    return (q_.transpose() * (z.flat() - offset_)).cast<double>();
  }

 private:
  Eigen::MatrixXf q_;
  Eigen::VectorXf offset_;
};

/// Whether a 2-D point is in free space of the wall world: the unit square
/// minus a wall x in [0.4, 0.6] that has a gap at y >= 0.8.
inline bool wall_free(double x, double y) {
  if (x < 0 || x > 1 || y < 0 || y > 1) return false;
  return !(x > 0.4 && x < 0.6 && y < 0.8);
}

/// The physical wall of the point world: thinner and lower than the data's
/// hole (data keep a clearance from obstacles, as an agent of some radius does),
/// so paths within the manifold's validity margin are collision-free.
inline bool physically_free(double x, double y) {
  if (x < -0.05 || x > 1.05 || y < -0.05 || y > 1.05) return false;
  return !(x > 0.46 && x < 0.54 && y < 0.74);
}

/// Grid samples (spacing 0.02) of the free space, embedded.
inline std::vector<LatentState> wall_latents(const Embedding& e) {
  std::vector<LatentState> out;
  for (int i = 0; i <= 50; ++i)
    for (int j = 0; j <= 50; ++j) {
      const double x = i * 0.02, y = j * 0.02;
      if (wall_free(x, y)) out.push_back(e(x, y));
    }
  return out;
}

/// The manifold of wall_latents (seed 3, default options, chunk 4, motion length 0.05).
inline LatentManifold wall_manifold(const Embedding& e) {
  std::mt19937_64 rng(3);
  return LatentManifold::build(wall_latents(e), ManifoldOptions{}, rng, 4, 0.05);
}

}  // namespace stamo::testing
