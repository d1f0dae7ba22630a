#include "stamo/path/roadmap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <string>
#include <utility>

namespace stamo {

void RoadmapOptions::validate() const {
  if (neighbours < 1 || neighbours > 1000)
    throw std::invalid_argument("RoadmapOptions: neighbours must be in [1, 1000], got " + std::to_string(neighbours));
  if (!(resolution >= 0) || !std::isfinite(resolution))
    throw std::invalid_argument("RoadmapOptions: resolution must be finite and >= 0 (0: the manifold's radius / 2), got " +
                                std::to_string(resolution));
}

LatentRoadmap LatentRoadmap::build(const LatentManifold& m, const RoadmapOptions& options) {
  if (m.empty()) throw std::invalid_argument("LatentRoadmap: the manifold is empty");
  options.validate();
  const MatrixRowF& P = m.points();
  const int n = m.size();
  const int nb = std::min(options.neighbours, n - 1);
  const double res = options.resolution > 0 ? options.resolution : std::max(m.radius() * 0.5, 1e-9);
  const Eigen::VectorXf sq = P.rowwise().squaredNorm();

  // Candidate edges i < j: each node's nb nearest other nodes (row blocks of the Gram matrix).
  std::vector<std::pair<int, int>> cand;
  cand.reserve(static_cast<size_t>(n) * static_cast<size_t>(nb));
  constexpr int kBlock = 512;
  std::vector<int> order(static_cast<size_t>(n));
  for (int b0 = 0; b0 < n; b0 += kBlock) {
    const int rows = std::min(kBlock, n - b0);
    const MatrixRowF g = P.middleRows(b0, rows) * P.transpose();
    for (int r = 0; r < rows; ++r) {
      const int i = b0 + r;
      Eigen::VectorXf d2 = (sq.array() - 2.0f * g.row(r).transpose().array() + sq[i]).matrix();
      d2[i] = std::numeric_limits<float>::infinity();
      std::iota(order.begin(), order.end(), 0);
      // Ties broken by index, so the roadmap does not depend on the sort's implementation.
      auto closer = [&](int a, int c) { return d2[a] < d2[c] || (d2[a] == d2[c] && a < c); };
      std::nth_element(order.begin(), order.begin() + (nb - 1), order.end(), closer);
      for (int q = 0; q < nb; ++q) {
        const int j = order[static_cast<size_t>(q)];
        cand.emplace_back(std::min(i, j), std::max(i, j));
      }
    }
  }
  std::sort(cand.begin(), cand.end());
  cand.erase(std::unique(cand.begin(), cand.end()), cand.end());

  // Validity: both ends and every interior point at spacing <= res, checked in batches.
  const std::vector<char> node_ok = m.within_radius(P);
  std::vector<char> ok(cand.size(), 1);
  std::vector<double> len(cand.size());
  MatrixRowF batch(4096, P.cols());
  std::vector<size_t> owner;
  owner.reserve(4096);
  auto flush = [&](int rows) {
    if (rows == 0) return;
    const std::vector<char> in = m.within_radius(batch.topRows(rows));
    for (int r = 0; r < rows; ++r)
      if (!in[static_cast<size_t>(r)]) ok[owner[static_cast<size_t>(r)]] = 0;
    owner.clear();
  };
  int rows = 0;
  for (size_t e = 0; e < cand.size(); ++e) {
    const auto [i, j] = cand[e];
    len[e] = (P.row(i) - P.row(j)).norm();  // directly: the Gram form loses digits to cancellation
    if (!node_ok[static_cast<size_t>(i)] || !node_ok[static_cast<size_t>(j)]) {
      ok[e] = 0;
      continue;
    }
    const long steps = chord_steps(P.row(i).transpose(), P.row(j).transpose(), res);
    if (steps < 0) {  // longer than a chord check takes: rejected, as LatentManifold::chord_valid does
      ok[e] = 0;
      continue;
    }
    const MatrixRowF chord = chord_points(P.row(i).transpose(), P.row(j).transpose(), steps, 0, steps + 1);
    for (long s = 1; s + 1 < chord.rows(); ++s) {  // the interior: both ends were checked above
      if (rows == batch.rows()) flush(std::exchange(rows, 0));
      batch.row(rows++) = chord.row(s);
      owner.push_back(e);
    }
  }
  flush(rows);

  LatentRoadmap out;
  std::vector<int> degree(static_cast<size_t>(n), 0);
  for (size_t e = 0; e < cand.size(); ++e) {
    if (!ok[e]) {
      ++out.rejected_;
      continue;
    }
    ++degree[static_cast<size_t>(cand[e].first)];
    ++degree[static_cast<size_t>(cand[e].second)];
  }
  out.offsets_.assign(static_cast<size_t>(n) + 1, 0);
  for (int i = 0; i < n; ++i) out.offsets_[static_cast<size_t>(i) + 1] = out.offsets_[static_cast<size_t>(i)] + degree[static_cast<size_t>(i)];
  out.targets_.resize(static_cast<size_t>(out.offsets_.back()));
  out.lengths_.resize(out.targets_.size());
  std::vector<int> fill(out.offsets_.begin(), out.offsets_.end() - 1);
  for (size_t e = 0; e < cand.size(); ++e) {
    if (!ok[e]) continue;
    const auto [i, j] = cand[e];
    out.targets_[static_cast<size_t>(fill[static_cast<size_t>(i)])] = j;
    out.lengths_[static_cast<size_t>(fill[static_cast<size_t>(i)]++)] = len[e];
    out.targets_[static_cast<size_t>(fill[static_cast<size_t>(j)])] = i;
    out.lengths_[static_cast<size_t>(fill[static_cast<size_t>(j)]++)] = len[e];
  }
  return out;
}

int LatentRoadmap::components() const {
  const int n = nodes();
  std::vector<int> label(static_cast<size_t>(n), -1);
  int c = 0;
  std::vector<int> stack;
  for (int s = 0; s < n; ++s) {
    if (label[static_cast<size_t>(s)] >= 0) continue;
    label[static_cast<size_t>(s)] = c;
    stack.push_back(s);
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e) {
        const int j = targets_[static_cast<size_t>(e)];
        if (label[static_cast<size_t>(j)] < 0) {
          label[static_cast<size_t>(j)] = c;
          stack.push_back(j);
        }
      }
    }
    ++c;
  }
  return c;
}

int LatentRoadmap::degree(int i) const {
  if (i < 0 || i >= nodes())
    throw std::invalid_argument("LatentRoadmap: node " + std::to_string(i) + " out of range");
  return offsets_[static_cast<size_t>(i) + 1] - offsets_[static_cast<size_t>(i)];
}

std::vector<std::pair<int, double>> LatentRoadmap::neighbours(int i) const {
  if (i < 0 || i >= nodes())
    throw std::invalid_argument("LatentRoadmap: node " + std::to_string(i) + " out of range");
  std::vector<std::pair<int, double>> out;
  for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e)
    out.emplace_back(targets_[static_cast<size_t>(e)], lengths_[static_cast<size_t>(e)]);
  return out;
}

std::vector<int> LatentRoadmap::shortest_path(const std::vector<std::pair<int, double>>& sources,
                                              const std::vector<std::pair<int, double>>& targets,
                                              double* cost) const {
  const int n = nodes();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(static_cast<size_t>(n), kInf), to_end(static_cast<size_t>(n), kInf);
  std::vector<int> prev(static_cast<size_t>(n), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (const auto& [i, c] : sources) {
    if (i < 0 || i >= n) throw std::invalid_argument("LatentRoadmap: source node out of range");
    if (c < dist[static_cast<size_t>(i)]) queue.emplace(dist[static_cast<size_t>(i)] = c, i);
  }
  for (const auto& [i, c] : targets) {
    if (i < 0 || i >= n) throw std::invalid_argument("LatentRoadmap: target node out of range");
    to_end[static_cast<size_t>(i)] = std::min(to_end[static_cast<size_t>(i)], c);
  }
  double best = kInf;
  int best_node = -1;
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[static_cast<size_t>(i)]) continue;  // stale entry
    if (d >= best) break;                            // nothing left can improve on the best end
    if (d + to_end[static_cast<size_t>(i)] < best) {
      best = d + to_end[static_cast<size_t>(i)];
      best_node = i;
    }
    for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e) {
      const int j = targets_[static_cast<size_t>(e)];
      const double nd = d + lengths_[static_cast<size_t>(e)];
      if (nd < dist[static_cast<size_t>(j)]) {
        dist[static_cast<size_t>(j)] = nd;
        prev[static_cast<size_t>(j)] = i;
        queue.emplace(nd, j);
      }
    }
  }
  if (cost) *cost = best;
  std::vector<int> path;
  for (int i = best_node; i >= 0; i = prev[static_cast<size_t>(i)]) path.push_back(i);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace stamo
