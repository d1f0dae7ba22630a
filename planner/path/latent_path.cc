#include "stamo/path/latent_path.h"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <string>

#include "stamo/path/roadmap.h"

namespace stamo {
namespace ob = ompl::base;
namespace og = ompl::geometric;

int choose_segments(double distance, double motion_length, int min_segments, int max_segments) {
  if (min_segments < 1)
    throw std::invalid_argument("choose_segments: min_segments must be >= 1, got " +
                                std::to_string(min_segments));
  if (max_segments < min_segments)
    throw std::invalid_argument("choose_segments: max_segments " + std::to_string(max_segments) +
                                " < min_segments " + std::to_string(min_segments));
  if (!(motion_length > 0) || !std::isfinite(motion_length) || !std::isfinite(distance))
    return min_segments;
  const double k = std::ceil(std::max(0.0, distance) / motion_length - 1e-5);
  if (k >= max_segments) return max_segments;
  return std::clamp(static_cast<int>(k), min_segments, max_segments);
}

double path_length(const std::vector<LatentState>& path) {
  double len = 0;
  for (size_t i = 1; i < path.size(); ++i) len += path[i - 1].distance(path[i]);
  return len;
}

std::vector<LatentState> resample_by_arc_length(const std::vector<LatentState>& path, int segments) {
  if (path.empty()) throw std::invalid_argument("resample_by_arc_length: empty path");
  if (segments < 1)
    throw std::invalid_argument("resample_by_arc_length: segments must be >= 1, got " +
                                std::to_string(segments));
  std::vector<double> cum(path.size(), 0.0);
  for (size_t i = 1; i < path.size(); ++i) cum[i] = cum[i - 1] + path[i - 1].distance(path[i]);
  const double total = cum.back();
  std::vector<LatentState> out;
  out.reserve(static_cast<size_t>(segments) + 1);
  out.push_back(path.front());
  size_t j = 1;
  for (int s = 1; s < segments; ++s) {
    const double target = total * s / segments;
    while (j + 1 < path.size() && cum[j] < target) ++j;
    if (path.size() == 1 || total <= 0) {
      out.push_back(path.front());
      continue;
    }
    const double seg = cum[j] - cum[j - 1];
    const float t = seg > 0 ? static_cast<float>((target - cum[j - 1]) / seg) : 0.0f;
    out.emplace_back(MatrixRowF(path[j - 1].matrix() + std::clamp(t, 0.0f, 1.0f) *
                                                           (path[j].matrix() - path[j - 1].matrix())));
  }
  out.push_back(path.back());
  return out;
}

std::vector<LatentState> subdivide_edges(const std::vector<LatentState>& path, int segments) {
  if (path.empty()) throw std::invalid_argument("subdivide_edges: empty path");
  const int edges = std::max<int>(1, static_cast<int>(path.size()) - 1);
  if (segments < edges)
    throw std::invalid_argument("subdivide_edges: " + std::to_string(segments) + " segments for a path of " +
                                std::to_string(edges) + " edges");
  if (path.size() == 1) return std::vector<LatentState>(static_cast<size_t>(segments) + 1, path.front());
  std::vector<double> len(static_cast<size_t>(edges));
  double total = 0;
  for (int e = 0; e < edges; ++e) total += len[static_cast<size_t>(e)] = path[e].distance(path[e + 1]);
  // One sub-segment per edge, the rest shared by length (largest remainder).
  std::vector<int> n(static_cast<size_t>(edges), 1);
  const int extra = segments - edges;
  if (extra > 0) {
    std::vector<std::pair<double, int>> rem;
    int given = 0;
    for (int e = 0; e < edges; ++e) {
      const double share = total > 0 ? extra * len[static_cast<size_t>(e)] / total : double(extra) / edges;
      const int whole = static_cast<int>(std::floor(share));
      n[static_cast<size_t>(e)] += whole;
      given += whole;
      rem.emplace_back(share - whole, e);
    }
    std::stable_sort(rem.begin(), rem.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    for (int i = 0; i < extra - given; ++i) ++n[static_cast<size_t>(rem[static_cast<size_t>(i) % rem.size()].second)];
  }
  std::vector<LatentState> out;
  out.reserve(static_cast<size_t>(segments) + 1);
  out.push_back(path.front());
  for (int e = 0; e < edges; ++e) {
    const int m = n[static_cast<size_t>(e)];
    for (int i = 1; i < m; ++i) {
      const float t = static_cast<float>(i) / static_cast<float>(m);
      out.emplace_back(MatrixRowF(path[e].matrix() + t * (path[e + 1].matrix() - path[e].matrix())));
    }
    out.push_back(path[e + 1]);
  }
  return out;
}

void configure_ompl(uint64_t seed, bool verbose) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed == 0 ? 1 : seed));
  });
  ompl::msg::setLogLevel(verbose ? ompl::msg::LOG_INFO : ompl::msg::LOG_NONE);
}

namespace {

/// The manifold's validity, relaxed around endpoints that lie off it: a ball
/// around such an endpoint reaching its nearest data latent counts as valid,
/// so that a path can leave an off-manifold start or reach an off-manifold goal.
/// Past the query's deadline every check fails (and `expired` is set), so that whatever loop or OMPL
/// routine is checking ends quickly; the query then reports the deadline, not its result.
struct Validity {
  const LatentManifold* m = nullptr;
  Eigen::VectorXf z0, zg;
  double r0 = 0, rg = 0;
  Deadline deadline;
  /// Written by whichever thread checks (PRM grows its roadmap beside a solution-checking thread).
  mutable std::atomic<bool> expired{false};
  /// PathOptions::max_checks (0: none), the checks spent, and whether the cap was reached; reaching it
  /// also sets `expired`, so every loop ends as it does at the deadline.
  long long max_checks = 0;
  mutable std::atomic<long long> checks{0};
  mutable std::atomic<bool> exhausted{false};

  /// Counts `n` checks; false (and the query stops) if that passes the cap.
  bool spend(long long n) const {
    const long long total = checks.fetch_add(n) + n;
    if (max_checks > 0 && total > max_checks) {
      exhausted = true;
      expired = true;
      return false;
    }
    return true;
  }

  bool near_end(const Eigen::VectorXf& z) const {
    return (r0 > 0 && (z - z0).norm() <= r0) || (rg > 0 && (z - zg).norm() <= rg);
  }
  bool point(const Eigen::VectorXf& z) const {
    if (expired || deadline.expired()) {
      expired = true;
      return false;
    }
    if (!spend(1)) return false;
    return m->within_radius(MatrixRowF(z.transpose()))[0] || near_end(z);
  }
  /// Every point of a -> b at spacing <= res (LatentManifold::chord_valid).
  bool segment(const Eigen::VectorXf& a, const Eigen::VectorXf& b, double res) const {
    if (expired) return false;
    if (!spend(static_cast<long long>(std::ceil((a - b).norm() / res)) + 1)) return false;
    bool cut = false;
    const bool ok = m->chord_valid(a, b, res, [this](const Eigen::VectorXf& z) { return near_end(z); }, deadline, &cut);
    if (cut) expired = true;
    return ok;
  }
  bool polyline(const std::vector<LatentState>& p, double res) const {
    for (size_t i = 1; i < p.size(); ++i)
      if (!segment(p[i - 1].flat(), p[i].flat(), res)) return false;
    return true;
  }
};

Eigen::VectorXf to_eigen(const ob::State* s, int n) {
  const auto* rv = s->as<ob::RealVectorStateSpace::StateType>();
  Eigen::VectorXf v(n);
  for (int i = 0; i < n; ++i) v[i] = static_cast<float>(rv->values[i]);
  return v;
}

void from_eigen(const Eigen::VectorXf& v, ob::State* s) {
  auto* rv = s->as<ob::RealVectorStateSpace::StateType>();
  for (int i = 0; i < v.size(); ++i) rv->values[i] = v[i];
}

/// Draws near dataset latents: a random stored latent plus isotropic
/// Gaussian noise of total norm ~ sigma_norm.
class DataSampler : public ob::StateSampler {
 public:
  DataSampler(const ob::StateSpace* space, const LatentManifold* m, double sigma_norm, std::uint32_t seed)
      : ob::StateSampler(space), m_(m),
        sigma_(sigma_norm / std::sqrt(static_cast<double>(std::max<long>(1, m->points().cols())))) {
    rng_.setLocalSeed(seed);
  }

  void sampleUniform(ob::State* state) override {
    const int i = rng_.uniformInt(0, m_->size() - 1);
    auto* rv = state->as<ob::RealVectorStateSpace::StateType>();
    const long n = m_->points().cols();
    for (long d = 0; d < n; ++d) rv->values[d] = m_->points()(i, d) + rng_.gaussian(0.0, sigma_);
    space_->enforceBounds(state);
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    const auto* c = near->as<ob::RealVectorStateSpace::StateType>();
    auto* rv = state->as<ob::RealVectorStateSpace::StateType>();
    const long n = m_->points().cols();
    for (long d = 0; d < n; ++d) rv->values[d] = c->values[d] + rng_.uniformReal(-distance, distance);
    space_->enforceBounds(state);
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stddev) override {
    const auto* c = mean->as<ob::RealVectorStateSpace::StateType>();
    auto* rv = state->as<ob::RealVectorStateSpace::StateType>();
    const long n = m_->points().cols();
    for (long d = 0; d < n; ++d) rv->values[d] = c->values[d] + rng_.gaussian(0.0, stddev);
    space_->enforceBounds(state);
  }

 private:
  const LatentManifold* m_;
  double sigma_;
};

/// Seed of random stream `stream` of a query seeded `seed` (splitmix64, never 0).
std::uint32_t stream_seed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  const auto s = static_cast<std::uint32_t>(z);
  return s == 0 ? 1u : s;
}

/// Random streams of one query: 0 the path simplifier, 1 the planner's own generator, from 2 on the
/// state samplers in the order they are allocated (one query's OMPL objects are set up in one thread).
constexpr uint64_t kSimplifierStream = 0, kPlannerStream = 1, kFirstSamplerStream = 2;

/// A RealVector space whose default sampler draws near the data, so that
/// every planner (BIT* included, which ignores setStateSamplerAllocator) uses it.
/// Each sampler it allocates is seeded from the query's seed and its allocation index.
class LatentSpace : public ob::RealVectorStateSpace {
 public:
  LatentSpace(unsigned int dim, const LatentManifold* m, double sigma_norm, uint64_t seed)
      : ob::RealVectorStateSpace(dim), m_(m), sigma_norm_(sigma_norm), seed_(seed) {}
  ob::StateSamplerPtr allocDefaultStateSampler() const override {
    return std::make_shared<DataSampler>(this, m_, sigma_norm_, stream_seed(seed_, kFirstSamplerStream + samplers_++));
  }

 private:
  const LatentManifold* m_;
  double sigma_norm_;
  uint64_t seed_;
  mutable std::atomic<uint64_t> samplers_{0};
};

/// OMPL classes whose own generator (a protected ompl::RNG, otherwise seeded from OMPL's
/// process-wide sequence) is seeded per query.
class SeededRRTConnect : public og::RRTConnect {
 public:
  SeededRRTConnect(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};
/// PRM whose edges are at most `max_edge` long (RRTConnect's range). OMPL's PRM joins every new
/// milestone to its k nearest ones however far they are; such long edges, checked at the validity
/// resolution, pass between data latents where the shorter chords the path is subdivided into do
/// not, so PRM's paths grazed the manifold's edge (the wall detour, `stamo plan --path prm`).
class SeededPRM : public og::PRM {
 public:
  SeededPRM(const ob::SpaceInformationPtr& si, std::uint32_t seed, double max_edge) : og::PRM(si) {
    rng_.setLocalSeed(seed);
    setConnectionFilter([this, max_edge](const Vertex& a, const Vertex& b) {
      return si_->distance(stateProperty_[a], stateProperty_[b]) <= max_edge;
    });
  }
};
class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

class Checker : public ob::StateValidityChecker {
 public:
  Checker(const ob::SpaceInformationPtr& si, const Validity* v, int n)
      : ob::StateValidityChecker(si), v_(v), n_(n) {}
  bool isValid(const ob::State* s) const override { return v_->point(to_eigen(s, n_)); }

 private:
  const Validity* v_;
  int n_;
};

}  // namespace

LatentPathPlanner::LatentPathPlanner(std::shared_ptr<const LatentManifold> manifold,
                                     double motion_length)
    : manifold_(std::move(manifold)), motion_length_(motion_length),
      roadmap_(std::make_shared<RoadmapCache>()) {
  if (motion_length_ <= 0 && manifold_) motion_length_ = manifold_->motion_length();
}

const LatentRoadmap* LatentPathPlanner::roadmap() const {
  if (!manifold_ || manifold_->empty()) return nullptr;
  std::call_once(roadmap_->once, [this] {
    const auto t0 = std::chrono::steady_clock::now();
    roadmap_->map = LatentRoadmap::build(*manifold_);
    roadmap_->build_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  });
  return &roadmap_->map;
}

double LatentPathPlanner::roadmap_build_ms() const { return roadmap_->build_ms; }

void PathOptions::validate() const {
  if (min_segments < 1 || max_segments < min_segments || max_segments > kMaxSegments)
    throw std::invalid_argument("segment bounds min " + std::to_string(min_segments) + " max " +
                                std::to_string(max_segments) + " (need 1 <= min <= max <= " +
                                std::to_string(kMaxSegments) + ")");
  if (!(std::isfinite(time_limit_s) && time_limit_s > 0))
    throw std::invalid_argument("path time limit must be > 0 s, got " + std::to_string(time_limit_s));
  if (!(std::isfinite(fallback_time_limit_s) && fallback_time_limit_s >= 0))
    throw std::invalid_argument("path fallback time limit must be >= 0 s, got " +
                                std::to_string(fallback_time_limit_s));
  if (!(std::isfinite(resolution) && resolution >= 0))
    throw std::invalid_argument("path resolution must be >= 0 (0: radius / 2), got " + std::to_string(resolution));
  if (!(std::isfinite(range) && range >= 0))
    throw std::invalid_argument("path range must be >= 0 (0: from the motion length), got " + std::to_string(range));
  if (max_checks < 0) throw std::invalid_argument("max_checks must be >= 0 (0: no cap), got " + std::to_string(max_checks));
}

LatentPathResult LatentPathPlanner::plan(const LatentState& z0, const LatentState& zg,
                                         const PathOptions& options) const {
  if (z0.tokens() != zg.tokens() || z0.dim() != zg.dim())
    throw std::invalid_argument("LatentPathPlanner: start is " + std::to_string(z0.tokens()) + "x" +
                                std::to_string(z0.dim()) + ", goal " + std::to_string(zg.tokens()) +
                                "x" + std::to_string(zg.dim()));
  if (z0.empty() || !z0.all_finite() || !zg.all_finite())
    throw std::invalid_argument("LatentPathPlanner: start or goal latent is empty or not finite");
  for (const auto& [z, what] : {std::pair{&z0, "start"}, std::pair{&zg, "goal"}}) {
    const float big = z->matrix().cwiseAbs().maxCoeff();
    if (big > kMaxLatentAbs)
      throw std::invalid_argument("LatentPathPlanner: the " + std::string(what) + " latent has a value of magnitude " +
                                  std::to_string(big) + ", beyond the limit " + std::to_string(kMaxLatentAbs));
  }
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("LatentPathPlanner: ") + e.what());
  }
  if (manifold_ && (manifold_->tokens() != z0.tokens() || manifold_->dim() != z0.dim()))
    throw std::invalid_argument("LatentPathPlanner: latents are " + std::to_string(z0.tokens()) +
                                "x" + std::to_string(z0.dim()) + " but the manifold is " +
                                std::to_string(manifold_->tokens()) + "x" +
                                std::to_string(manifold_->dim()));
  if (manifold_ && !manifold_->empty()) {
    const double limit = kMaxOffDataExtents * std::max(manifold_->extent(), manifold_->radius());
    for (const auto& [z, what] : {std::pair{&z0, "start"}, std::pair{&zg, "goal"}}) {
      const double d = manifold_->nearest(z->flat());
      if (!(d <= limit))
        throw std::invalid_argument("LatentPathPlanner: the " + std::string(what) + " latent lies " +
                                    std::to_string(d) + " from the nearest data latent, beyond the limit " +
                                    std::to_string(limit) + " (" + std::to_string(kMaxOffDataExtents) +
                                    " x the data's extent " + std::to_string(manifold_->extent()) + ")");
    }
  }

  LatentPathResult out;
  Validity v;
  v.deadline = options.deadline;
  v.max_checks = options.max_checks;
  if (options.max_checks < 0)
    throw std::invalid_argument("LatentPathPlanner: max_checks " + std::to_string(options.max_checks) +
                                " is negative (0: no cap)");
  const double dist = z0.distance(zg);
  auto finish = [&](std::vector<LatentState> wp, PathMode mode) {
    out.found = true;
    out.mode = mode;
    out.waypoints = std::move(wp);
    out.length = path_length(out.waypoints);
    out.checks = v.checks;
    out.confidence = 1;
    if (manifold_)
      for (const auto& w : out.waypoints) {
        if (v.deadline.expired()) {
          v.expired = true;
          break;
        }
        out.confidence = std::min(out.confidence, manifold_->confidence(w.flat()));
      }
    return out;
  };
  const int k_straight =
      choose_segments(dist, motion_length_, options.min_segments, options.max_segments);
  if (!manifold_ || manifold_->empty()) {
    out.straight_valid = true;
    return finish(interpolate(z0, zg, k_straight), PathMode::kStraight);
  }

  v.m = manifold_.get();
  v.z0 = z0.flat();
  v.zg = zg.flat();
  const double R = manifold_->radius();
  const double res = options.resolution > 0 ? options.resolution : std::max(R * 0.5, 1e-9);
  if (manifold_->knn_distance(v.z0) > R) v.r0 = manifold_->nearest(v.z0) + 0.5 * R;
  if (manifold_->knn_distance(v.zg) > R) v.rg = manifold_->nearest(v.zg) + 0.5 * R;
  // Whatever the query found once a check was cut short by the deadline, it reports the deadline.
  auto deadline_result = [&](const std::string& stage) {
    LatentPathResult r;
    r.found = false;
    r.checks = v.checks;
    r.straight_valid = out.straight_valid;
    if (v.exhausted) {  // the work cap, not the deadline, stopped the query
      r.work_exhausted = true;
      r.mode = options.planner == PathPlanner::kNone ? PathMode::kStraight
               : options.planner == PathPlanner::kRoadmap ? PathMode::kRoadmap
                                              : PathMode::kOmpl;
      r.message = "the latent path search reached its work limit of " + std::to_string(v.max_checks) +
                  " manifold checks (max_path_checks) in the " + stage;
      return r;
    }
    r.deadline_exceeded = true;
    r.mode = options.planner == PathPlanner::kNone ? PathMode::kStraight
             : options.planner == PathPlanner::kRoadmap ? PathMode::kRoadmap
                                            : PathMode::kOmpl;
    r.message = "the " + stage;
    return r;
  };
  auto checked = [&](LatentPathResult r, const char* stage) { return v.expired ? deadline_result(stage) : r; };

  out.straight_valid = v.segment(v.z0, v.zg, res);
  if (v.expired) return deadline_result("straight line check");
  if (out.straight_valid || options.planner == PathPlanner::kNone) {
    if (!out.straight_valid) out.message = "straight line leaves the data manifold (path planner off)";
    return checked(finish(interpolate(z0, zg, k_straight), PathMode::kStraight), "straight line check");
  }

  // A valid polyline z0 -> ... -> zg becomes K + 1 waypoints: K from its length, every vertex kept
  // (its chords lie on the valid polyline), unless it has more edges than max_segments. `check` false:
  // an end edge is off the manifold by construction (a forced roadmap join), so the waypoints are
  // neither re-checked nor subdivided finer for it.
  auto waypoints_on = [&](const std::vector<LatentState>& poly, PathMode mode, bool check = true) {
    const double len = path_length(poly);
    const int edges = static_cast<int>(poly.size()) - 1;
    std::vector<LatentState> wp;
    if (edges <= options.max_segments) {
      int K = std::max(edges, choose_segments(len, motion_length_, options.min_segments, options.max_segments));
      wp = subdivide_edges(poly, K);
      if (!check) return finish(std::move(wp), mode);
      // Sub-chords are checked at other points than the edges were: where one grazes the
      // manifold's edge, subdivide finer (bounded by max_segments).
      bool valid = v.polyline(wp, res);
      while (!valid && K < options.max_segments) {
        K = std::min(options.max_segments, 2 * K);
        wp = subdivide_edges(poly, K);
        valid = v.polyline(wp, res);
      }
      if (!valid) out.message = "the subdivided path grazes the edge of the manifold";
    } else {
      wp = resample_by_arc_length(poly, options.max_segments);
      if (check && !v.polyline(wp, res))
        out.message = "the path has " + std::to_string(edges) + " edges; resampled into max_segments " +
                      std::to_string(options.max_segments) + " it cuts a corner of the manifold";
    }
    return finish(std::move(wp), mode);
  };

  std::string fallback;
  if (options.planner == PathPlanner::kRoadmap) {
    // Dijkstra over the manifold's roadmap: start and goal join the nodes nearest to them
    // whose chord is valid (relaxed around an off-manifold end, as for OMPL).
    const LatentRoadmap* rm = roadmap();
    const MatrixRowF& P = manifold_->points();
    // An end joins its kRoadmapConnect nearest nodes with a valid chord, scanning at most the
    // kRoadmapScan nearest and skipping nodes without edges: those are the manifold's own outliers
    // (latents beyond the radius of their neighbours), isolated in the roadmap, and an end that joined
    // only them (near an off-manifold start the relaxed check admits them) found no path.
    constexpr int kRoadmapScan = 4 * kRoadmapConnect;
    auto connect = [&](const Eigen::VectorXf& z, bool* forced) {
      const Eigen::VectorXf d2 = (P.rowwise() - z.transpose()).rowwise().squaredNorm();
      std::vector<int> order(static_cast<size_t>(P.rows()));
      std::iota(order.begin(), order.end(), 0);
      const int c = std::min<int>(kRoadmapScan, static_cast<int>(order.size()));
      std::partial_sort(order.begin(), order.begin() + c, order.end(), [&](int a, int b) {
        return d2[a] < d2[b] || (d2[a] == d2[b] && a < b);
      });
      std::vector<std::pair<int, double>> ends, nearest;  // nearest: nodes with edges, whatever the chord
      for (int q = 0; q < c && static_cast<int>(ends.size()) < kRoadmapConnect; ++q) {
        const int j = order[static_cast<size_t>(q)];
        if (rm->degree(j) == 0) continue;
        const double d = std::sqrt(std::max(0.0f, d2[j]));
        if (static_cast<int>(nearest.size()) < kRoadmapConnect) nearest.emplace_back(j, d);
        if (v.segment(z, P.row(j).transpose(), res)) ends.emplace_back(j, d);
      }
      // No valid chord from this end (it lies off the data, beyond even the relaxed check): join it to
      // its nearest connected nodes anyway (Dijkstra picks one whose component reaches the other end).
      // The first (or last) edge then leaves the manifold, as any path from there must; RRTConnect from
      // such an end found nothing in 215 of 217 wall calls.
      if (ends.empty() && !nearest.empty() && options.roadmap_join_nearest) {
        ends = std::move(nearest);
        *forced = true;
      }
      return ends;
    };
    bool start_forced = false, goal_forced = false;
    const auto src = connect(v.z0, &start_forced), dst = connect(v.zg, &goal_forced);
    const std::vector<int> nodes =
        src.empty() || dst.empty() ? std::vector<int>{} : rm->shortest_path(src, dst);
    if (!nodes.empty()) {
      std::vector<LatentState> poly = {z0};
      for (const int i : nodes)
        poly.push_back(LatentState::from_flat(P.row(i).transpose(), z0.tokens(), z0.dim()));
      poly.push_back(zg);
      // Shortcut, deterministically: from each kept vertex jump as far along the path as a valid
      // chord reaches, found by doubling the jump and then bisecting (O(log n) chord checks per
      // kept vertex; trying every later vertex in turn cost more than the search itself).
      std::vector<LatentState> cut = {poly.front()};
      const size_t last = poly.size() - 1;
      auto chord = [&](size_t i, size_t j) { return v.segment(poly[i].flat(), poly[j].flat(), res); };
      for (size_t i = 0; i < last;) {
        size_t good = i + 1, bad = last + 1;
        for (size_t step = 2; good < last; step *= 2) {
          const size_t j = std::min(last, i + step);
          if (!chord(i, j)) {
            bad = j;
            break;
          }
          good = j;
        }
        while (bad - good > 1) {
          const size_t mid = good + (bad - good) / 2;
          (chord(i, mid) ? good : bad) = mid;
        }
        cut.push_back(poly[good]);
        i = good;
      }
      if (v.expired) return deadline_result("roadmap query");
      if (!start_forced && !goal_forced) return checked(waypoints_on(cut, PathMode::kRoadmap), "roadmap query");
      LatentPathResult r = waypoints_on(cut, PathMode::kRoadmap, /*check=*/false);
      r.message = std::string(start_forced && goal_forced ? "start and goal join"
                              : start_forced              ? "the start joins"
                                                          : "the goal joins") +
                  " no roadmap node by a valid chord: joined to the nearest nodes";
      return checked(r, "roadmap query");
    }
    if (v.expired) return deadline_result("roadmap query");
    fallback = std::string(src.empty() ? "the start joins no roadmap node"
                           : dst.empty() ? "the goal joins no roadmap node"
                                         : "start and goal are in different roadmap components") +
               " (" + std::to_string(rm->components()) + " components over " + std::to_string(rm->nodes()) +
               " nodes, " + std::to_string(rm->edges()) + " edges); RRTConnect instead";
  }

  // OMPL detour through the manifold.
  const PathPlanner ompl_planner = options.planner == PathPlanner::kRoadmap ? PathPlanner::kRrtConnect : options.planner;
  configure_ompl(options.seed, options.verbose);
  const int n = static_cast<int>(v.z0.size());
  const MatrixRowF& P = manifold_->points();
  Eigen::VectorXf lo = P.colwise().minCoeff().transpose(), hi = P.colwise().maxCoeff().transpose();
  lo = lo.cwiseMin(v.z0).cwiseMin(v.zg).array() - static_cast<float>(R);
  hi = hi.cwiseMax(v.z0).cwiseMax(v.zg).array() + static_cast<float>(R);
  auto space = std::make_shared<LatentSpace>(static_cast<unsigned>(n), manifold_.get(), 0.5 * R, options.seed);
  ob::RealVectorBounds bounds(static_cast<unsigned>(n));
  for (int i = 0; i < n; ++i) {
    bounds.setLow(static_cast<unsigned>(i), lo[i]);
    bounds.setHigh(static_cast<unsigned>(i), std::max(hi[i], lo[i] + 1e-6f));
  }
  space->setBounds(bounds);
  space->setLongestValidSegmentFraction(std::min(1.0, res / space->getMaximumExtent()));
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<Checker>(si, &v, n));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> start(space), goal(space);
  from_eigen(v.z0, start.get());
  from_eigen(v.zg, goal.get());
  pdef->setStartAndGoalStates(start, goal, 1e-6);
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  objective->setCostThreshold(ob::Cost(std::numeric_limits<double>::infinity()));  // first solution
  pdef->setOptimizationObjective(objective);

  const double range = options.range > 0       ? options.range
                       : motion_length_ > 0 ? 2.0 * motion_length_
                                            : 4.0 * R;
  ob::PlannerPtr planner;
  if (ompl_planner == PathPlanner::kRrtConnect) {
    auto p = std::make_shared<SeededRRTConnect>(si, stream_seed(options.seed, kPlannerStream));
    p->setRange(range);
    planner = p;
  } else if (ompl_planner == PathPlanner::kPrm) {
    planner = std::make_shared<SeededPRM>(si, stream_seed(options.seed, kPlannerStream), range);
  } else {
    planner = std::make_shared<og::BITstar>(si);
  }
  planner->setProblemDefinition(pdef);
  planner->setup();
  double limit = !fallback.empty() && options.fallback_time_limit_s > 0
                      ? std::min(options.fallback_time_limit_s, options.time_limit_s)
                      : options.time_limit_s;
  const double left_s = options.deadline.remaining_ms() / 1e3;
  const bool cut = left_s < limit;  // the deadline, not the time limit, ends this solve
  if (cut) limit = left_s;
  if (limit <= 0) return deadline_result("OMPL solve (" + std::string(to_string(ompl_planner)) + ")");
  // Ends at the time limit, or as soon as a check found the deadline passed or the work cap spent
  // (every later check would fail).
  const ob::PlannerStatus st = planner->solve(ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(std::max(1e-3, limit)),
      ob::PlannerTerminationCondition([&v] { return v.expired.load(); })));
  if (v.expired || (cut && st != ob::PlannerStatus::EXACT_SOLUTION))
    return deadline_result("OMPL solve (" + std::string(to_string(ompl_planner)) + ")");
  if (st != ob::PlannerStatus::EXACT_SOLUTION) {
    out.found = false;
    out.mode = PathMode::kOmpl;
    out.checks = v.checks;
    out.message = (fallback.empty() ? "" : fallback + ": ") + "no valid latent path found by " +
                  std::string(to_string(ompl_planner)) + " (" + st.asString() + ")";
    return out;
  }
  auto* raw = pdef->getSolutionPath()->as<og::PathGeometric>();
  auto to_states = [&](const og::PathGeometric& p) {
    std::vector<LatentState> s;
    for (size_t i = 0; i < p.getStateCount(); ++i)
      s.push_back(LatentState::from_flat(to_eigen(p.getState(i), n), z0.tokens(), z0.dim()));
    s.front() = z0;
    s.back() = zg;
    return s;
  };
  const std::vector<LatentState> unsimplified = to_states(*raw);
  og::PathGeometric simplified(*raw);
  SeededSimplifier simplifier(si, stream_seed(options.seed, kSimplifierStream));
  // No time budget: a time-limited simplification gives a different path on a loaded machine,
  // and a plan must not depend on the machine's load. Both steps are bounded by the vertex count;
  // past the deadline every check fails (Validity), so they end at once and the query reports it.
  simplifier.reduceVertices(simplified);
  simplifier.shortcutPath(simplified);
  if (v.expired) return deadline_result("path simplification");
  std::vector<LatentState> poly = to_states(simplified);
  if (!v.polyline(poly, res)) poly = unsimplified;  // simplification touched invalid space
  if (v.expired) return deadline_result("path simplification");

  LatentPathResult r = waypoints_on(poly, PathMode::kOmpl);
  if (!fallback.empty()) r.message = fallback + (r.message.empty() ? "" : "; " + r.message);
  return checked(r, "OMPL path's subdivision");
}

}  // namespace stamo
