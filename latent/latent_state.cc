#include "stamo/latent/latent_state.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace stamo {
namespace {

std::string shape_str(const LatentState& s) {
  return std::to_string(s.tokens()) + "x" + std::to_string(s.dim());
}

void require_same_shape(const LatentState& a, const LatentState& b, const char* what) {
  if (a.tokens() != b.tokens() || a.dim() != b.dim())
    throw std::invalid_argument(std::string(what) + ": latent shapes differ (" + shape_str(a) +
                                " vs " + shape_str(b) + ")");
}

}  // namespace

LatentState::LatentState(int tokens, int dim) {
  if (tokens < 0 || dim < 0)
    throw std::invalid_argument("LatentState: negative shape " + std::to_string(tokens) + "x" +
                                std::to_string(dim));
  m_ = MatrixRowF::Zero(tokens, dim);
}

LatentState::LatentState(MatrixRowF tokens) : m_(std::move(tokens)) {}

Eigen::VectorXf LatentState::flat() const {
  Eigen::VectorXf v(m_.size());
  // Row-major storage: the raw buffer is already token after token.
  std::copy(m_.data(), m_.data() + m_.size(), v.data());
  return v;
}

LatentState LatentState::from_flat(const Eigen::VectorXf& v, int tokens, int dim) {
  if (tokens < 0 || dim < 0 || static_cast<long>(tokens) * dim != v.size())
    throw std::invalid_argument("LatentState::from_flat: " + std::to_string(v.size()) +
                                " values do not fit " + std::to_string(tokens) + "x" +
                                std::to_string(dim));
  MatrixRowF m(tokens, dim);
  std::copy(v.data(), v.data() + v.size(), m.data());
  return LatentState(std::move(m));
}

bool LatentState::all_finite() const { return m_.allFinite(); }

LatentState LatentState::motion_to(const LatentState& to) const {
  require_same_shape(*this, to, "LatentState::motion_to");
  return LatentState(MatrixRowF(to.m_ - m_));
}

LatentState LatentState::operator+(const LatentState& o) const {
  require_same_shape(*this, o, "LatentState::operator+");
  return LatentState(MatrixRowF(m_ + o.m_));
}

LatentState LatentState::operator-(const LatentState& o) const {
  require_same_shape(*this, o, "LatentState::operator-");
  return LatentState(MatrixRowF(m_ - o.m_));
}

LatentState LatentState::operator*(float s) const { return LatentState(MatrixRowF(m_ * s)); }

float LatentState::distance(const LatentState& o) const {
  require_same_shape(*this, o, "LatentState::distance");
  return (m_ - o.m_).norm();
}

float LatentState::norm() const { return m_.norm(); }

std::vector<LatentState> interpolate(const LatentState& a, const LatentState& b, int segments) {
  if (segments < 1)
    throw std::invalid_argument("interpolate: segments must be >= 1, got " +
                                std::to_string(segments));
  require_same_shape(a, b, "interpolate");
  std::vector<LatentState> out;
  out.reserve(static_cast<size_t>(segments) + 1);
  out.push_back(a);
  const MatrixRowF d = b.matrix() - a.matrix();
  for (int i = 1; i < segments; ++i) {
    const float t = static_cast<float>(i) / static_cast<float>(segments);
    out.emplace_back(MatrixRowF(a.matrix() + t * d));
  }
  out.push_back(b);  // exactly b, not a + 1.0 * (b - a)
  return out;
}

}  // namespace stamo
