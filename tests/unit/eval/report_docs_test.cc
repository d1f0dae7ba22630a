#include "stamo/eval/report_docs.h"

#include <gtest/gtest.h>

#include <fstream>

#include "stamo/eval/report.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

/// Writes a one-method report with `successes` of 4 episodes under root/results/x/name.
void write_report(const fs::path& root, const std::string& name, int successes) {
  Report r;
  r.header = {{"env", "wall"}, {"model", "models/wall"}, {"seed", 100}, {"episodes", 4}, {"date", "2026-12-18T00:00:00Z"}};
  MethodReport m;
  m.name = "stamo-mpc";
  m.settings = {{"mode", "mpc"}, {"path_planner", "roadmap"}};
  for (int e = 0; e < 4; ++e) {
    EpisodeRecord rec;
    rec.episode = e;
    rec.success = e < successes;
    rec.steps = 20;
    rec.plans = 2;
    rec.call_ms = {3.0, 5.0};
    rec.plan_ms = 8;
    m.episodes.push_back(rec);
  }
  r.methods.push_back(m);
  fs::create_directories(root / "results/x");
  std::ofstream(root / "results/x" / name) << report_to_json(r).dump();
}

TEST(ReportDocs, RunsTableHasARowPerMethodWithItsSuccessSettingsAndDate) {
  const fs::path root = test_temp_dir("runs");
  write_report(root, "a.json", 3);
  const std::string t = runs_table({"results/x/a.json"}, root);
  EXPECT_NE(t.find("| `results/x/a.json` | stamo-mpc | 3/4 | 20.0 | 2.0 | 4.0 ms |"), std::string::npos) << t;
  EXPECT_NE(t.find("path_planner=roadmap"), std::string::npos) << t;
  EXPECT_NE(t.find("| 2026-12-18 |"), std::string::npos) << t;
}

TEST(ReportDocs, AStaleTableIsNamedAndRegeneratedAndAFreshOneIsLeftAlone) {
  const fs::path root = test_temp_dir("stale");
  write_report(root, "a.json", 3);
  write_report(root, "b.json", 1);
  const std::string doc = "# T\n\n<!-- generated: stamo report runs results/x/*.json -->\n| old |\n|---|\n\ntext after\n";
  const GeneratedTables g = regenerate_tables(doc, "doc.md", root);
  EXPECT_EQ(g.blocks, 1);
  ASSERT_EQ(g.stale.size(), 1u);
  EXPECT_NE(g.stale[0].find("doc.md:3"), std::string::npos) << g.stale[0];
  EXPECT_NE(g.text.find("| `results/x/a.json` | stamo-mpc | 3/4 |"), std::string::npos) << g.text;
  EXPECT_NE(g.text.find("| `results/x/b.json` | stamo-mpc | 1/4 |"), std::string::npos) << g.text;  // '*' sorted
  EXPECT_EQ(g.text.find("| old |"), std::string::npos);
  EXPECT_NE(g.text.find("\n\ntext after\n"), std::string::npos);
  const GeneratedTables again = regenerate_tables(g.text, "doc.md", root);
  EXPECT_TRUE(again.stale.empty());
  EXPECT_EQ(again.text, g.text);
  // A changed report makes the table stale again.
  write_report(root, "b.json", 2);
  EXPECT_EQ(regenerate_tables(g.text, "doc.md", root).stale.size(), 1u);
}

TEST(ReportDocs, BenchTableKeepsTheMatchingBenchmarkLinesAsPrinted) {
  const std::string log =
      "Load Average: 1.03\nBenchmark   Time   CPU   Iterations\n"
      "BM_EncodeOne      0.534 ms        0.534 ms         1326\n"
      "BM_BundlePlan/reach/1   1.61 ms   1.58 ms   483 detour=0 total_ms=1.6\n";
  const std::string t = bench_table(log, "BundlePlan");
  EXPECT_NE(t.find("| BM_BundlePlan/reach/1 | 1.61 ms | 1.58 ms | 483 | detour=0 total_ms=1.6 |"), std::string::npos) << t;
  EXPECT_EQ(t.find("EncodeOne"), std::string::npos) << t;
  EXPECT_THROW(bench_table(log, "Nothing"), std::invalid_argument);
}

TEST(ReportDocs, FieldsTableReadsDottedKeysAcrossFilesInAnyFolderMatchedByAStar) {
  const fs::path root = test_temp_dir("fields");
  for (const auto& [env, mse] : {std::pair<std::string, double>{"reach", 7.28e-06}, {"wall", 6.15e-05}}) {
    fs::create_directories(root / "models" / env);
    std::ofstream(root / "models" / env / "manifest.json")
        << json{{"env", env}, {"parts", {{"head_linear", {{"test_mse", mse}}}}}}.dump();
  }
  const std::string doc = "<!-- generated: stamo report fields models/*/manifest.json : env parts.head_linear.test_mse parts.none -->\n| x |\n";
  const GeneratedTables g = regenerate_tables(doc, "d.md", root);
  EXPECT_NE(g.text.find("| `models/reach/manifest.json` | reach | 7.28e-06 | - |"), std::string::npos) << g.text;
  EXPECT_NE(g.text.find("| `models/wall/manifest.json` | wall | 6.15e-05 | - |"), std::string::npos) << g.text;
}

TEST(ReportDocs, ProbeTableScalesEachFilesEntriesAndRefusesOtherJsonOrOtherHorizons) {
  const fs::path root = test_temp_dir("probe");
  fs::create_directories(root / "results/probe");
  const auto entry = [](const char* f, const char* h, int k, double mse) {
    return json{{"features", f}, {"head", h}, {"horizon", k}, {"test_mse", mse}};
  };
  std::ofstream(root / "results/probe/reach.json")
      << json{{"env", "reach"}, {"horizons", {1, 4}}, {"display_scale", 1e5}, {"action_units", "(action units)^2"},
              {"entries", {entry("mean action", "-", 1, 3.662e-5), entry("mean action", "-", 4, 3.61e-5),
                           entry("stamo", "linear", 1, 5.28e-6), entry("stamo", "linear", 4, 7.28e-6)}}}
             .dump();
  const std::string doc = "<!-- generated: stamo report probe results/probe/*.json -->\n| x |\n";
  const GeneratedTables g = regenerate_tables(doc, "d.md", root);
  EXPECT_NE(g.text.find("| file | env | features | head | k=1 | k=4 | units |"), std::string::npos) << g.text;
  EXPECT_NE(g.text.find("| `results/probe/reach.json` | reach | stamo | linear | 0.528 | 0.728 | 1e-5 (action units)^2 |"),
            std::string::npos)
      << g.text;
  // Another horizon set in a second file, or a JSON that is not a probe output, is refused.
  std::ofstream(root / "results/probe/wall.json")
      << json{{"env", "wall"}, {"horizons", {1}}, {"display_scale", 1e4}, {"entries", json::array()}}.dump();
  EXPECT_THROW(regenerate_tables(doc, "d.md", root), std::invalid_argument);
  std::ofstream(root / "results/probe/wall.json") << json{{"env", "wall"}}.dump();
  EXPECT_THROW(regenerate_tables(doc, "d.md", root), std::invalid_argument);
}

TEST(ReportDocs, SignTestMatchesTheExactBinomialTail) {
  EXPECT_NEAR(sign_test_p(18, 2), 2.0 * (1 + 20 + 190) / 1048576.0, 1e-12);  // 0.0004
  EXPECT_NEAR(sign_test_p(6, 3), 0.508, 1e-3);
  EXPECT_DOUBLE_EQ(sign_test_p(1, 1), 1.0);
  EXPECT_DOUBLE_EQ(sign_test_p(0, 0), 1.0);
}

TEST(ReportDocs, PairsTableCountsTheDiscordantEpisodesOfTwoReports) {
  const fs::path root = test_temp_dir("pairs");
  write_report(root, "a.json", 3);  // episodes 0, 1, 2 succeed
  write_report(root, "b.json", 1);  // episode 0
  const std::string t = pairs_table({{"results/x/a.json", "stamo-mpc"}, {"results/x/b.json", "stamo-mpc"}}, root);
  EXPECT_NE(t.find("| 4 | 1 | 2 | 0 | 1 | 0.500 |"), std::string::npos) << t;
  EXPECT_THROW(pairs_table({{"results/x/a.json", "dinowm-mpc"}, {"results/x/b.json", "stamo-mpc"}}, root),
               std::invalid_argument);
}

TEST(ReportDocs, BadDirectivesAreRefusedNamingTheLine) {
  const fs::path root = test_temp_dir("bad");
  write_report(root, "a.json", 1);
  auto refused = [&](const std::string& doc, const std::string& why) {
    try {
      regenerate_tables(doc, "d.md", root);
      ADD_FAILURE() << "accepted: " << doc;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("d.md:2"), std::string::npos) << e.what();
    }
  };
  refused("x\n<!-- generated: stamo report rm -rf -->\n| t |\n", "unknown generator 'rm'");
  refused("x\n<!-- generated: stamo report runs /etc/passwd -->\n| t |\n", "absolute");
  refused("x\n<!-- generated: stamo report runs ../a.json -->\n| t |\n", "'..'");
  refused("x\n<!-- generated: stamo report runs results/x/a.json -->\nno table\n", "no table");
  refused("x\n<!-- generated: stamo report runs results/x/none*.json -->\n| t |\n", "no file matches");
  refused("x\n<!-- generated: stamo report runs results/x/a.json\n| t |\n", "without '-->'");
  refused("x\n<!-- generated: stamo report runs results/x/missing.json -->\n| t |\n", "missing.json");
  refused("x\n<!-- generated: stamo report fields results/x/a.json -->\n| t |\n", "FILE... : KEY...");
}

}  // namespace
}  // namespace stamo
