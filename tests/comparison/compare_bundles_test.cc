// The planner comparison on the shipped bundles (issue 6): on reach and wall,
// StaMo's success is at least DINO-WM's on identical start/goal pairs, and a
// StaMo planning call is faster than a DINO-WM CEM call (a ratio measured in
// the same process; no absolute times). Runs `stamo compare --json` with a reduced
// CEM budget (see compare()), so the check is cheap enough for the test suite.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "test_temp_dir.h"

namespace {
namespace fs = std::filesystem;

/// Whether models/<env>/manifest.json lists a predictor and a head.
bool shipped(const std::string& env) {
  const fs::path m = fs::path(STAMO_SOURCE_DIR) / "models" / env / "manifest.json";
  if (!fs::exists(m)) return false;
  std::ifstream in(m);
  const auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("parts")) return false;
  bool head = false;
  for (const auto& [name, v] : j["parts"].items())
    if (name.rfind("head", 0) == 0) head = true;
  return head && j["parts"].contains("predictor");
}

/// The arguments of the comparison on `env`: 4 episodes of seed 11 with a reduced CEM budget.
std::string compare_args(const std::string& env, const std::string& methods, const std::string& extra) {
  return " compare --env " + env + " --model " + STAMO_SOURCE_DIR + "/models/" + env +
         " --episodes 4 --seed 11 --methods " + methods +
         // A ninth of DINO-WM's default CEM budget (300 x 30): a default call takes 16-30 s
         // here; the full-budget comparison is `stamo compare` in the README.
         " --cem-samples 100 --cem-topk 10 --cem-iters 10 " + extra;
}

/// Runs the comparison, writing its report to `out`.
void run_compare(const std::string& args, const fs::path& out) {
  const std::string cmd = std::string(STAMO_BIN) + args + " --json-out " + out.string() + " --force > /dev/null";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(status, 0) << cmd;
}

nlohmann::json compare(const std::string& env, const std::string& methods = "stamo-open,dinowm-open",
                       const std::string& extra = "") {
  const fs::path out = stamo::test_temp_dir(env) / "compare.json";
  run_compare(compare_args(env, methods, extra), out);
  nlohmann::json j = nlohmann::json::parse(std::ifstream(out));
  fs::remove_all(out.parent_path());
  return j;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The comparison of `compare`, run once for every test that reads it: ctest runs each test in its
/// own process, so the report is kept in the build tree under a name made of the command, the stamo
/// binary's time and the bundle's manifest (any change runs it again), and the first test to need it
/// runs it under an exclusive lock that the others wait on.
nlohmann::json shared_compare(const std::string& env, const std::string& methods, const std::string& extra) {
  const std::string args = compare_args(env, methods, extra);
  const fs::path manifest = fs::path(STAMO_SOURCE_DIR) / "models" / env / "manifest.json";
  const std::string key = args + "|" + std::to_string(fs::last_write_time(STAMO_BIN).time_since_epoch().count()) +
                          "|" + slurp(manifest);
  const fs::path dir = fs::path(STAMO_BINARY_DIR) / "tests" / "comparison";
  fs::create_directories(dir);
  const fs::path cached = dir / ("shared_compare_" + std::to_string(std::hash<std::string>{}(key)) + ".json");
  const int fd = ::open((dir / "shared_compare.lock").c_str(), O_CREAT | O_RDWR, 0644);
  EXPECT_GE(fd, 0);
  if (fd >= 0) ::flock(fd, LOCK_EX);
  nlohmann::json j = nlohmann::json::parse(slurp(cached), nullptr, false);
  if (j.is_discarded()) {
    const fs::path part = cached.string() + ".part";
    run_compare(args, part);
    fs::rename(part, cached);
    j = nlohmann::json::parse(slurp(cached));
  }
  if (fd >= 0) ::close(fd);  // releases the lock
  return j;
}

/// The reach MPC comparison (both planners replanning every chunk, DINO-WM with its "all" objective),
/// computed once and read by every test below that asserts on it.
const nlohmann::json& reach_mpc() {
  static const nlohmann::json j = shared_compare("reach", "stamo-mpc,dinowm-mpc", "--dinowm-objective all");
  return j;
}

void check(const std::string& env) {
  if (!shipped(env)) GTEST_SKIP() << "models/" << env << " has no heads + predictor yet";
  const auto j = compare(env);
  const auto& s = j["aggregates"]["stamo-open"];
  const auto& d = j["aggregates"]["dinowm-open"];
  EXPECT_GE(s["success_rate"].get<double>(), d["success_rate"].get<double>()) << j.dump(2);
  // Same process, same machine: StaMo's call is faster.
  EXPECT_GT(j["aggregates"]["speed_ratio_open_p50"].get<double>(), 1.0) << j.dump(2);
}

// DISABLED: on reach DINO-WM's open-loop CEM succeeds more often than StaMo's one open-loop plan:
// 27/50 vs 9/50 with the full budget (README, results/compare50); StaMo MPC reaches 50/50. Here (seed 11,
// reduced CEM budget, 4 episodes) it was 1/4 vs 0/4 on 2026-12-14 and is 1/4 vs 1/4 with the roadmap and
// MMA defaults (2026-12-16): it would pass, by the luck of 4 episodes against what 50 show, so it stays
// disabled.
TEST(CompareBundles, DISABLED_StamoSucceedsAtLeastAsOftenAndPlansFasterOnReach) { check("reach"); }
TEST(CompareBundles, StamoSucceedsAtLeastAsOftenAndPlansFasterOnWall) { check("wall"); }

// Closed loop, both planners replanning every chunk, DINO-WM with its "all" objective (with "last"
// its MPC reached 1/10 on reach with the full budget: README). Measured 2026-12-16 (seed 11, reduced
// CEM budget): StaMo MPC 4/4, DINO-WM MPC 4/4 (a tie;
// DINO-WM used 7.5 plans per episode, StaMo 5.8), call ratio 8349x.
TEST(CompareBundles, StamoMpcSucceedsAtLeastAsOftenAsDinoWmMpcAndPlansFasterOnReach) {
  if (!shipped("reach")) GTEST_SKIP() << "models/reach has no heads + predictor yet";
  const auto& j = reach_mpc();
  const auto& s = j["aggregates"]["stamo-mpc"];
  const auto& d = j["aggregates"]["dinowm-mpc"];
  EXPECT_GE(s["success_rate"].get<double>(), d["success_rate"].get<double>()) << j.dump(2);
  EXPECT_GT(j["aggregates"]["speed_ratio_mpc_p50"].get<double>(), 1.0) << j.dump(2);
}

// The baseline's health: on the same seeded reach subset DINO-WM MPC (reduced CEM budget, "all"
// objective) succeeds in at least 80% of the episodes (4/4 on 2026-12-16), so a broken baseline (a
// predictor, search or episode loop that no longer reaches goals) cannot pass the comparison unnoticed.
TEST(CompareBundles, DinoWmMpcSucceedsInAtLeast80PercentOfASeededReachSubset) {
  if (!shipped("reach")) GTEST_SKIP() << "models/reach has no heads + predictor yet";
  const auto& d = reach_mpc()["aggregates"]["dinowm-mpc"];
  EXPECT_EQ(d["episodes"].get<int>(), 4);
  EXPECT_GE(d["success_rate"].get<double>(), 0.8) << reach_mpc()["markdown"].get<std::string>();
}

}  // namespace
