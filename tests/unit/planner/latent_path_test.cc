#include "stamo/path/latent_path.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "planner_fixtures.h"
#include "stamo/optimize/dynamics_search.h"
#include "stamo/optimize/refiner.h"
#include "stamo/planner/planner.h"

namespace stamo {
namespace {

using testing::Embedding;
using testing::wall_free;

std::shared_ptr<const LatentManifold> shared_wall_manifold(const Embedding& e) {
  return std::make_shared<LatentManifold>(testing::wall_manifold(e));
}

TEST(ChooseSegments, IsCeilOfDistanceOverMotionLengthClamped) {
  EXPECT_EQ(choose_segments(1.0, 0.1, 1, 32), 10);
  EXPECT_EQ(choose_segments(1.01, 0.1, 1, 32), 11);
  EXPECT_EQ(choose_segments(0.0, 0.1, 1, 32), 1);   // no motion: at least min
  EXPECT_EQ(choose_segments(0.05, 0.1, 3, 32), 3);  // min bound
  EXPECT_EQ(choose_segments(100.0, 0.1, 1, 32), 32);  // max bound
  EXPECT_EQ(choose_segments(1e300, 1e-300, 1, 8), 8);  // no overflow
  EXPECT_EQ(choose_segments(1.0, 0.0, 2, 32), 2);   // unknown motion length -> min
  EXPECT_THROW(choose_segments(1.0, 0.1, 0, 32), std::invalid_argument);
  EXPECT_THROW(choose_segments(1.0, 0.1, 5, 4), std::invalid_argument);
}

TEST(ResampleByArcLength, GivesEvenlySpacedPointsOnThePolylineWithExactEnds) {
  const Embedding e;
  // An L: (0,0) -> (1,0) -> (1,1), length 2.
  const std::vector<LatentState> path = {e(0, 0), e(1, 0), e(1, 1)};
  const auto wp = resample_by_arc_length(path, 4);
  ASSERT_EQ(wp.size(), 5u);
  EXPECT_TRUE(wp.front().matrix() == path.front().matrix());
  EXPECT_TRUE(wp.back().matrix() == path.back().matrix());
  const Eigen::Vector2d expected[] = {{0, 0}, {0.5, 0}, {1, 0}, {1, 0.5}, {1, 1}};
  for (int i = 0; i < 5; ++i)
    EXPECT_LT((e.inverse(wp[i]) - expected[i]).norm(), 1e-5) << "waypoint " << i;
  EXPECT_NEAR(path_length(path), 2.0, 1e-5);
  EXPECT_THROW(resample_by_arc_length({}, 3), std::invalid_argument);
}

TEST(LatentPathPlanner, StraightLineInFreeSpaceHasKFromTheMotionLength) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  const auto r = planner.plan(e(0.1, 0.1), e(0.1, 0.7), PathOptions{});
  ASSERT_TRUE(r.found) << r.message;
  EXPECT_EQ(r.mode, PathMode::kStraight);
  EXPECT_TRUE(r.straight_valid);
  ASSERT_EQ(r.waypoints.size(), 13u);  // ceil(0.6 / 0.05) = 12 segments
  EXPECT_NEAR(e.inverse(r.waypoints[6]).y(), 0.4, 1e-5);  // evenly spaced
  EXPECT_DOUBLE_EQ(r.confidence, 1.0);
}

TEST(LatentPathPlanner, WithoutManifoldAlwaysStraight) {
  const Embedding e;
  const LatentPathPlanner planner(nullptr, 0.1);
  const auto r = planner.plan(e(0.2, 0.3), e(0.8, 0.3), PathOptions{});
  ASSERT_TRUE(r.found);
  EXPECT_EQ(r.mode, PathMode::kStraight);
  EXPECT_EQ(r.waypoints.size(), 7u);
}

class WallDetour : public ::testing::TestWithParam<std::string> {};

TEST_P(WallDetour, StraightLineThroughTheWallIsInvalidAndTheOmplPathIsValid) {
  const Embedding e;
  const auto m = shared_wall_manifold(e);
  const LatentPathPlanner planner(m);
  PathOptions o;
  o.planner = parse_path_planner(GetParam());
  o.max_segments = 64;
  o.time_limit_s = 5;
  const LatentState z0 = e(0.2, 0.3), zg = e(0.8, 0.3);
  const auto r = planner.plan(z0, zg, o);
  EXPECT_FALSE(r.straight_valid);
  ASSERT_TRUE(r.found) << r.message;
  EXPECT_EQ(r.mode, GetParam() == std::string("roadmap") ? PathMode::kRoadmap : PathMode::kOmpl);
  EXPECT_TRUE(r.waypoints.front().matrix() == z0.matrix());
  EXPECT_TRUE(r.waypoints.back().matrix() == zg.matrix());
  // Every chord is on the manifold, and in the 2-D world every waypoint is
  // free space; the path must go through the gap (y >= 0.8 near x = 0.5).
  double max_y = 0;
  for (size_t i = 0; i < r.waypoints.size(); ++i) {
    const Eigen::Vector2d p = e.inverse(r.waypoints[i]);
    max_y = std::max(max_y, p.y());
    if (i > 0) {
      EXPECT_TRUE(m->segment_valid(r.waypoints[i - 1].flat(), r.waypoints[i].flat())) << "chord " << i;
    }
  }
  EXPECT_GT(max_y, 0.75);
  // K comes from the detour's length, longer than the straight line.
  EXPECT_GT(r.length, 1.0);  // via the gap: ~1.28 in the plane, less the validity margin
  EXPECT_GE(static_cast<int>(r.waypoints.size()) - 1, static_cast<int>(std::ceil(r.length / 0.05)) - 1);
}

INSTANTIATE_TEST_SUITE_P(Planners, WallDetour, ::testing::Values("rrtconnect", "roadmap", "prm", "bitstar"));

TEST(LatentPathPlanner, PathPlannerNoneKeepsTheInvalidStraightLineAndSaysSo) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  PathOptions o;
  o.planner = PathPlanner::kNone;
  const auto r = planner.plan(e(0.2, 0.3), e(0.8, 0.3), o);
  ASSERT_TRUE(r.found);
  EXPECT_FALSE(r.straight_valid);
  EXPECT_EQ(r.mode, PathMode::kStraight);
  EXPECT_LT(r.confidence, 0.5);
}

TEST(LatentPathPlanner, OffManifoldGoalIsReachedThroughItsNearestData) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  PathOptions o;
  o.planner = PathPlanner::kRrtConnect;  // OMPL (the default is the roadmap)
  o.time_limit_s = 5;
  // A goal slightly off the data (outside the unit square), behind the wall.
  const auto r = planner.plan(e(0.2, 0.3), e(1.06, 0.3), o);
  ASSERT_TRUE(r.found) << r.message;
  EXPECT_EQ(r.mode, PathMode::kOmpl);
}

TEST(LatentPathPlanner, BadInputThrowsInvalidArgument) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  LatentState nan = e(0.1, 0.1);
  nan.matrix()(0, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(planner.plan(nan, e(0.1, 0.2), PathOptions{}), std::invalid_argument);
  EXPECT_THROW(planner.plan(e(0.1, 0.1), LatentState(1, 8), PathOptions{}), std::invalid_argument);
  EXPECT_THROW(planner.plan(LatentState(1, 8), LatentState(1, 8), PathOptions{}), std::invalid_argument);
  EXPECT_THROW(parse_path_planner("astar"), std::invalid_argument);  // an unknown name is refused where it is read
}

TEST(LatentPathPlanner, LatentsBeyondTheLimitsAreRefusedNamingTheLimit) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  auto refusal = [&](const LatentState& z0, const LatentState& zg, const PathOptions& o) -> std::string {
    try {
      planner.plan(z0, zg, o);
    } catch (const std::invalid_argument& err) {
      return err.what();
    }
    return "";
  };
  LatentState huge = e(0.2, 0.9);
  huge.matrix()(0, 0) += 1e6f;
  std::string m = refusal(e(0.2, 0.9), huge, PathOptions{});
  EXPECT_NE(m.find("goal latent has a value of magnitude"), std::string::npos) << m;
  EXPECT_NE(m.find("beyond the limit " + std::to_string(kMaxLatentAbs)), std::string::npos) << m;
  // Within kMaxLatentAbs but far off the data (its extent is ~1.5 here).
  LatentState off = e(0.2, 0.9);
  off.matrix()(1, 2) += 50.f;
  m = refusal(off, e(0.8, 0.9), PathOptions{});
  EXPECT_NE(m.find("start latent lies"), std::string::npos) << m;
  EXPECT_NE(m.find("from the nearest data latent, beyond the limit"), std::string::npos) << m;
  PathOptions o;
  o.max_segments = kMaxSegments + 1;
  m = refusal(e(0.2, 0.3), e(0.8, 0.3), o);
  EXPECT_NE(m.find("<= " + std::to_string(kMaxSegments)), std::string::npos) << m;
  o.max_segments = kMaxSegments;
  o.min_segments = kMaxSegments;
  EXPECT_EQ(refusal(e(0.2, 0.9), e(0.8, 0.9), o), "");
}

TEST(LatentPathPlanner, APassedDeadlineIsReportedByEveryPlanner) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  for (const std::string name : {"none", "roadmap", "rrtconnect", "bitstar"}) {
    PathOptions o;
    o.planner = parse_path_planner(name);
    o.deadline = Deadline::after_ms(1, Deadline::Clock::now() - std::chrono::seconds(1));
    const auto r = planner.plan(e(0.2, 0.3), e(0.8, 0.3), o);
    EXPECT_FALSE(r.found) << name;
    EXPECT_TRUE(r.deadline_exceeded) << name << ": " << r.message;
  }
}

TEST(LatentPathPlanner, AGenerousDeadlineLeavesEveryPathAsWithoutOne) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  for (const std::string name : {"none", "roadmap", "rrtconnect"}) {
    PathOptions o;
    o.planner = parse_path_planner(name);
    o.max_segments = 64;
    o.time_limit_s = 5;
    const auto a = planner.plan(e(0.2, 0.3), e(0.8, 0.3), o);
    o.deadline = Deadline::after_ms(600e3);
    const auto b = planner.plan(e(0.2, 0.3), e(0.8, 0.3), o);
    ASSERT_TRUE(a.found && b.found) << name << ": " << a.message << " / " << b.message;
    ASSERT_EQ(a.waypoints.size(), b.waypoints.size()) << name;
    for (size_t i = 0; i < a.waypoints.size(); ++i)
      EXPECT_TRUE(a.waypoints[i].matrix() == b.waypoints[i].matrix()) << name << " waypoint " << i;
  }
}

/// The wall detour by `planner_name` with `seed`, as bytes (every waypoint's floats).
std::string detour_bytes(const LatentPathPlanner& planner, const Embedding& e, uint64_t seed,
                         const std::string& planner_name = "rrtconnect") {
  PathOptions o;
  o.planner = parse_path_planner(planner_name);
  o.max_segments = 64;
  o.time_limit_s = 5;
  o.seed = seed;
  const auto r = planner.plan(e(0.2, 0.3), e(0.8, 0.3), o);
  EXPECT_TRUE(r.found) << r.message;
  std::string out;
  for (const auto& w : r.waypoints)
    out.append(reinterpret_cast<const char*>(w.matrix().data()), sizeof(float) * static_cast<size_t>(w.size()));
  return out;
}

constexpr const char* kSeedChildEnv = "STAMO_OMPL_SEED_CHILD_OUT";

// issue 23 section 3: OMPL was seeded once per process, so a served "rrtconnect" plan depended on
// what the process had planned before. Every query now seeds its own generators.
TEST(OmplSeeding, TheSameQueryGivesTheSameRrtConnectAndBitStarPathsWhateverWasPlannedBefore) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  for (const std::string name : {"rrtconnect", "bitstar"}) {
    const std::string first = detour_bytes(planner, e, 11, name);
    for (const uint64_t s : {1, 2, 3}) detour_bytes(planner, e, s, s == 2 ? "bitstar" : "rrtconnect");
    EXPECT_EQ(detour_bytes(planner, e, 11, name), first) << name << ": the path depends on the history";
    EXPECT_NE(detour_bytes(planner, e, 12, name), first) << name << ": the seed plays no part";
  }
}

TEST(OmplSeeding, TheSameQueryGivesTheSameRrtConnectPathInAnotherProcess) {
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  for (const uint64_t s : {5, 6}) detour_bytes(planner, e, s);  // a history the child does not have
  const std::string here = detour_bytes(planner, e, 11);
  const auto file = std::filesystem::temp_directory_path() / ("stamo_ompl_seed_child_" + std::to_string(getpid()));
  std::filesystem::remove(file);
  const std::string cmd = std::string(kSeedChildEnv) + "=" + file.string() + " " +
                          std::filesystem::read_symlink("/proc/self/exe").string() +
                          " --gtest_also_run_disabled_tests"
                          " --gtest_filter=OmplSeeding.DISABLED_ChildPlansTheQueryFirstAfterAnotherGlobalSeed"
                          " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(file, std::ios::binary);
  const std::string there((std::istreambuf_iterator<char>(in)), {});
  std::filesystem::remove(file);
  ASSERT_FALSE(there.empty()) << "the child wrote nothing";
  EXPECT_EQ(there, here) << "the other process planned another path";
}

// Not a test of its own: the child process of OmplSeeding.TheSameQueryGivesTheSameRrtConnectPathInAnotherProcess
// (a fresh process, another OMPL global seed, the query first), which runs this binary with
// --gtest_also_run_disabled_tests and this filter. DISABLED_ so that neither gtest nor ctest runs it
// alone (ctest lists it as "Not Run (Disabled)"); run alone anyway, it skips.
TEST(OmplSeeding, DISABLED_ChildPlansTheQueryFirstAfterAnotherGlobalSeed) {
  const char* out = std::getenv(kSeedChildEnv);
  if (!out) GTEST_SKIP() << "run by OmplSeeding.TheSameQueryGivesTheSameRrtConnectPathInAnotherProcess";
  configure_ompl(987654321, false);
  const Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  std::ofstream(out, std::ios::binary) << detour_bytes(planner, e, 11);
}

}  // namespace
}  // namespace stamo

namespace stamo {
namespace {

TEST(SubdivideEdges, KeepsEveryVertexAndSharesSegmentsByLength) {
  auto at = [](float x, float y) { return LatentState::from_flat(Eigen::Vector2f(x, y), 1, 2); };
  // An L-shaped polyline: edge lengths 3 and 1.
  const std::vector<LatentState> path = {at(0, 0), at(3, 0), at(3, 1)};
  const auto wp = subdivide_edges(path, 4);
  ASSERT_EQ(wp.size(), 5u);
  EXPECT_EQ(wp[0].flat(), path[0].flat());
  EXPECT_EQ(wp[3].flat(), path[1].flat());  // the corner is a waypoint: 3 segments on the long edge
  EXPECT_EQ(wp[4].flat(), path[2].flat());
  EXPECT_NEAR(wp[1].flat()[0], 1.0f, 1e-6f);
  EXPECT_NEAR(wp[2].flat()[0], 2.0f, 1e-6f);
  // Every edge gets at least one segment, however short.
  const auto two = subdivide_edges({at(0, 0), at(100, 0), at(100, 0.001f)}, 2);
  ASSERT_EQ(two.size(), 3u);
  EXPECT_EQ(two[1].flat(), (Eigen::Vector2f(100, 0)));
  EXPECT_THROW(subdivide_edges(path, 1), std::invalid_argument);
  EXPECT_THROW(subdivide_edges({}, 3), std::invalid_argument);
  EXPECT_EQ(subdivide_edges({at(1, 1)}, 3).size(), 4u);
}

}  // namespace
}  // namespace stamo

namespace stamo {
namespace {

// PathOptions::max_checks bounds a query's work by counts: below the cap the query is the uncapped
// one; at a smaller cap it ends not found, naming the cap, having spent no more than the cap plus one
// chord's points; and the same capped query stops at the same point every time.
class PathWorkCap : public ::testing::TestWithParam<std::string> {};

TEST_P(PathWorkCap, AQueryStopsAtItsCapNamingItAndBelowTheCapItIsTheUncappedQuery) {
  const testing::Embedding e;
  const LatentPathPlanner planner(shared_wall_manifold(e));
  PathOptions o;
  o.planner = parse_path_planner(GetParam());
  o.max_segments = 64;
  o.time_limit_s = 5;
  const LatentState z0 = e(0.2, 0.3), zg = e(0.8, 0.3);  // through the wall's gap: a detour
  const LatentPathResult free_run = planner.plan(z0, zg, o);
  ASSERT_TRUE(free_run.found) << free_run.message;
  ASSERT_GT(free_run.checks, 10);

  o.max_checks = free_run.checks;  // exactly the work it needs
  const LatentPathResult at_cap = planner.plan(z0, zg, o);
  ASSERT_TRUE(at_cap.found) << at_cap.message;
  EXPECT_FALSE(at_cap.work_exhausted);
  EXPECT_EQ(at_cap.checks, free_run.checks);
  ASSERT_EQ(at_cap.waypoints.size(), free_run.waypoints.size());
  for (size_t i = 0; i < at_cap.waypoints.size(); ++i)
    EXPECT_TRUE(at_cap.waypoints[i].matrix() == free_run.waypoints[i].matrix()) << i;

  o.max_checks = free_run.checks / 2;
  const LatentPathResult cut = planner.plan(z0, zg, o);
  EXPECT_FALSE(cut.found);
  EXPECT_TRUE(cut.work_exhausted);
  EXPECT_FALSE(cut.deadline_exceeded);
  EXPECT_NE(cut.message.find("max_path_checks"), std::string::npos) << cut.message;
  EXPECT_NE(cut.message.find(std::to_string(o.max_checks)), std::string::npos) << cut.message;
  // A chord through the unit square spends at most sqrt(2) / resolution + 1 points past the cap.
  EXPECT_LE(cut.checks, o.max_checks + 200);
  const LatentPathResult again = planner.plan(z0, zg, o);
  EXPECT_EQ(again.checks, cut.checks);
  EXPECT_EQ(again.message, cut.message);

  o.max_checks = -1;
  EXPECT_THROW(planner.plan(z0, zg, o), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Planners, PathWorkCap, ::testing::Values("rrtconnect", "roadmap"));

}  // namespace
}  // namespace stamo

namespace stamo {
namespace {

TEST(PlanEnums, EveryNameParsesToTheValueThatPrintsIt) {
  for (const std::string& name : path_planner_names()) EXPECT_EQ(to_string(parse_path_planner(name)), name);
  EXPECT_EQ(path_planner_names(), (std::vector<std::string>{"rrtconnect", "roadmap", "prm", "bitstar", "none"}));
  for (const char* name : {"none", "cem"}) EXPECT_EQ(to_string(parse_plan_search(name)), name);
  for (const char* name : {"line", "graph"}) EXPECT_EQ(to_string(parse_search_seed(name)), name);
  for (const char* name : {"cem", "gd"}) EXPECT_EQ(to_string(parse_dynamics_method(name)), name);
  for (const char* name : {"last", "all"}) EXPECT_EQ(to_string(parse_dynamics_objective(name)), name);
}

TEST(PlanEnums, AnUnknownNameIsRefusedNamingItAndTheValidNames) {
  auto message = [](auto parse, const char* name) {
    try {
      (void)parse(name);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const std::string p = message(parse_path_planner, "astar");
  EXPECT_NE(p.find("'astar'"), std::string::npos) << p;
  EXPECT_NE(p.find("rrtconnect, roadmap, prm, bitstar, none"), std::string::npos) << p;
  EXPECT_NE(message(parse_plan_search, "mppi").find("'mppi' (none, cem)"), std::string::npos);
  EXPECT_NE(message(parse_search_seed, "tree").find("unknown search seed 'tree' (line, graph)"), std::string::npos);
  EXPECT_NE(message(parse_dynamics_method, "adam").find("'adam' (cem, gd)"), std::string::npos);
  EXPECT_NE(message(parse_dynamics_objective, "first").find("'first' (last, all)"), std::string::npos);
  EXPECT_NE(message(parse_path_planner, "Roadmap").find("unknown"), std::string::npos) << "names are case-sensitive";
}

TEST(PlanEnums, ThePlanCallAndThePathQueryHaveTheSameDefaultPathPlanner) {
  EXPECT_EQ(PlanOptions{}.path_planner, kDefaultPathPlanner);
  EXPECT_EQ(PathOptions{}.planner, kDefaultPathPlanner);
  EXPECT_FALSE(PlanOptions{}.search.has_value()) << "the bundle's default search";
  EXPECT_FALSE(PlanOptions{}.search_seed.has_value()) << "the bundle's default search seed";
  EXPECT_EQ(DynamicsSearchOptions{}.method, DynamicsMethod::kCem);
  EXPECT_EQ(DynamicsSearchOptions{}.objective, DynamicsObjective::kLast);
}

TEST(PlanEnums, JsonSpellsThemByNameAndReadsOnlyTheNames) {
  // Reports and manifests carry the names, never the enums' numbers.
  EXPECT_EQ(nlohmann::json(PathPlanner::kBitStar), "bitstar");
  EXPECT_EQ(nlohmann::json(PlanSearch::kCem), "cem");
  EXPECT_EQ(nlohmann::json(SearchSeed::kGraph), "graph");
  EXPECT_EQ(nlohmann::json(DynamicsMethod::kGd), "gd");
  EXPECT_EQ(nlohmann::json(DynamicsObjective::kAll), "all");
  EXPECT_EQ(nlohmann::json("prm").get<PathPlanner>(), PathPlanner::kPrm);
  EXPECT_THROW((void)nlohmann::json("astar").get<PathPlanner>(), std::invalid_argument);
  EXPECT_THROW((void)nlohmann::json(1).get<PlanSearch>(), std::invalid_argument);
  DynamicsSearchOptions o;
  try {
    from_json(nlohmann::json::parse(R"({"method": "adam"})"), o);
    ADD_FAILURE() << "method 'adam' read";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("DynamicsSearchOptions: unknown dynamics search method 'adam' (cem, gd)"),
              std::string::npos)
        << e.what();
  }
  from_json(nlohmann::json::parse(R"({"method": "gd", "objective": "all"})"), o);
  EXPECT_EQ(o.method, DynamicsMethod::kGd);
  EXPECT_EQ(o.objective, DynamicsObjective::kAll);
}

TEST(PlanEnums, EveryEnumReaderRefusesANonStringNamingTheFieldAndTheValue) {
  const auto message = [](auto read) {
    try {
      read();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const nlohmann::json three = 3;
  for (const auto& [m, field] :
       {std::pair{message([&] { (void)three.get<PathPlanner>(); }), "path planner"},
        std::pair{message([&] { (void)three.get<PlanSearch>(); }), "search"},
        std::pair{message([&] { (void)three.get<SearchSeed>(); }), "search seed"},
        std::pair{message([&] { (void)three.get<SeedSpacing>(); }), "search seed spacing"},
        std::pair{message([&] { (void)three.get<RefinerAlgorithm>(); }), "refiner: algorithm"},
        std::pair{message([&] { (void)three.get<DynamicsMethod>(); }), "method"},
        std::pair{message([&] { (void)three.get<DynamicsObjective>(); }), "objective"}})
    EXPECT_EQ(m, std::string(field) + " must be a name (a JSON string), not 3");
}

TEST(PathOptions, ValidateNamesTheFirstBadField) {
  PathOptions o;
  EXPECT_NO_THROW(o.validate());
  o.time_limit_s = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = PathOptions{};
  o.fallback_time_limit_s = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = PathOptions{};
  o.max_segments = kMaxSegments + 1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = PathOptions{};
  o.max_checks = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
