#pragma once

#include <Eigen/Core>
#include <vector>

#include "stamo/common/eigen_types.h"

namespace stamo {

/// A compact state: T tokens x D floats. The difference of two states is a
/// latent motion (same shape).
class LatentState {
 public:
  LatentState() = default;
  LatentState(int tokens, int dim);
  explicit LatentState(MatrixRowF tokens);

  int tokens() const { return static_cast<int>(m_.rows()); }
  int dim() const { return static_cast<int>(m_.cols()); }
  int size() const { return static_cast<int>(m_.size()); }
  bool empty() const { return m_.size() == 0; }
  const MatrixRowF& matrix() const { return m_; }
  MatrixRowF& matrix() { return m_; }
  /// All T*D values, token after token.
  Eigen::VectorXf flat() const;
  static LatentState from_flat(const Eigen::VectorXf& v, int tokens, int dim);
  bool all_finite() const;

  /// Motion from this state to `to` (to - this); shapes must match.
  LatentState motion_to(const LatentState& to) const;
  LatentState operator+(const LatentState& o) const;
  LatentState operator-(const LatentState& o) const;
  LatentState operator*(float s) const;
  /// Euclidean (Frobenius) distance.
  float distance(const LatentState& o) const;
  float norm() const;

 private:
  MatrixRowF m_;
};

/// K+1 states from a to b, evenly spaced, both endpoints included (exactly a
/// and b). Throws std::invalid_argument if K < 1 or shapes differ.
std::vector<LatentState> interpolate(const LatentState& a, const LatentState& b, int segments);

}  // namespace stamo
