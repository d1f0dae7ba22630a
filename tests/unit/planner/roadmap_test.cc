#include "stamo/path/roadmap.h"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <random>

#include "planner_fixtures.h"
#include "stamo/path/latent_path.h"

namespace stamo {
namespace {

using testing::Embedding;
using testing::physically_free;
using testing::wall_free;
using testing::wall_manifold;

TEST(LatentRoadmap, EveryEdgeIsOnTheManifoldAndNoneCrossesTheWall) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  const LatentRoadmap rm = LatentRoadmap::build(m);
  EXPECT_EQ(rm.nodes(), m.size());
  EXPECT_GT(rm.edges(), 2 * m.size());  // ~10 neighbours each, shared
  EXPECT_EQ(rm.components(), 1);        // the free space is connected (through the gap)
  int crossing = 0;  // points of an edge inside the wall (the physical one, thinner than the data's hole)
  for (int i = 0; i < rm.nodes(); ++i) {
    ASSERT_EQ(rm.degree(i), static_cast<int>(rm.neighbours(i).size())) << "node " << i;
    for (const auto& [j, len] : rm.neighbours(i)) {
      const Eigen::VectorXf a = m.points().row(i).transpose(), b = m.points().row(j).transpose();
      EXPECT_NEAR(len, (a - b).norm(), 1e-5);
      ASSERT_TRUE(m.segment_valid(a, b)) << "edge " << i << "-" << j;
      const Eigen::Vector2d pa = e.inverse(LatentState::from_flat(a, 2, 4)),
                            pb = e.inverse(LatentState::from_flat(b, 2, 4));
      for (int t = 0; t <= 10; ++t) {
        const Eigen::Vector2d p = pa + (pb - pa) * (t / 10.0);
        if (!physically_free(p.x(), p.y())) ++crossing;
      }
    }
  }
  EXPECT_EQ(crossing, 0);
}

TEST(LatentRoadmap, ShortestPathEqualsBellmanFordOnASmallManifold) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  const Embedding e;
  std::vector<LatentState> pts;
  while (pts.size() < 150) {
    const double x = u(rng), y = u(rng);
    if (wall_free(x, y)) pts.push_back(e(x, y));
  }
  const LatentManifold m = LatentManifold::build(pts, ManifoldOptions{}, rng);
  RoadmapOptions o;
  o.neighbours = 6;
  const LatentRoadmap rm = LatentRoadmap::build(m, o);
  const int n = rm.nodes();
  for (int trial = 0; trial < 5; ++trial) {
    const std::vector<std::pair<int, double>> src = {{trial * 7 % n, 0.0}, {(trial * 13 + 3) % n, 0.05}};
    const std::vector<std::pair<int, double>> dst = {{(trial * 31 + 70) % n, 0.0}, {(trial * 17 + 90) % n, 0.1}};
    // Bellman-Ford from the sources.
    std::vector<double> d(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
    for (const auto& [i, c] : src) d[static_cast<size_t>(i)] = std::min(d[static_cast<size_t>(i)], c);
    for (int it = 0; it < n; ++it)
      for (int i = 0; i < n; ++i)
        for (const auto& [j, len] : rm.neighbours(i))
          d[static_cast<size_t>(j)] = std::min(d[static_cast<size_t>(j)], d[static_cast<size_t>(i)] + len);
    double want = std::numeric_limits<double>::infinity();
    for (const auto& [i, c] : dst) want = std::min(want, d[static_cast<size_t>(i)] + c);
    double cost = 0;
    const std::vector<int> path = rm.shortest_path(src, dst, &cost);
    if (!std::isfinite(want)) {
      EXPECT_TRUE(path.empty());
      continue;
    }
    ASSERT_FALSE(path.empty()) << "trial " << trial;
    EXPECT_NEAR(cost, want, 1e-9) << "trial " << trial;
    // The returned nodes are joined by edges and their length adds up to the cost.
    double sum = 0;
    for (const auto& [i, c] : src)
      if (i == path.front()) sum = c;  // (the cheaper entry if a node is listed twice)
    for (size_t k = 1; k < path.size(); ++k) {
      bool edge = false;
      for (const auto& [j, len] : rm.neighbours(path[k - 1]))
        if (j == path[k]) edge = true, sum += len;
      ASSERT_TRUE(edge) << "no edge " << path[k - 1] << "-" << path[k];
    }
    double end = std::numeric_limits<double>::infinity();
    for (const auto& [i, c] : dst)
      if (i == path.back()) end = std::min(end, c);
    EXPECT_NEAR(sum + end, cost, 1e-9);
  }
}

TEST(LatentRoadmap, BadInputThrows) {
  EXPECT_THROW(LatentRoadmap::build(LatentManifold{}), std::invalid_argument);
  const Embedding e;
  std::vector<LatentState> pts;  // a small manifold: the checks need a roadmap, not a large one
  for (int i = 0; i < 30; ++i) pts.push_back(e(0.02 * (i % 6), 0.02 * (i / 6)));
  std::mt19937_64 rng(1);
  const LatentManifold m = LatentManifold::build(pts, ManifoldOptions{}, rng);
  RoadmapOptions o;
  o.neighbours = 0;
  EXPECT_THROW(LatentRoadmap::build(m, o), std::invalid_argument);
  const LatentRoadmap rm = LatentRoadmap::build(m);
  EXPECT_THROW(rm.neighbours(-1), std::invalid_argument);
  EXPECT_THROW(rm.degree(rm.nodes()), std::invalid_argument);
  EXPECT_THROW(rm.shortest_path({{rm.nodes(), 0.0}}, {{0, 0.0}}), std::invalid_argument);
}

TEST(RoadmapPath, IsTheSameWhateverWasPlannedBefore) {
  // Unlike OMPL's (one RNG per process), the roadmap's detour depends only on the query.
  const Embedding e;
  auto m = std::make_shared<const LatentManifold>(wall_manifold(e));
  PathOptions o;
  o.planner = PathPlanner::kRoadmap;
  o.max_segments = 64;
  const LatentPathPlanner a(m), b(m);
  const auto first = a.plan(e(0.2, 0.3), e(0.8, 0.3), o);
  for (double y : {0.1, 0.5, 0.2}) (void)b.plan(e(0.1, y), e(0.9, 0.6 - y / 2), o);
  const auto again = b.plan(e(0.2, 0.3), e(0.8, 0.3), o);
  ASSERT_TRUE(first.found && again.found) << first.message << " / " << again.message;
  EXPECT_EQ(first.mode, PathMode::kRoadmap);
  ASSERT_EQ(first.waypoints.size(), again.waypoints.size());
  for (size_t i = 0; i < first.waypoints.size(); ++i)
    EXPECT_TRUE(first.waypoints[i].matrix() == again.waypoints[i].matrix()) << "waypoint " << i;
  EXPECT_GT(a.roadmap_build_ms(), 0);
}

TEST(RoadmapPath, DisconnectedDataFallsBackToRrtConnectAndSaysWhy) {
  // Two islands of data with empty space between them: no roadmap path, and no valid path at all.
  const Embedding e;
  std::vector<LatentState> pts;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 10; ++j) {
      pts.push_back(e(0.02 * i, 0.02 * j));
      pts.push_back(e(0.8 + 0.02 * i, 0.02 * j));
    }
  std::mt19937_64 rng(1);
  auto m = std::make_shared<const LatentManifold>(LatentManifold::build(pts, ManifoldOptions{}, rng, 4, 0.05));
  const LatentPathPlanner planner(m);
  PathOptions o;
  o.planner = PathPlanner::kRoadmap;
  o.time_limit_s = 0.2;
  const auto r = planner.plan(e(0.1, 0.1), e(0.9, 0.1), o);
  EXPECT_FALSE(r.straight_valid);
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.message.find("different roadmap components"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("rrtconnect"), std::string::npos) << r.message;

  // The fallback's own budget: RRTConnect gives up after fallback_time_limit_s, not time_limit_s (it
  // cannot succeed here, so it uses its whole budget: without the fallback limit this call takes 60 s).
  o.time_limit_s = 60;
  o.fallback_time_limit_s = 0.1;
  const auto t0 = std::chrono::steady_clock::now();
  const auto q = planner.plan(e(0.1, 0.1), e(0.9, 0.1), o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(q.found);
  EXPECT_LT(s, 30.0) << "the fallback ran for its 60 s time_limit_s instead of 0.1 s";
}

}  // namespace
}  // namespace stamo
