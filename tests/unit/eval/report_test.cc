#include "stamo/eval/report.h"

#include <gtest/gtest.h>

#include <fstream>

#include "stamo/eval/report_table.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

/// An old-schema `stamo compare --json-out` part: episodes first .. first + n - 1, even ones succeed,
/// each with calls of `call_ms`.
json old_part(int first, int n, double stamo_ms = 2, double dwm_ms = 2000) {
  json j = {{"env", "wall"}, {"model", "models/wall"}, {"seed", 1000}, {"goals", "dset"}, {"step_budget", 100},
            {"replan_every_chunks", 1}, {"first_episode", first}, {"episodes", n}, {"stamo_path", "roadmap"},
            {"stamo_refiner", "mma"}, {"dinowm_options", {{"method", "cem"}, {"samples", 300}}}};
  for (const auto& [m, ms] : {std::pair<std::string, double>{"stamo-mpc", stamo_ms}, {"dinowm-mpc", dwm_ms}}) {
    json eps = json::array();
    for (int e = first; e < first + n; ++e)
      eps.push_back({{"episode", e}, {"success", e % 2 == 0}, {"steps", 10 + e}, {"plan_ms", 2 * ms},
                     {"final_distance", 0.1 * e}, {"call_ms", {ms, ms}}});
    j["methods"][m] = {{"successes", -1}, {"per_episode", eps}};  // stored figures are not trusted
  }
  return j;
}

TEST(Report, OldCompareReportsReadAsRecordsAndSettingsWithFiguresRecomputed) {
  const Report r = report_from_json(old_part(0, 4), "p.json");
  ASSERT_EQ(r.methods.size(), 2u);
  EXPECT_EQ(r.methods[0].name, "stamo-mpc");  // report order: StaMo first
  EXPECT_EQ(r.methods[0].settings["path_planner"], "roadmap");
  EXPECT_EQ(r.methods[0].settings["mode"], "mpc");
  EXPECT_EQ(r.methods[1].settings["samples"], 300);
  EXPECT_EQ(r.header["seed"], 1000);
  const MethodAggregate a = aggregate(r.methods[0]);
  EXPECT_EQ(a.successes, 2);
  EXPECT_EQ(a.plans, 8);
  EXPECT_DOUBLE_EQ(a.steps_mean, 11.5);
  EXPECT_EQ(r.methods[0].episodes[3].seed, 1000ull * 1000003ull + 3);
  EXPECT_DOUBLE_EQ(speed_ratio(r, "mpc"), 1000.0);
}

TEST(Report, OldEvalReportsReadAsOneStamoMethod) {
  const json old = {{"env", "reach"}, {"seed", 100}, {"mode", "open"}, {"path_planner", "none"},
                    {"per_episode",
                     {{{"seed", 5}, {"success", true}, {"steps", 9}, {"plans", 1}, {"ompl_plans", 0},
                       {"final_distance", 0.01}, {"message", ""}},
                      {{"seed", 6}, {"success", false}, {"steps", 0}, {"plans", 1}, {"ompl_plans", 0},
                       {"final_distance", 0.3}, {"message", "plan failed: no_path: x"}}}}};
  const Report r = report_from_json(old, "e.json");
  ASSERT_EQ(r.methods.size(), 1u);
  EXPECT_EQ(r.methods[0].name, "stamo-open");
  EXPECT_EQ(r.methods[0].settings["path_planner"], "none");
  const MethodAggregate a = aggregate(r.methods[0]);
  EXPECT_EQ(a.successes, 1);
  EXPECT_EQ(a.failed_plans, 1);
  EXPECT_EQ(r.methods[0].episodes[1].seed, 6u);
}

TEST(Report, TheJsonOfAReportReadsBackToTheSameRecords) {
  const Report r = report_from_json(old_part(2, 3), "p.json");
  const json j = report_to_json(r);
  EXPECT_EQ(j["schema"], kReportSchema);
  EXPECT_EQ(j["aggregates"]["stamo-mpc"]["successes"], 2);  // episodes 2 and 4
  const Report back = report_from_json(j, "j");
  EXPECT_EQ(report_to_json(back), j);
}

TEST(Report, MergeJoinsPartsInEpisodeOrderAndRefusesOverlapOrOtherSettings) {
  const Report a = report_from_json(old_part(3, 3), "a"), b = report_from_json(old_part(0, 3), "b");
  const Report m = merge_reports({a, b}, {"a", "b"});
  EXPECT_EQ(m.header["episodes"], 6);
  EXPECT_EQ(m.header["episode_indices"], json({0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(m.header["kind"], "merge");
  ASSERT_EQ(m.methods[0].episodes.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m.methods[0].episodes[static_cast<size_t>(i)].episode, i);
  EXPECT_EQ(aggregate(m.methods[0]).successes, 3);
  try {
    merge_reports({a, report_from_json(old_part(5, 2), "c")}, {"a", "c"});
    FAIL() << "episode 5 is in both";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "episode 5 is in both a and c");
  }
  json other = old_part(10, 1);
  other["stamo_path"] = "rrtconnect";
  EXPECT_THROW(merge_reports({a, report_from_json(other, "d")}, {"a", "d"}), std::invalid_argument);
  other = old_part(10, 1);
  other["seed"] = 1;
  EXPECT_THROW(merge_reports({a, report_from_json(other, "e")}, {"a", "e"}), std::invalid_argument);
}

TEST(Report, CombineReplacesTheRerunMethodAndKeepsTheOthersAsMeasured) {
  const Report old = report_from_json(old_part(0, 4, 2, 2000), "old");
  json rerun = old_part(0, 4, 5, 2000);
  rerun["methods"].erase("dinowm-mpc");
  for (auto& e : rerun["methods"]["stamo-mpc"]["per_episode"]) e["success"] = true;  // the re-run succeeds everywhere
  const Report c = combine_reports({old, report_from_json(rerun, "new")}, {"old", "new"});
  EXPECT_EQ(c.header["kind"], "combine");
  EXPECT_EQ(c.header["combined_from"], json({{"stamo-mpc", "new"}, {"dinowm-mpc", "old"}}));
  ASSERT_NE(c.method("stamo-mpc"), nullptr);
  ASSERT_NE(c.method("dinowm-mpc"), nullptr);
  EXPECT_EQ(aggregate(*c.method("stamo-mpc")).successes, 4);
  EXPECT_EQ(aggregate(*c.method("dinowm-mpc")).successes, 2);
  // Other episodes, or another seed, are refused.
  json fewer = rerun;
  fewer["methods"]["stamo-mpc"]["per_episode"].erase(3);
  EXPECT_THROW(combine_reports({old, report_from_json(fewer, "f")}, {"old", "f"}), std::invalid_argument);
  json seed = rerun;
  seed["seed"] = 7;
  EXPECT_THROW(combine_reports({old, report_from_json(seed, "s")}, {"old", "s"}), std::invalid_argument);
}

TEST(Report, WhatIsNotAReportIsRefusedNamingTheSource) {
  try {
    report_from_json(json{{"env", "reach"}}, "x.json");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: not a stamo compare report"), std::string::npos) << e.what();
  }
  EXPECT_THROW(report_from_json(json::array(), "y"), std::invalid_argument);
  json bad = old_part(0, 1);
  bad["methods"]["stamo-mpc"]["per_episode"][0]["steps"] = "many";
  EXPECT_THROW(report_from_json(bad, "z"), std::invalid_argument);
}

// The README's table: one row per environment from <env>.json, else the largest <env>.first<N>.json.
TEST(ReportTable, ARowPerEnvironmentFromItsFullReportOrTheLargestPrefix) {
  const fs::path d = test_temp_dir();
  auto write = [&](const std::string& name, int n) {
    json j = old_part(0, n);
    for (const char* m : {"stamo-open", "dinowm-open"}) j["methods"][m] = j["methods"][std::string(m) == "stamo-open" ? "stamo-mpc" : "dinowm-mpc"];
    j["env"] = name.substr(0, name.find('.'));
    std::ofstream(d / name) << j.dump();
  };
  write("reach.json", 4);
  write("push_cube.first2.json", 2);
  write("push_cube.first3.json", 3);
  const std::string t = compare_table(d);
  EXPECT_NE(t.find("| reach (4) | 2/4 | **2/4** | 2/4 | 2/4 | met (2 vs 2) | 2.0 ms / 2.0 ms / 2.0 s / 2.0 s | "
                   "1000x / 1000x | `reach.json` |"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("| push_cube (3) | 2/3 | **2/3** | 2/3 | 2/3 | met (2 vs 2); double: not shown |"), std::string::npos)
      << t;
  EXPECT_NE(t.find("| wall | not run | | | | | | | |"), std::string::npos) << t;
  EXPECT_THROW(compare_table(d / "missing"), std::invalid_argument);
}

// Success only, with DINO-WM's protocol per mode read from its recorded settings.
TEST(ReportTable, SuccessTableShowsEachModesDinoWmProtocolAndNoCallTimes) {
  const fs::path d = test_temp_dir("successes");
  json j = old_part(0, 4);
  j["methods"]["stamo-open"] = j["methods"]["stamo-mpc"];
  j["methods"]["dinowm-open"] = j["methods"]["dinowm-mpc"];
  j["env"] = "reach";
  j["dinowm_options"] = {{"method", "cem"}, {"samples", 300}, {"topk", 30}, {"iterations", 10}, {"horizon", "auto"},
                         {"objective", "last"}};
  std::ofstream(d / "reach.json") << j.dump();
  const std::string t = success_table(d);
  EXPECT_NE(t.find("| reach (4) | 2/4 | **2/4** | 2/4 | 2/4 | met (2 vs 2) | CEM 300/30 x 10 it, H auto, last | "
                   "CEM 300/30 x 10 it, H auto, last | `reach.json` |"),
            std::string::npos)
      << t;
  EXPECT_EQ(t.find(" s |"), std::string::npos) << t;  // no call time in it
  EXPECT_NE(t.find("| wall | not run |"), std::string::npos) << t;
  EXPECT_EQ(dinowm_protocol_text(json::object()), "-");
}

// Speed: one row per mode that has both planners, the ratio judged against 1000x.
TEST(ReportTable, RatioTableJudgesEachModesCallRatioAgainst1000x) {
  const fs::path d = test_temp_dir("ratios");
  std::ofstream(d / "fast.json") << old_part(0, 4, 2, 3000).dump();  // 1500x
  std::ofstream(d / "slow.json") << old_part(0, 4, 20, 3000).dump();  // 150x
  const std::string t = ratio_table({{"fast.json", ""}, report_and_mode("slow.json:mpc")}, d);
  EXPECT_NE(t.find("| `fast.json` | wall | mpc | 4 | 2.0 ms (8) | 3.0 s (8) | 1500x (met) | CEM 300 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| `slow.json` | wall | mpc | 4 | 20.0 ms (8) | 3.0 s (8) | 150x (missed) |"), std::string::npos) << t;
  EXPECT_EQ(t.find("| open |"), std::string::npos) << t;
  // A ratio of two methods from different runs of a combined report says so.
  Report mixed = report_from_json(old_part(0, 4, 2, 3000), "fast.json");
  mixed.header["combined_from"] = {{"stamo-mpc", "a.json"}, {"dinowm-mpc", "b.json"}};
  EXPECT_FALSE(ratio_from_one_run(mixed, "mpc"));
  std::ofstream(d / "mixed.json") << report_to_json(mixed).dump();
  EXPECT_NE(ratio_table({{"mixed.json", ""}}, d).find("1500x (met; separate runs)"), std::string::npos);
  mixed.header["combined_from"]["dinowm-mpc"] = "a.json";
  EXPECT_TRUE(ratio_from_one_run(mixed, "mpc"));
  json lone = old_part(0, 4);
  lone["methods"].erase("dinowm-mpc");
  std::ofstream(d / "lone.json") << lone.dump();
  EXPECT_THROW(ratio_table({{"lone.json", ""}}, d), std::invalid_argument);
  EXPECT_THROW(ratio_table({report_and_mode("fast.json:open")}, d), std::invalid_argument);  // no open pair
  EXPECT_EQ(report_and_mode("a/b.json:mpc"), (std::pair<fs::path, std::string>{"a/b.json", "mpc"}));
  EXPECT_EQ(report_and_mode("a/b.json"), (std::pair<fs::path, std::string>{"a/b.json", ""}));
}

}  // namespace
}  // namespace stamo
