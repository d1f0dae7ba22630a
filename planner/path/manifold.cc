#include "stamo/path/manifold.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "stamo/common/hash.h"

namespace stamo {
namespace {

constexpr const char* kMagic = "stamo-manifold";
constexpr int kVersion = 1;

/// k-th smallest of `d2` (squared distances), as a distance.
double kth_distance(Eigen::VectorXf& d2, int k) {
  const int n = static_cast<int>(d2.size());
  const int kk = std::min(k, n) - 1;
  std::nth_element(d2.data(), d2.data() + kk, d2.data() + n);
  return std::sqrt(std::max(0.0f, d2[kk]));
}

}  // namespace

void ManifoldOptions::validate() const {
  const auto fail = [](const std::string& m) { return std::invalid_argument("ManifoldOptions: " + m); };
  if (max_points < 0) throw fail("max_points must be >= 0, got " + std::to_string(max_points));
  if (k < 1) throw fail("k must be >= 1, got " + std::to_string(k));
  if (!(quantile > 0 && quantile <= 1)) throw fail("quantile must be in (0, 1], got " + std::to_string(quantile));
  if (!(radius_scale > 0) || !std::isfinite(radius_scale))
    throw fail("radius_scale must be finite and > 0, got " + std::to_string(radius_scale));
}

LatentManifold LatentManifold::build(const std::vector<LatentState>& latents,
                                     const ManifoldOptions& options, std::mt19937_64& rng,
                                     int chunk, double motion_length) {
  options.validate();
  if (static_cast<int>(latents.size()) < options.k + 1)
    throw std::invalid_argument("LatentManifold: need at least k + 1 = " +
                                std::to_string(options.k + 1) + " latents, got " +
                                std::to_string(latents.size()));
  const int tokens = latents[0].tokens(), dim = latents[0].dim();
  std::vector<int> idx(latents.size());
  std::iota(idx.begin(), idx.end(), 0);
  if (options.max_points > 0 && static_cast<int>(idx.size()) > options.max_points) {
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(static_cast<size_t>(options.max_points));
    std::sort(idx.begin(), idx.end());
  }
  LatentManifold m;
  m.tokens_ = tokens;
  m.dim_ = dim;
  m.k_ = options.k;
  m.quantile_ = options.quantile;
  m.chunk_ = chunk;
  m.motion_length_ = motion_length;
  const int n = static_cast<int>(idx.size());
  m.points_.resize(n, static_cast<long>(tokens) * dim);
  for (int r = 0; r < n; ++r) {
    const LatentState& z = latents[static_cast<size_t>(idx[static_cast<size_t>(r)])];
    if (z.tokens() != tokens || z.dim() != dim)
      throw std::invalid_argument("LatentManifold: latent " + std::to_string(idx[r]) + " is " +
                                  std::to_string(z.tokens()) + "x" + std::to_string(z.dim()) +
                                  ", expected " + std::to_string(tokens) + "x" +
                                  std::to_string(dim));
    if (!z.all_finite())
      throw std::invalid_argument("LatentManifold: latent " + std::to_string(idx[r]) +
                                  " has a non-finite value");
    m.points_.row(r) = z.flat().transpose();
  }
  m.finish();
  if (n < options.k + 1)
    throw std::invalid_argument("LatentManifold: max_points " + std::to_string(n) +
                                " leaves fewer than k + 1 latents");

  // Leave-one-out k-NN distances, in row blocks (one matrix product each).
  std::vector<double> loo(static_cast<size_t>(n));
  constexpr int kBlock = 256;
  for (int r0 = 0; r0 < n; r0 += kBlock) {
    const int rows = std::min(kBlock, n - r0);
    MatrixRowF g = m.points_.middleRows(r0, rows) * m.points_.transpose();
    for (int i = 0; i < rows; ++i) {
      Eigen::VectorXf d2 = (m.sq_norms_.array() - 2.0f * g.row(i).transpose().array() +
                            m.sq_norms_[r0 + i]).matrix();
      d2[r0 + i] = std::numeric_limits<float>::infinity();  // leave this one out
      loo[static_cast<size_t>(r0 + i)] = kth_distance(d2, options.k);
    }
  }
  std::sort(loo.begin(), loo.end());
  const double pos = options.quantile * (n - 1);
  const auto lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, loo.size() - 1);
  const double q = loo[lo] + (pos - static_cast<double>(lo)) * (loo[hi] - loo[lo]);
  m.radius_ = q * options.radius_scale;
  return m;
}

void LatentManifold::check_dim(long n, const char* what) const {
  if (n != points_.cols())
    throw std::invalid_argument(std::string("LatentManifold::") + what + ": latent has " +
                                std::to_string(n) + " values, the manifold " +
                                std::to_string(points_.cols()) + " (" + std::to_string(tokens_) +
                                "x" + std::to_string(dim_) + ")");
}

double LatentManifold::knn_distance(const Eigen::VectorXf& z) const {
  check_dim(z.size(), "knn_distance");
  if (empty()) return std::numeric_limits<double>::infinity();
  Eigen::VectorXf d2 = (sq_norms_.array() - 2.0f * (points_ * z).array() + z.squaredNorm()).matrix();
  return kth_distance(d2, k_);
}

Eigen::VectorXd LatentManifold::knn_distances(const MatrixRowF& zs) const {
  check_dim(zs.cols(), "knn_distances");
  Eigen::VectorXd out(zs.rows());
  if (empty()) return out.setConstant(std::numeric_limits<double>::infinity());
  const MatrixRowF g = zs * points_.transpose();
  for (long i = 0; i < zs.rows(); ++i) {
    Eigen::VectorXf d2 =
        (sq_norms_.array() - 2.0f * g.row(i).transpose().array() + zs.row(i).squaredNorm()).matrix();
    out[i] = kth_distance(d2, k_);
  }
  return out;
}

std::vector<char> LatentManifold::within_radius(const MatrixRowF& zs) const {
  check_dim(zs.cols(), "within_radius");
  std::vector<char> out(static_cast<size_t>(zs.rows()), 0);
  if (empty()) return out;
  // The largest squared distance whose root (as kth_distance takes it) is <= radius_, so the count
  // below decides exactly as knn_distance(z) <= radius() does, without selecting the k-th.
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float t = static_cast<float>(radius_ * radius_);
  while (t > 0 && static_cast<double>(std::sqrt(t)) > radius_) t = std::nextafter(t, 0.0f);
  while (static_cast<double>(std::sqrt(std::nextafter(t, kInf))) <= radius_) t = std::nextafter(t, kInf);
  const int need = std::min(k_, size());
  const MatrixRowF g = zs * points_.transpose();
  const long n = points_.rows();
  for (long i = 0; i < zs.rows(); ++i) {
    const float zn = zs.row(i).squaredNorm();
    const float* gi = g.row(i).data();
    int c = 0;
    for (long j = 0; j < n; ++j)
      if (sq_norms_[j] - 2.0f * gi[j] + zn <= t && ++c >= need) {
        out[static_cast<size_t>(i)] = 1;
        break;
      }
  }
  return out;
}

double LatentManifold::nearest(const Eigen::VectorXf& z, int* index) const {
  check_dim(z.size(), "nearest");
  if (empty()) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXf d2 =
      (sq_norms_.array() - 2.0f * (points_ * z).array() + z.squaredNorm()).matrix();
  Eigen::Index i = 0;
  const float best = d2.minCoeff(&i);
  if (index) *index = static_cast<int>(i);
  return std::sqrt(std::max(0.0f, best));
}

bool LatentManifold::valid(const Eigen::VectorXf& z) const { return knn_distance(z) <= radius_; }

bool LatentManifold::segment_valid(const Eigen::VectorXf& a, const Eigen::VectorXf& b,
                                   double resolution) const {
  check_dim(a.size(), "segment_valid");
  check_dim(b.size(), "segment_valid");
  const double res = resolution > 0 ? resolution : std::max(radius_ * 0.5, 1e-9);
  return chord_valid(a, b, res);
}

bool LatentManifold::chord_valid(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution,
                                 const std::function<bool(const Eigen::VectorXf&)>& exempt,
                                 const Deadline& deadline, bool* expired) const {
  check_dim(a.size(), "chord_valid");
  check_dim(b.size(), "chord_valid");
  const long steps = chord_steps(a, b, resolution);
  if (steps < 0) return false;
  for (long first = 0; first <= steps; first += kChordBlock) {
    if (deadline.expired()) {
      if (expired) *expired = true;
      return false;
    }
    const MatrixRowF zs = chord_points(a, b, steps, first, std::min(kChordBlock, steps + 1 - first));
    const std::vector<char> in = within_radius(zs);
    for (long i = 0; i < zs.rows(); ++i)
      if (!in[static_cast<size_t>(i)] && !(exempt && exempt(zs.row(i).transpose()))) return false;
  }
  return true;
}

long chord_steps(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution) {
  const double len = (b - a).norm();
  const double steps = std::max(1.0, std::ceil(len / resolution));
  if (!std::isfinite(steps) || steps + 1 > static_cast<double>(kMaxChordPoints)) return -1;
  return static_cast<long>(steps);
}

MatrixRowF chord_points(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double resolution) {
  const long steps = chord_steps(a, b, resolution);
  if (steps < 0)
    throw std::invalid_argument("chord_points: the chord of length " + std::to_string((b - a).norm()) +
                                " needs more than " + std::to_string(kMaxChordPoints) +
                                " points at resolution " + std::to_string(resolution));
  return chord_points(a, b, steps, 0, steps + 1);
}

MatrixRowF chord_points(const Eigen::VectorXf& a, const Eigen::VectorXf& b, long steps, long first, long count) {
  MatrixRowF zs(count, a.size());
  for (long r = 0; r < count; ++r) {
    const float t = static_cast<float>(static_cast<int>(first + r)) / static_cast<float>(static_cast<int>(steps));
    zs.row(r) = (a + t * (b - a)).transpose();
  }
  return zs;
}

void LatentManifold::finish() {
  sq_norms_ = points_.rowwise().squaredNorm();
  extent_ = points_.rows() == 0
                ? 0.0
                : (points_.colwise().maxCoeff() - points_.colwise().minCoeff()).cast<double>().norm();
}

double LatentManifold::confidence(const Eigen::VectorXf& z) const {
  const double d = knn_distance(z);
  if (!(d > radius_)) return 1.0;
  return std::clamp(radius_ / d, 0.0, 1.0);
}

std::string LatentManifold::hash() const {
  uint64_t h = fnv1a64(points_.data(), sizeof(float) * static_cast<size_t>(points_.size()), kFnv1a64ShortBasis);
  const double header[3] = {radius_, static_cast<double>(k_), static_cast<double>(tokens_)};
  h = fnv1a64(header, sizeof(header), h);
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void LatentManifold::save(const std::filesystem::path& file) const {
  nlohmann::json j = {{"format", kMagic}, {"version", kVersion},     {"rows", size()},
                      {"tokens", tokens_}, {"dim", dim_},            {"k", k_},
                      {"radius", radius_}, {"quantile", quantile_},  {"chunk", chunk_},
                      {"motion_length", motion_length_},             {"hash", hash()}};
  const auto tmp = file.string() + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("LatentManifold::save: cannot write " + tmp);
    out << j.dump() << '\n';
    out.write(reinterpret_cast<const char*>(points_.data()),
              static_cast<std::streamsize>(sizeof(float) * static_cast<size_t>(points_.size())));
    if (!out) throw std::runtime_error("LatentManifold::save: write failed for " + tmp);
  }
  std::filesystem::rename(tmp, file);
}

LatentManifold LatentManifold::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("LatentManifold: cannot open " + file.string());
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error("LatentManifold: empty file " + file.string());
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const std::exception& e) {
    throw std::runtime_error("LatentManifold: bad header in " + file.string() + ": " + e.what());
  }
  if (!j.is_object() || j.value("format", "") != kMagic)
    throw std::runtime_error("LatentManifold: " + file.string() + " is not a stamo manifold file");
  LatentManifold m;
  try {
    const int rows = j.at("rows").get<int>();
    m.tokens_ = j.at("tokens").get<int>();
    m.dim_ = j.at("dim").get<int>();
    m.k_ = j.at("k").get<int>();
    m.radius_ = j.at("radius").get<double>();
    m.quantile_ = j.value("quantile", 0.95);
    m.chunk_ = j.value("chunk", 0);
    m.motion_length_ = j.value("motion_length", 0.0);
    if (rows < 0 || m.tokens_ <= 0 || m.dim_ <= 0 || m.k_ < 1)
      throw std::runtime_error("bad shape");
    m.points_.resize(rows, static_cast<long>(m.tokens_) * m.dim_);
  } catch (const std::exception& e) {
    throw std::runtime_error("LatentManifold: malformed header in " + file.string() + ": " +
                             e.what());
  }
  in.read(reinterpret_cast<char*>(m.points_.data()),
          static_cast<std::streamsize>(sizeof(float) * static_cast<size_t>(m.points_.size())));
  if (!in) throw std::runtime_error("LatentManifold: " + file.string() + " is truncated");
  m.finish();
  if (j.contains("hash") && j["hash"].get<std::string>() != m.hash())
    throw std::runtime_error("LatentManifold: content hash mismatch in " + file.string() +
                             " (header " + j["hash"].get<std::string>() + ", data " + m.hash() +
                             ")");
  return m;
}

double median_motion_length(const std::vector<std::vector<LatentState>>& episodes, int chunk) {
  if (chunk < 1) throw std::invalid_argument("median_motion_length: chunk must be >= 1, got " +
                                             std::to_string(chunk));
  std::vector<double> len;
  for (const auto& ep : episodes)
    for (size_t t = 0; t + static_cast<size_t>(chunk) < ep.size(); ++t)
      len.push_back(ep[t].distance(ep[t + static_cast<size_t>(chunk)]));
  if (len.empty()) return 0;
  auto mid = len.begin() + static_cast<long>(len.size() / 2);
  std::nth_element(len.begin(), mid, len.end());
  return *mid;
}

}  // namespace stamo
