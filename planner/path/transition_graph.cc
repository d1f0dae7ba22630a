#include "stamo/path/transition_graph.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>

#include "stamo/common/atomic_file.h"
#include "stamo/common/hash.h"
#include "stamo/common/json_integer.h"

namespace stamo {
namespace {

constexpr const char* kMagic = "stamo-transitions";
constexpr int kVersion = 1;
/// Caps of a loaded file (before anything is allocated from its header).
constexpr long kMaxFileNodes = 1'000'000;
constexpr long kMaxRowValues = 1 << 16;
constexpr long kMaxEdgesPerNode = 256;
constexpr size_t kMaxHeaderBytes = 4096;

struct Edge {
  int from, to;
  EdgeKind kind;
  bool operator<(const Edge& o) const {
    return std::tie(from, to, kind) < std::tie(o.from, o.to, o.kind);
  }
};

}  // namespace

void TransitionGraphOptions::validate() const {
  if (stride < 1) throw std::invalid_argument("transition graph: stride must be >= 1, got " + std::to_string(stride));
  if (!(link_scale >= 0) || !std::isfinite(link_scale))
    throw std::invalid_argument("transition graph: link_scale must be finite and >= 0, got " +
                                std::to_string(link_scale));
  if (max_links < 0 || max_links > kMaxEdgesPerNode / 2)
    throw std::invalid_argument("transition graph: max_links must be in [0, " + std::to_string(kMaxEdgesPerNode / 2) +
                                "], got " + std::to_string(max_links));
  if (max_nodes < 2 || max_nodes > kMaxFileNodes)
    throw std::invalid_argument("transition graph: max_nodes must be in [2, " + std::to_string(kMaxFileNodes) +
                                "], got " + std::to_string(max_nodes));
}

TransitionGraph TransitionGraph::build(const std::vector<std::vector<LatentState>>& episodes,
                                       const TransitionGraphOptions& options) {
  options.validate();
  TransitionGraph g;
  g.stride_ = options.stride;
  long n = 0;
  for (const auto& ep : episodes) n += (static_cast<long>(ep.size()) + options.stride - 1) / options.stride;
  if (n > options.max_nodes)
    throw std::invalid_argument("transition graph: " + std::to_string(n) + " nodes, more than max_nodes " +
                                std::to_string(options.max_nodes) + " (raise the stride)");
  if (n < 2) throw std::invalid_argument("transition graph: needs at least two frames, got " + std::to_string(n));
  const LatentState* first = nullptr;
  for (const auto& ep : episodes)
    if (!ep.empty()) {
      first = &ep.front();
      break;
    }
  g.tokens_ = first->tokens();
  g.dim_ = first->dim();
  const long cols = static_cast<long>(g.tokens_) * g.dim_;
  g.points_.resize(n, cols);
  g.episode_.reserve(static_cast<size_t>(n));
  g.frame_.reserve(static_cast<size_t>(n));
  std::vector<Edge> edges;
  long row = 0;
  for (size_t e = 0; e < episodes.size(); ++e) {
    const auto& ep = episodes[e];
    for (size_t f = 0; f < ep.size(); f += static_cast<size_t>(options.stride)) {
      const LatentState& z = ep[f];
      if (z.tokens() != g.tokens_ || z.dim() != g.dim_)
        throw std::invalid_argument("transition graph: episode " + std::to_string(e) + " frame " + std::to_string(f) +
                                    " has another latent shape");
      if (!z.all_finite())
        throw std::invalid_argument("transition graph: episode " + std::to_string(e) + " frame " + std::to_string(f) +
                                    " has a non-finite value");
      g.points_.row(row) = Eigen::Map<const Eigen::RowVectorXf>(z.matrix().data(), cols);
      if (f > 0) edges.push_back({static_cast<int>(row - 1), static_cast<int>(row), EdgeKind::kTransition});
      g.episode_.push_back(static_cast<int>(e));
      g.frame_.push_back(static_cast<int>(f));
      ++row;
    }
  }
  if (edges.empty()) throw std::invalid_argument("transition graph: no episode has two frames");
  std::vector<float> steps;
  steps.reserve(edges.size());
  for (const Edge& ed : edges) steps.push_back((g.points_.row(ed.from) - g.points_.row(ed.to)).norm());
  std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
  g.step_length_ = steps[steps.size() / 2];
  g.link_radius_ = options.link_scale * g.step_length_;

  // Links: each node's nearest other nodes within the radius (at most max_links), both directions.
  // The Gram form only preselects (with a margin); the radius test uses the direct distance, so the
  // graph does not depend on the matrix product's rounding.
  if (g.link_radius_ > 0 && options.max_links > 0) {
    const Eigen::VectorXf sq = g.points_.rowwise().squaredNorm();
    const double pre = g.link_radius_ * 1.01 + 1e-6;
    const float pre2 = static_cast<float>(pre * pre);
    constexpr int kBlock = 512;
    std::vector<std::pair<float, int>> cand;
    for (long b0 = 0; b0 < n; b0 += kBlock) {
      const long rows = std::min<long>(kBlock, n - b0);
      const MatrixRowF gram = g.points_.middleRows(b0, rows) * g.points_.transpose();
      for (long r = 0; r < rows; ++r) {
        const long i = b0 + r;
        cand.clear();
        for (long j = 0; j < n; ++j) {
          if (j == i) continue;
          const float d2 = sq[i] + sq[j] - 2.0f * gram(r, j);
          if (d2 > pre2) continue;
          const float d = (g.points_.row(i) - g.points_.row(j)).norm();
          if (d <= g.link_radius_) cand.emplace_back(d, static_cast<int>(j));
        }
        const size_t keep = std::min(cand.size(), static_cast<size_t>(options.max_links));
        std::partial_sort(cand.begin(), cand.begin() + static_cast<long>(keep), cand.end());
        for (size_t q = 0; q < keep; ++q) {
          edges.push_back({static_cast<int>(i), cand[q].second, EdgeKind::kLink});
          edges.push_back({cand[q].second, static_cast<int>(i), EdgeKind::kLink});
        }
      }
    }
  }
  // One edge per ordered pair; a recorded transition wins over a link between the same nodes.
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end(),
                          [](const Edge& a, const Edge& b) { return a.from == b.from && a.to == b.to; }),
              edges.end());
  g.offsets_.assign(static_cast<size_t>(n) + 1, 0);
  for (const Edge& ed : edges) {
    ++g.offsets_[static_cast<size_t>(ed.from) + 1];
    g.targets_.push_back(ed.to);
    g.kinds_.push_back(ed.kind);
    if (ed.kind == EdgeKind::kTransition) ++g.transitions_;
  }
  for (size_t i = 1; i < g.offsets_.size(); ++i) g.offsets_[i] += g.offsets_[i - 1];
  g.finish();
  return g;
}

void TransitionGraph::finish() {
  sq_norms_ = points_.rowwise().squaredNorm();
  lengths_.resize(targets_.size());
  for (int i = 0; i < nodes(); ++i)
    for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e)
      lengths_[static_cast<size_t>(e)] = (points_.row(i) - points_.row(targets_[static_cast<size_t>(e)])).norm();
}

std::vector<std::pair<int, EdgeKind>> TransitionGraph::out_edges(int i) const {
  if (i < 0 || i >= nodes()) throw std::invalid_argument("TransitionGraph::out_edges: node " + std::to_string(i) + " out of range");
  std::vector<std::pair<int, EdgeKind>> out;
  for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e)
    out.emplace_back(targets_[static_cast<size_t>(e)], kinds_[static_cast<size_t>(e)]);
  return out;
}

std::string TransitionGraph::hash() const {
  uint64_t h = fnv1a64(points_.data(), sizeof(float) * static_cast<size_t>(points_.size()));
  h = fnv1a64(targets_.data(), sizeof(int) * targets_.size(), h);
  h = fnv1a64(offsets_.data(), sizeof(int) * offsets_.size(), h);
  h = fnv1a64(kinds_.data(), kinds_.size(), h);
  const double header[3] = {link_radius_, static_cast<double>(stride_), static_cast<double>(tokens_)};
  h = fnv1a64(header, sizeof(header), h);
  return hash_hex(h);
}

std::vector<std::pair<int, double>> TransitionGraph::nearest(const Eigen::VectorXf& z, int count) const {
  const int n = nodes();
  std::vector<std::pair<double, int>> d(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) d[static_cast<size_t>(i)] = {(points_.row(i).transpose() - z).norm(), i};
  const int keep = std::min(count, n);
  std::partial_sort(d.begin(), d.begin() + keep, d.end());  // ties by index: deterministic
  std::vector<std::pair<int, double>> out;
  for (int q = 0; q < keep; ++q) out.emplace_back(d[static_cast<size_t>(q)].second, d[static_cast<size_t>(q)].first);
  return out;
}

GraphPath TransitionGraph::shortest_path(const Eigen::VectorXf& z0, const Eigen::VectorXf& zg, int join) const {
  if (join < 1) throw std::invalid_argument("TransitionGraph::shortest_path: join must be >= 1, got " + std::to_string(join));
  if (z0.size() != points_.cols() || zg.size() != points_.cols())
    throw std::invalid_argument("TransitionGraph::shortest_path: latents of " + std::to_string(z0.size()) + " and " +
                                std::to_string(zg.size()) + " values, the graph's have " +
                                std::to_string(points_.cols()));
  GraphPath out;
  if (empty()) {
    out.message = "the transition graph is empty";
    return out;
  }
  const int n = nodes();
  const auto starts = nearest(z0, join);
  std::vector<double> goal_cost(static_cast<size_t>(n), -1);
  for (const auto& [node, c] : nearest(zg, join)) goal_cost[static_cast<size_t>(node)] = c;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(static_cast<size_t>(n), kInf);
  std::vector<int> prev(static_cast<size_t>(n), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (const auto& [node, c] : starts)
    if (c < dist[static_cast<size_t>(node)]) {
      dist[static_cast<size_t>(node)] = c;
      queue.emplace(c, node);
    }
  double best = kInf;
  int best_node = -1;
  while (!queue.empty()) {
    const auto [d, u] = queue.top();
    queue.pop();
    if (d > dist[static_cast<size_t>(u)]) continue;
    if (d >= best) break;
    if (const double gc = goal_cost[static_cast<size_t>(u)]; gc >= 0 && d + gc < best) {
      best = d + gc;
      best_node = u;
    }
    for (int e = offsets_[static_cast<size_t>(u)]; e < offsets_[static_cast<size_t>(u) + 1]; ++e) {
      const int v = targets_[static_cast<size_t>(e)];
      const double nd = d + lengths_[static_cast<size_t>(e)];
      if (nd < dist[static_cast<size_t>(v)]) {
        dist[static_cast<size_t>(v)] = nd;
        prev[static_cast<size_t>(v)] = u;
        queue.emplace(nd, v);
      }
    }
  }
  if (best_node < 0) {
    out.message = "no node near the goal is reachable in the transition graph from a node near the start";
    return out;
  }
  for (int v = best_node; v >= 0; v = prev[static_cast<size_t>(v)]) out.nodes.push_back(v);
  std::reverse(out.nodes.begin(), out.nodes.end());
  for (size_t i = 0; i + 1 < out.nodes.size(); ++i) {
    const int u = out.nodes[i], v = out.nodes[i + 1];
    for (int e = offsets_[static_cast<size_t>(u)]; e < offsets_[static_cast<size_t>(u) + 1]; ++e)
      if (targets_[static_cast<size_t>(e)] == v) {
        if (kinds_[static_cast<size_t>(e)] == EdgeKind::kTransition) {
          ++out.transitions;
        } else {
          ++out.links;
          out.link_length += lengths_[static_cast<size_t>(e)];
        }
        break;
      }
  }
  out.found = true;
  out.cost = best;
  return out;
}

void TransitionGraph::save(const std::filesystem::path& file) const {
  const nlohmann::json j = {{"format", kMagic},
                            {"version", kVersion},
                            {"nodes", nodes()},
                            {"tokens", tokens_},
                            {"dim", dim_},
                            {"stride", stride_},
                            {"edges", edges()},
                            {"step_length", step_length_},
                            {"link_radius", link_radius_},
                            {"hash", hash()}};
  std::string bytes = j.dump() + "\n";
  auto put = [&bytes](const void* p, size_t size) { bytes.append(static_cast<const char*>(p), size); };
  put(points_.data(), sizeof(float) * static_cast<size_t>(points_.size()));
  put(episode_.data(), sizeof(int) * episode_.size());
  put(frame_.data(), sizeof(int) * frame_.size());
  for (int i = 0; i < nodes(); ++i)
    for (int e = offsets_[static_cast<size_t>(i)]; e < offsets_[static_cast<size_t>(i) + 1]; ++e) {
      const int32_t triple[3] = {i, targets_[static_cast<size_t>(e)], static_cast<int32_t>(kinds_[static_cast<size_t>(e)])};
      put(triple, sizeof(triple));
    }
  AtomicWriteOptions replace;
  replace.force = true;
  write_file_atomic(file, bytes, replace);
}

TransitionGraph TransitionGraph::load(const std::filesystem::path& file) {
  const std::string where = "transition graph " + file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(where + ": cannot open");
  std::error_code ec;
  const auto file_size = std::filesystem::file_size(file, ec);
  if (ec) throw std::runtime_error(where + ": cannot read its size: " + ec.message());
  std::string line;
  {
    char c = 0;
    while (in.get(c) && c != '\n') {
      line.push_back(c);
      if (line.size() > kMaxHeaderBytes) throw std::runtime_error(where + ": header line longer than 4096 bytes");
    }
    if (c != '\n') throw std::runtime_error(where + ": no header line");
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const std::exception& e) {
    throw std::runtime_error(where + ": bad header: " + e.what());
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != kMagic)
    throw std::runtime_error(where + ": not a stamo transition graph file");
  if (!j.contains("version") || j["version"] != kVersion)
    throw std::runtime_error(where + ": unsupported version (this build reads version " + std::to_string(kVersion) + ")");
  auto integer = [&](const char* key, long lo, long hi) {
    const auto v = j.contains(key) ? json_integer<long>(j[key]) : std::nullopt;
    if (!v || *v < lo || *v > hi)
      throw std::runtime_error(where + ": header key '" + key + "' missing or not an integer in [" +
                               std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return *v;
  };
  auto number = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number()) throw std::runtime_error(where + ": header key '" + key + "' missing or not a number");
    const double v = j[key].get<double>();
    if (!std::isfinite(v) || v < 0) throw std::runtime_error(where + ": header key '" + key + "' is negative or not finite");
    return v;
  };
  TransitionGraph g;
  const long n = integer("nodes", 2, kMaxFileNodes);
  g.tokens_ = static_cast<int>(integer("tokens", 1, kMaxRowValues));
  g.dim_ = static_cast<int>(integer("dim", 1, kMaxRowValues));
  const long cols = static_cast<long>(g.tokens_) * g.dim_;
  if (cols > kMaxRowValues) throw std::runtime_error(where + ": tokens x dim beyond " + std::to_string(kMaxRowValues));
  g.stride_ = static_cast<int>(integer("stride", 1, 1 << 20));
  const long e = integer("edges", 1, n * kMaxEdgesPerNode);
  g.step_length_ = number("step_length");
  g.link_radius_ = number("link_radius");
  const std::uintmax_t expect = line.size() + 1 + sizeof(float) * static_cast<std::uintmax_t>(n * cols) +
                                2 * sizeof(int32_t) * static_cast<std::uintmax_t>(n) +
                                3 * sizeof(int32_t) * static_cast<std::uintmax_t>(e);
  if (file_size != expect)
    throw std::runtime_error(where + ": " + std::to_string(file_size) + " bytes, its header says " + std::to_string(expect));
  auto read = [&](void* p, size_t size) {
    if (!in.read(static_cast<char*>(p), static_cast<std::streamsize>(size))) throw std::runtime_error(where + ": truncated");
  };
  g.points_.resize(n, cols);
  read(g.points_.data(), sizeof(float) * static_cast<size_t>(n * cols));
  if (!g.points_.allFinite()) throw std::runtime_error(where + ": a node latent is not finite");
  g.episode_.resize(static_cast<size_t>(n));
  g.frame_.resize(static_cast<size_t>(n));
  read(g.episode_.data(), sizeof(int) * g.episode_.size());
  read(g.frame_.data(), sizeof(int) * g.frame_.size());
  g.offsets_.assign(static_cast<size_t>(n) + 1, 0);
  g.targets_.reserve(static_cast<size_t>(e));
  g.kinds_.reserve(static_cast<size_t>(e));
  int last_from = 0, last_to = -1;
  for (long q = 0; q < e; ++q) {
    int32_t t[3];
    read(t, sizeof(t));
    if (t[0] < 0 || t[0] >= n || t[1] < 0 || t[1] >= n || t[0] == t[1] || (t[2] != 0 && t[2] != 1))
      throw std::runtime_error(where + ": edge " + std::to_string(q) + " is malformed (" + std::to_string(t[0]) + " -> " +
                               std::to_string(t[1]) + ", kind " + std::to_string(t[2]) + ")");
    if (t[0] < last_from || (t[0] == last_from && t[1] <= last_to))
      throw std::runtime_error(where + ": edges are not sorted by (from, to) at edge " + std::to_string(q));
    last_from = t[0];
    last_to = t[1];
    ++g.offsets_[static_cast<size_t>(t[0]) + 1];
    g.targets_.push_back(t[1]);
    g.kinds_.push_back(static_cast<EdgeKind>(t[2]));
    if (t[2] == 0) ++g.transitions_;
  }
  for (size_t i = 1; i < g.offsets_.size(); ++i) g.offsets_[i] += g.offsets_[i - 1];
  g.finish();
  if (j.contains("hash") && j["hash"].is_string() && j["hash"].get<std::string>() != g.hash())
    throw std::runtime_error(where + ": content hash " + g.hash() + " differs from its header's " +
                             j["hash"].get<std::string>());
  return g;
}

}  // namespace stamo
