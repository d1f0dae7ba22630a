// `stamo compare`'s DINO-WM options on the shipped wall bundle: the bundle's "dinowm" section is the
// default, flags override it, the report names each option's source; the open-loop horizon covers the
// goal; bad horizons and bad bundle sections are refused. A tiny CEM budget keeps each run to seconds.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "stamo/latent/bundle.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kWall = fs::path(STAMO_SOURCE_DIR) / "models" / "wall";

bool shipped() { return fs::exists(kWall / "predictor.pt") && fs::exists(kWall / kManifestFileName); }

/// Runs the CLI; returns the exit code and fills `err` with stderr.
int run_cli(const std::string& args, std::string* err) {
  const fs::path errf = fs::temp_directory_path() / ("compare_dinowm_options_" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = std::string(STAMO_BIN) + " " + args + " >/dev/null 2>" + errf.string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(errf);
  err->assign(std::istreambuf_iterator<char>(in), {});
  fs::remove(errf);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// `stamo compare --env wall` on one episode with a tiny CEM budget and `extra` flags; the report.
json compare(const fs::path& dir, const std::string& methods, const std::string& extra) {
  const fs::path out = dir / "r.json";
  std::string err;
  const int code = run_cli("compare --env wall --model " + kWall.string() + " --episodes 1 --seed 2718 --methods " +
                               methods + " --cem-samples 10 --cem-topk 2 --json-out " + out.string() + " --force " +
                               extra,
                           &err);
  EXPECT_EQ(code, 0) << err;
  std::ifstream in(out);
  return json::parse(in);
}

TEST(CompareDinoWmOptions, TheBundleSetsWhatNoFlagGivesAndTheReportNamesEachSource) {
  if (!shipped()) GTEST_SKIP() << "models/wall has no predictor";
  const fs::path dir = test_temp_dir("dwm_sources");
  const json j = compare(dir, "dinowm-mpc", "--cem-iters 1");
  const json& h = j["header"]["dinowm"]["dinowm-mpc"];
  EXPECT_EQ(h["options"]["samples"], 10);
  EXPECT_EQ(h["source"]["samples"], "flag");
  EXPECT_EQ(h["options"]["iterations"], 1);
  EXPECT_EQ(h["source"]["iterations"], "flag");
  EXPECT_EQ(h["options"]["objective"], "last");
  EXPECT_EQ(h["source"]["objective"], "bundle");  // the shipped manifest's "dinowm" section
  EXPECT_EQ(h["options"]["horizon"], 5);           // MPC: the bundle's receding horizon
  EXPECT_EQ(h["source"]["horizon"], "bundle");
  EXPECT_EQ(h["source"]["init_std"], "default");
  EXPECT_EQ(j["per_episode"]["dinowm-mpc"][0]["horizon"], 5);
  EXPECT_NE(j["markdown"].get<std::string>().find("iterations 1 (flag)"), std::string::npos) << j["markdown"];
  // Without the flag the bundle's 10 iterations (DINO-WM's authors' wall setting) are used.
  const json b = compare(dir, "dinowm-mpc", "--budget 8");
  EXPECT_EQ(b["header"]["dinowm"]["dinowm-mpc"]["options"]["iterations"], 10);
  EXPECT_EQ(b["header"]["dinowm"]["dinowm-mpc"]["source"]["iterations"], "bundle");
  // A StaMo-only comparison records no DINO-WM options.
  const json s = compare(dir, "stamo-open", "");
  EXPECT_FALSE(s["header"].contains("dinowm"));
  EXPECT_FALSE(s["per_episode"]["stamo-open"][0].contains("horizon"));
  fs::remove_all(dir);
}

TEST(CompareDinoWmOptions, OpenLoopPlansCoverTheGoalByDefaultAndAGivenHorizonIsKept) {
  if (!shipped()) GTEST_SKIP() << "models/wall has no predictor";
  const fs::path dir = test_temp_dir("dwm_auto");
  const json j = compare(dir, "dinowm-open", "--cem-iters 1");
  const json& e = j["per_episode"]["dinowm-open"][0];
  const int goal_steps = e["goal_steps"], horizon = e["horizon"];
  ASSERT_GT(goal_steps, 0);
  EXPECT_EQ(horizon, (goal_steps + 3) / 4);  // ceil(goal steps / frameskip 4)
  EXPECT_GE(horizon * 4, goal_steps);
  if (!e["success"].get<bool>()) {
    EXPECT_EQ(e["steps"], horizon * 4);  // the whole plan was executed
  }
  const json& h = j["header"]["dinowm"]["dinowm-open"];
  EXPECT_EQ(h["options"]["horizon"], "auto");
  EXPECT_EQ(h["source"]["horizon"], "default");
  EXPECT_NE(h["horizon_rule"].get<std::string>().find("frameskip 4"), std::string::npos);
  EXPECT_EQ(j["header"]["methods"][0]["settings"]["horizon"], "auto");  // parts of one run still merge
  // A horizon given is kept, in both modes.
  const json g = compare(dir, "dinowm-open,dinowm-mpc", "--cem-iters 1 --horizon 3 --budget 12");
  for (const char* m : {"dinowm-open", "dinowm-mpc"}) {
    EXPECT_EQ(g["per_episode"][m][0]["horizon"], 3) << m;
    EXPECT_EQ(g["header"]["dinowm"][m]["source"]["horizon"], "flag") << m;
  }
  fs::remove_all(dir);
}

TEST(CompareDinoWmOptions, BadHorizonsAndBadBundleSectionsAreRefusedNamingTheValue) {
  std::string err;
  EXPECT_EQ(run_cli("compare --env wall --horizon abc", &err), 2);
  EXPECT_NE(err.find("abc"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env wall --horizon 51", &err), 2);
  EXPECT_NE(err.find("horizon"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env wall --horizon 5x", &err), 2);
  EXPECT_NE(err.find("5x"), std::string::npos) << err;
  if (!shipped()) GTEST_SKIP() << "models/wall has no predictor";
  // A copy of the wall bundle (links to its files) whose manifest's "dinowm" section is bad.
  const fs::path b = test_temp_dir("dwm_bad_bundle");
  for (const auto& f : fs::directory_iterator(kWall))
    if (f.path().filename() != kManifestFileName) fs::create_symlink(f.path(), b / f.path().filename());
  json m = json::parse(std::ifstream(kWall / kManifestFileName));
  m["dinowm"]["search"]["iterations"] = -3;
  std::ofstream(b / kManifestFileName) << m.dump(2);
  EXPECT_NE(run_cli("compare --env wall --episodes 1 --methods dinowm-mpc --model " + b.string(), &err), 0);
  EXPECT_NE(err.find("iterations"), std::string::npos) << err;
  EXPECT_NE(err.find("-3"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  // The recipe step writes the section; a bad recipe value is refused and the manifest kept.
  m["dinowm"]["search"]["iterations"] = 10;
  std::ofstream(b / kManifestFileName) << m.dump(2);
  const fs::path recipe = b / "recipe.json";
  std::ofstream(recipe) << R"({"env": "wall", "why": "w", "dinowm": {"iterations": {"value": 7, "why": "w"}}})";
  ASSERT_EQ(run_cli("bundle build --only dinowm --recipe " + recipe.string() + " --model " + b.string(), &err), 0)
      << err;
  const json after = json::parse(std::ifstream(b / kManifestFileName));
  EXPECT_EQ(after["dinowm"], json::parse(R"({"search": {"iterations": 7}})"));
  EXPECT_EQ(after["parts"], m["parts"]);
  std::ofstream(recipe, std::ios::trunc)
      << R"({"env": "wall", "why": "w", "dinowm": {"iterations": {"value": 0, "why": "w"}}})";
  EXPECT_NE(run_cli("bundle build --only dinowm --recipe " + recipe.string() + " --model " + b.string(), &err), 0);
  EXPECT_NE(err.find("iterations"), std::string::npos) << err;
  EXPECT_EQ(json::parse(std::ifstream(b / kManifestFileName))["dinowm"], after["dinowm"]);
  fs::remove_all(b);
}

// The shipped bundles carry their recipe's DINO-WM defaults (`stamo bundle build --only dinowm` wrote
// them): 10 CEM iterations on wall and point_maze (DINO-WM's authors' conf/plan_wall.yaml and
// conf/plan_point_maze.yaml), 30 on push_cube (their PushT setting) and reach.
TEST(CompareDinoWmOptions, TheShippedBundlesCarryTheirRecipesDinoWmDefaults) {
  const std::map<std::string, int> iterations = {{"wall", 10}, {"point_maze", 10}, {"push_cube", 30}, {"reach", 30}};
  for (const auto& [env, iters] : iterations) {
    const fs::path dir = fs::path(STAMO_SOURCE_DIR) / "models" / env;
    if (!fs::exists(dir / kManifestFileName)) continue;
    const json recipe = json::parse(std::ifstream(fs::path(STAMO_SOURCE_DIR) / "recipes" / (env + ".json")));
    json values = json::object();
    for (const auto& [k, v] : recipe.at("dinowm").items()) values[k] = v.at("value");
    const json manifest = json::parse(std::ifstream(dir / kManifestFileName));
    EXPECT_EQ(manifest["dinowm"]["search"], values) << env;
    EXPECT_EQ(manifest["dinowm"]["search"]["iterations"], iters) << env;
    EXPECT_EQ(manifest["dinowm"]["search"]["objective"], "last") << env;  // the authors' objective mode
  }
}

}  // namespace
}  // namespace stamo
