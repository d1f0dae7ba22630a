#include "stamo/models/tuples.h"

#include <algorithm>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

namespace stamo {

void TupleOptions::validate() const {
  if (horizon < 1) throw std::invalid_argument("TupleOptions: horizon must be >= 1, got " + std::to_string(horizon));
  if (stride < 1) throw std::invalid_argument("TupleOptions: stride must be >= 1, got " + std::to_string(stride));
  if (max_tuples < 0)
    throw std::invalid_argument("TupleOptions: max_tuples must be >= 0 (0: all), got " + std::to_string(max_tuples));
}

Tuples make_tuples(const std::vector<EpisodeFeatures>& episodes, const TupleOptions& options) {
  options.validate();
  const int k = options.horizon;
  Eigen::Index f = -1, a = -1;
  long total = 0;
  for (size_t e = 0; e < episodes.size(); ++e) {
    const auto& ep = episodes[e];
    if (ep.features.rows() != ep.actions.rows())
      throw std::invalid_argument("tuples: episode " + std::to_string(e) + " has " +
                                  std::to_string(ep.features.rows()) + " feature rows but " +
                                  std::to_string(ep.actions.rows()) + " action rows");
    if (ep.features.rows() == 0) continue;
    if (f < 0) {
      f = ep.features.cols();
      a = ep.actions.cols();
    }
    if (ep.features.cols() != f || ep.actions.cols() != a)
      throw std::invalid_argument("tuples: episode " + std::to_string(e) + " has " +
                                  std::to_string(ep.features.cols()) + " features / " +
                                  std::to_string(ep.actions.cols()) + " action dims, expected " +
                                  std::to_string(f) + " / " + std::to_string(a));
    const int t = ep.length();
    if (t - 1 - k >= 0) total += (t - 1 - k) / options.stride + 1;
  }
  Tuples out;
  if (f < 0 || total == 0) return out;
  const Eigen::Index in_dim = options.with_state ? 2 * f : f;
  std::vector<std::pair<int, int>> idx;
  idx.reserve(static_cast<size_t>(total));
  for (size_t e = 0; e < episodes.size(); ++e)
    for (int n = 0; n + k <= episodes[e].length() - 1; n += options.stride)
      idx.emplace_back(static_cast<int>(e), n);
  if (options.max_tuples > 0 && static_cast<long>(idx.size()) > options.max_tuples) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(static_cast<size_t>(options.max_tuples));
    std::sort(idx.begin(), idx.end());
  }
  const auto n_rows = static_cast<Eigen::Index>(idx.size());
  out.inputs.resize(n_rows, in_dim);
  out.targets.resize(n_rows, k * a);
  out.episode.reserve(idx.size());
  out.start.reserve(idx.size());
  for (Eigen::Index r = 0; r < n_rows; ++r) {
    const auto [e, n] = idx[static_cast<size_t>(r)];
    const auto& ep = episodes[static_cast<size_t>(e)];
    out.inputs.row(r).head(f) = (ep.features.row(n + k) - ep.features.row(n)).cast<double>();
    if (options.with_state) out.inputs.row(r).tail(f) = ep.features.row(n).cast<double>();
    for (int s = 0; s < k; ++s)
      out.targets.row(r).segment(s * a, a) = ep.actions.row(n + s).cast<double>();
    out.episode.push_back(e);
    out.start.push_back(n);
  }
  return out;
}

Eigen::VectorXd head_input(const LatentState& z, const LatentState& dz, bool with_state) {
  const Eigen::VectorXd m = dz.flat().cast<double>();
  if (!with_state) return m;
  if (z.size() != dz.size())
    throw std::invalid_argument("head_input: state has " + std::to_string(z.size()) +
                                " values but the motion " + std::to_string(dz.size()));
  Eigen::VectorXd x(2 * m.size());
  x << m, z.flat().cast<double>();
  return x;
}

void split_every(int count, int every, std::vector<int>* fit, std::vector<int>* val) {
  if (every < 2) throw std::invalid_argument("split_every: every must be >= 2, got " + std::to_string(every));
  fit->clear();
  val->clear();
  for (int i = 0; i < count; ++i) ((i % every) == every - 1 ? val : fit)->push_back(i);
  if (val->empty() && fit->size() >= 2) {
    val->push_back(fit->back());
    fit->pop_back();
  }
}

std::vector<EpisodeFeatures> select(const std::vector<EpisodeFeatures>& episodes,
                                    const std::vector<int>& positions) {
  std::vector<EpisodeFeatures> out;
  out.reserve(positions.size());
  for (int p : positions) out.push_back(episodes.at(static_cast<size_t>(p)));
  return out;
}

}  // namespace stamo
