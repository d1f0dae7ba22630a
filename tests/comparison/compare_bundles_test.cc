// The planner comparison on the shipped bundles (issue 6): on reach and wall,
// StaMo's success is at least DINO-WM's on identical start/goal pairs, and a
// StaMo planning call is faster than a DINO-WM CEM call (a ratio measured in
// the same process; no absolute times). Runs `stamo compare --json` with a reduced
// CEM budget (see compare()), so the check is cheap enough for the test suite.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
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

// Closed loop on a seeded reach subset, both planners replanning every chunk, DINO-WM with its "all"
// objective (with "last" its MPC reached 1/10 on reach with the full budget: docs/history.md). One run,
// two claims:
// - the baseline's health: DINO-WM MPC succeeds in at least 80% of the episodes (4/4 on 2026-12-16), so
//   a broken baseline (a predictor, search or episode loop that no longer reaches goals) cannot make
//   the comparison pass unnoticed;
// - StaMo MPC succeeds at least as often, and its plan call is faster (ratio measured in one process;
//   8349x on 2026-12-16).
TEST(CompareBundles, OnASeededReachSubsetDinoWmMpcReaches80PercentAndStamoMpcAtLeastAsOftenAndFaster) {
  if (!shipped("reach")) GTEST_SKIP() << "models/reach has no heads + predictor yet";
  const auto j = compare("reach", "stamo-mpc,dinowm-mpc", "--dinowm-objective all");
  const auto& s = j["aggregates"]["stamo-mpc"];
  const auto& d = j["aggregates"]["dinowm-mpc"];
  EXPECT_EQ(d["episodes"].get<int>(), 4);
  EXPECT_GE(d["success_rate"].get<double>(), 0.8) << "the DINO-WM baseline is broken:\n" << j["markdown"].get<std::string>();
  EXPECT_GE(s["success_rate"].get<double>(), d["success_rate"].get<double>()) << j.dump(2);
  EXPECT_GT(j["aggregates"]["speed_ratio_mpc_p50"].get<double>(), 1.0) << j.dump(2);
}

}  // namespace
