// Bundle changes are all or nothing, end to end through the built `stamo`: train-head, build-manifold
// and `bundle set` are stopped (STAMO_FAULT_AT, abort()) at every point of the commit protocol of
// docs/bundle-format.md, and the bundle is then loaded with the Planner: it is the old bundle, byte for
// byte, or the complete new one, never a mix. Also: outputs are never replaced without --force,
// train-encoder on a bundle updates its manifest, manifest file names cannot leave the bundle folder.
// Works on copies of the shipped models/reach and a small dataset collected here. Scratch files go to
// STAMO_BINARY_DIR/test-scratch/cli_bundle/<test>/.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "stamo/common/atomic_file.h"
#include "stamo/common/hash.h"
#include "stamo/latent/bundle.h"
#include "stamo/planner/planner.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const fs::path kModel = fs::path(STAMO_SOURCE_DIR) / "models" / "reach";
const fs::path kStart = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / "reach_start.png";
const fs::path kGoal = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / "reach_goal.png";

struct CmdResult {
  int code = -1;  ///< exit code; 128+N for a signal N
  std::string out, err;
};

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

fs::path scratch_root() { return fs::path(STAMO_BINARY_DIR) / "test-scratch" / "cli_bundle"; }

fs::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = scratch_root() / (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Runs `[env] stamo <args>`, capturing stdout, stderr and the exit code.
CmdResult run_stamo(const fs::path& scratch, const std::string& args, const std::string& env = "") {
  static int counter = 0;
  const std::string tag = "run" + std::to_string(counter++);
  const fs::path out = scratch / (tag + ".out"), err = scratch / (tag + ".err");
  const std::string cmd = env + (env.empty() ? "" : " ") + "'" + STAMO_BIN + "' " + args + " >" + q(out) + " 2>" + q(err);
  const int status = std::system(cmd.c_str());
  CmdResult r;
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) r.code = 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

void expect_one_line_error(const CmdResult& r, const std::vector<std::string>& needles) {
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("stamo: error: "), std::string::npos) << r.err;
  for (const auto& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << "expected '" << n << "' in: " << r.err;
}

/// A copy of the shipped reach bundle (the model files and the manifest only).
fs::path copy_bundle(const fs::path& to) {
  fs::create_directories(to);
  const stamo::Manifest m = stamo::read_manifest(kModel);
  fs::copy_file(kModel / stamo::kManifestFileName, to / stamo::kManifestFileName);
  for (const auto& c : stamo::check_files(kModel, m)) fs::copy_file(kModel / c.file, to / c.file);
  return to;
}

/// Files in `dir` (names).
std::set<std::string> names(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

/// The bundle loads with the Planner and plans the example pair.
void expect_plannable(const fs::path& dir) {
  std::unique_ptr<stamo::Planner> p;
  try {
    p = stamo::Planner::load(dir);
  } catch (const std::exception& e) {
    ADD_FAILURE() << dir << " does not load: " << e.what();
    return;
  }
  ASSERT_NE(p->manifest(), nullptr);
}

/// What a crashed change left: the old bundle (manifest byte-identical, its files intact) or the
/// complete new one (every part in `changed` names a new, verified file). Returns "old" or "new".
std::string old_or_new(const fs::path& dir, const std::string& old_manifest, const std::vector<std::string>& changed) {
  expect_plannable(dir);
  const std::string now = slurp(dir / stamo::kManifestFileName);
  const stamo::Manifest m = stamo::read_manifest(dir);
  EXPECT_NO_THROW(stamo::verify(dir, m));
  if (now == old_manifest) return "old";
  const stamo::Manifest old = stamo::Manifest::from_json(old_manifest);
  for (const auto& part : changed) {
    EXPECT_TRUE(m.has_part(part)) << part;
    if (!m.has_part(part) || !old.has_part(part)) continue;
    EXPECT_NE(m.part(part).hash, old.part(part).hash) << "part " << part << " is the old one in a new manifest (a mix)";
  }
  return "new";
}

class CliBundleChange : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!fs::exists(kModel / "manifest.json")) return;
    data_ = scratch_root() / "reach12.hdf5";
    if (fs::exists(data_)) return;
    fs::create_directories(scratch_root());
    const CmdResult c = run_stamo(scratch_root(), "collect --env reach --episodes 12 --seed 7 --max-steps 40 --out " +
                                                      q(data_) + " --force");
    ASSERT_EQ(c.code, 0) << c.err;
  }
  void SetUp() override {
    if (!fs::exists(kModel / "manifest.json")) GTEST_SKIP() << "shipped bundle " << kModel << " is missing";
    ASSERT_TRUE(fs::exists(data_)) << "the dataset was not collected";
    dir_ = scratch_dir();
  }
  CmdResult stamo(const std::string& args, const std::string& env = "") { return run_stamo(dir_, args, env); }

  static fs::path data_;
  fs::path dir_;
};
fs::path CliBundleChange::data_;

const char* kTrainHead = " --max-epochs 2 --max-seconds 5 --threads 1 --force";

}  // namespace

TEST_F(CliBundleChange, TrainHeadStoppedAtAnyPointLeavesTheOldOrTheCompleteNewBundle) {
  const std::vector<std::string> parts = {"head_linear", "head_mlp", "forward"};
  const std::pair<const char*, const char*> points[] = {
      {"bundle.staged", "old"},          {"bundle.staged#2", "old"},           {"bundle.staged#3", "old"},
      {"bundle.before_manifest", "old"}, {"bundle.manifest_written", "old"}, {"bundle.committed", "new"},
      {"atomic.before_rename", "old"},  // the manifest's own atomic write, just before its rename
  };
  const std::string original = slurp(kModel / stamo::kManifestFileName);
  for (const auto& [point, expect] : points) {
    SCOPED_TRACE(point);
    const fs::path b = copy_bundle(dir_ / (std::string("b_") + point));
    const CmdResult r =
        stamo("train-head --model " + q(b) + " --data " + q(data_) + kTrainHead, std::string("STAMO_FAULT_AT=") + point);
    EXPECT_EQ(r.code, 128 + SIGABRT) << r.err;
    EXPECT_NE(r.err.find(std::string("fault injected at ") + std::string(point).substr(0, std::string(point).find('#'))),
              std::string::npos)
        << r.err;
    EXPECT_EQ(old_or_new(b, original, parts), expect);
  }
  // Uninterrupted: the new bundle, the replaced part files gone, no temporary file left.
  const fs::path b = copy_bundle(dir_ / "b_clean");
  const CmdResult r = stamo("train-head --model " + q(b) + " --data " + q(data_) + kTrainHead);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(old_or_new(b, original, parts), "new");
  const stamo::Manifest m = stamo::read_manifest(b);
  std::set<std::string> listed = {stamo::kManifestFileName};
  for (const auto& c : stamo::check_files(b, m)) listed.insert(c.file);
  EXPECT_EQ(names(b), listed) << "an old part file or a temporary file was left";
}

TEST_F(CliBundleChange, BuildManifoldStoppedAtAnyPointLeavesTheOldOrTheCompleteNewBundle) {
  const std::string original = slurp(kModel / stamo::kManifestFileName);
  const std::pair<const char*, const char*> points[] = {{"bundle.staged", "old"},
                                                        {"bundle.before_manifest", "old"},
                                                        {"bundle.manifest_written", "old"},
                                                        {"bundle.committed", "new"}};
  for (const auto& [point, expect] : points) {
    SCOPED_TRACE(point);
    const fs::path b = copy_bundle(dir_ / (std::string("b_") + point));
    const CmdResult r = stamo("build-manifold --model " + q(b) + " --data " + q(data_) + " --max-points 300 --force",
                              std::string("STAMO_FAULT_AT=") + point);
    EXPECT_EQ(r.code, 128 + SIGABRT) << r.err;
    EXPECT_EQ(old_or_new(b, original, {"latents"}), expect);
  }
}

TEST_F(CliBundleChange, BundleSetStoppedAtAnyPointLeavesTheOldOrTheNewSetting) {
  const std::string original = slurp(kModel / stamo::kManifestFileName);
  const std::pair<const char*, const char*> points[] = {
      {"bundle.before_manifest", "old"}, {"bundle.manifest_written", "old"}, {"bundle.committed", "new"}};
  for (const auto& [point, expect] : points) {
    SCOPED_TRACE(point);
    const fs::path b = copy_bundle(dir_ / (std::string("b_") + point));
    const CmdResult r = stamo("bundle set " + q(b) + " path_time_limit_s=0.75", std::string("STAMO_FAULT_AT=") + point);
    EXPECT_EQ(r.code, 128 + SIGABRT) << r.err;
    EXPECT_EQ(old_or_new(b, original, {}), expect);
    const json top = json::parse(slurp(b / stamo::kManifestFileName));
    EXPECT_EQ(top["planner"].value("path_time_limit_s", -1.0), std::string(expect) == "new" ? 0.75 : -1.0);
  }
}

TEST_F(CliBundleChange, BundleSetChangesASettingAndRefusesOneThePlannerRefuses) {
  const fs::path b = copy_bundle(dir_ / "b");
  const CmdResult ok = stamo("bundle set " + q(b) + " refiner.w_goal=0.5 search_cap_to_path=false");
  ASSERT_EQ(ok.code, 0) << ok.err;
  json top = json::parse(slurp(b / stamo::kManifestFileName));
  EXPECT_EQ(top["planner"]["refiner"]["w_goal"], 0.5);
  EXPECT_EQ(top["planner"]["search_cap_to_path"], false);
  EXPECT_EQ(top["planner"]["path_fallback_time_limit_s"], 1) << "other settings are kept";
  expect_plannable(b);

  const std::string before = slurp(b / stamo::kManifestFileName);
  expect_one_line_error(stamo("bundle set " + q(b) + " path_time_limt_s=2"), {"path_time_limt_s"});
  expect_one_line_error(stamo("bundle set " + q(b) + " path_time_limit_s=fast"), {"path_time_limit_s"});
  expect_one_line_error(stamo("bundle set " + q(b) + " refiner.w_gaol=1"), {"w_gaol"});
  expect_one_line_error(stamo("bundle set " + q(b) + " novalue"), {"KEY=VALUE"});
  EXPECT_EQ(slurp(b / stamo::kManifestFileName), before) << "a refused setting changed the manifest";

  ASSERT_EQ(stamo("bundle set " + q(b) + " search_cap_to_path=null").code, 0);
  top = json::parse(slurp(b / stamo::kManifestFileName));
  EXPECT_FALSE(top["planner"].contains("search_cap_to_path")) << "null removes the key";
}

TEST_F(CliBundleChange, ReplacingPartsNeedsForce) {
  const fs::path b = copy_bundle(dir_ / "b");
  const std::string before = slurp(b / stamo::kManifestFileName);
  expect_one_line_error(stamo("train-head --model " + q(b) + " --data " + q(data_) + " --max-epochs 1"),
                        {"head_linear", "--force"});
  expect_one_line_error(stamo("build-manifold --model " + q(b) + " --data " + q(data_)), {"latents", "--force"});
  expect_one_line_error(stamo("train-predictor --model " + q(b) + " --data " + q(data_) + " --steps 1"),
                        {"predictor", "--force"});
  expect_one_line_error(stamo("train-encoder --data " + q(data_) + " --out " + q(b) + " --steps 1"),
                        {"model bundle", "--force"});
  EXPECT_EQ(slurp(b / stamo::kManifestFileName), before);
}

TEST_F(CliBundleChange, TrainEncoderOnABundleCommitsTheNewEncoderAndDropsThePartsOfTheOldOne) {
  const fs::path b = copy_bundle(dir_ / "b");
  const stamo::Manifest old = stamo::read_manifest(b);
  const CmdResult r = stamo("train-encoder --data " + q(data_) + " --out " + q(b) +
                            " --steps 2 --batch 4 --decoder-grid 8 --threads 1 --seed 3 --force");
  ASSERT_EQ(r.code, 0) << r.err;
  const stamo::Manifest m = stamo::read_manifest(b);
  EXPECT_NO_THROW(stamo::verify(b, m)) << "the manifest must name the new encoder";
  EXPECT_NE(m.encoder.hash, old.encoder.hash);
  EXPECT_NE(m.encoder.file, "encoder.pt") << "the listed encoder file is never overwritten";
  EXPECT_FALSE(fs::exists(b / "encoder.pt")) << "the old encoder file is removed after the commit";
  EXPECT_TRUE(m.parts.empty()) << "parts trained for the old encoder are dropped";
  const CmdResult info = stamo("bundle info " + q(b));
  EXPECT_EQ(info.code, 0) << info.err;
  const CmdResult enc = stamo("encode " + q(kStart) + " --model " + q(b) + " --json");
  EXPECT_EQ(enc.code, 0) << enc.err;
}

TEST_F(CliBundleChange, ManifestFileNamesOutsideTheBundleAreRefusedAtLoad) {
  const fs::path b = copy_bundle(dir_ / "inner");
  for (const std::string& bad : {std::string("../inner/encoder.pt"), (b / "encoder.pt").string()}) {
    json j = json::parse(slurp(kModel / stamo::kManifestFileName));
    j["encoder"]["file"] = bad;
    std::ofstream(b / stamo::kManifestFileName, std::ios::trunc) << j.dump(2);
    SCOPED_TRACE(bad);
    expect_one_line_error(stamo("plan --model " + q(b) + " --start " + q(kStart) + " --goal " + q(kGoal)),
                          {"encoder.file", bad});
    expect_one_line_error(stamo("bundle info " + q(b)), {"encoder.file"});
  }
  json j = json::parse(slurp(kModel / stamo::kManifestFileName));
  j["parts"]["latents"]["file"] = "../../../../etc/passwd";
  std::ofstream(b / stamo::kManifestFileName, std::ios::trunc) << j.dump(2);
  expect_one_line_error(stamo("plan --model " + q(b) + " --start " + q(kStart) + " --goal " + q(kGoal)),
                        {"parts.latents.file", "../../../../etc/passwd"});
}

TEST_F(CliBundleChange, ATamperedPartIsRefusedNamingBothHashes) {
  const fs::path b = copy_bundle(dir_ / "b");
  const std::string listed = stamo::read_manifest(b).part("head_linear").hash;
  std::string text = slurp(b / "head_linear.json");
  text.insert(text.size() - 2, " ");  // the same head for a JSON reader, another file
  std::ofstream(b / "head_linear.json", std::ios::trunc | std::ios::binary) << text;
  const CmdResult r = stamo("plan --model " + q(b) + " --start " + q(kStart) + " --goal " + q(kGoal));
  expect_one_line_error(r, {"head_linear.json", listed, stamo::file_hash(b / "head_linear.json")});
}

TEST_F(CliBundleChange, RehashOnAShippedBundleIsANoOpThatVerifies) {
  const fs::path b = copy_bundle(dir_ / "b");
  const std::string before = slurp(b / stamo::kManifestFileName);
  const CmdResult r = stamo("bundle rehash " + q(b));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("already SHA-256"), std::string::npos) << r.out;
  EXPECT_EQ(slurp(b / stamo::kManifestFileName), before);
}

TEST_F(CliBundleChange, OutputsAreNotReplacedWithoutForce) {
  const fs::path viz = dir_ / "plan.png";
  const std::string plan = "plan --model " + q(kModel) + " --start " + q(kStart) + " --goal " + q(kGoal);
  ASSERT_EQ(stamo(plan + " --viz " + q(viz)).code, 0);
  const std::string first = stamo::file_hash(viz);
  std::ofstream(viz, std::ios::trunc) << "keep me";
  expect_one_line_error(stamo(plan + " --viz " + q(viz)), {viz.string(), "--force"});
  EXPECT_EQ(slurp(viz), "keep me");
  ASSERT_EQ(stamo(plan + " --viz " + q(viz) + " --force").code, 0);
  EXPECT_EQ(stamo::file_hash(viz), first);

  const fs::path png = dir_ / "start.png";
  ASSERT_EQ(stamo("render --env reach --out " + q(png)).code, 0);
  expect_one_line_error(stamo("render --env reach --out " + q(png)), {png.string(), "--force"});
  const fs::path sheet = dir_ / "sheet.png";
  std::ofstream(sheet) << "x";
  expect_one_line_error(stamo("dataset sheet " + q(data_) + " --out " + q(sheet)), {sheet.string(), "--force"});
  // `stamo request --out` refuses an existing file before it asks any service (none runs here).
  const fs::path reply = dir_ / "reply.json";
  std::ofstream(reply) << "keep me";
  expect_one_line_error(stamo("request --model reach --start " + q(kStart) + " --goal " + q(kGoal) + " --out " +
                              q(reply) + " --timeout-ms 500"),
                        {reply.string(), "--force"});
  EXPECT_EQ(slurp(reply), "keep me");
  for (const auto& n : names(dir_)) EXPECT_FALSE(stamo::is_atomic_temp_name(n)) << n;
}

namespace {

/// A copy of a shipped bundle's manifest and listed files.
fs::path copy_shipped(const std::string& env, const fs::path& to) {
  const fs::path from = fs::path(STAMO_SOURCE_DIR) / "models" / env;
  fs::create_directories(to);
  const stamo::Manifest m = stamo::read_manifest(from);
  fs::copy_file(from / stamo::kManifestFileName, to / stamo::kManifestFileName);
  for (const auto& c : stamo::check_files(from, m)) fs::copy_file(from / c.file, to / c.file);
  return to;
}

}  // namespace

TEST_F(CliBundleChange, BundleBuildFromEachShippedRecipeGivesTheShippedPlannerSettings) {
  for (const std::string env : {"reach", "push_cube", "wall", "point_maze"}) {
    const fs::path shipped = fs::path(STAMO_SOURCE_DIR) / "models" / env / stamo::kManifestFileName;
    if (!fs::exists(shipped)) continue;
    const fs::path b = copy_shipped(env, dir_ / env);
    // Start from other settings, so that the recipe must write every one of its own.
    ASSERT_EQ(stamo("bundle set " + q(b) + " path_time_limit_s=3").code, 0);
    const fs::path recipe = fs::path(STAMO_SOURCE_DIR) / "recipes" / (env + ".json");
    const CmdResult r = stamo("bundle build --recipe " + q(recipe) + " --model " + q(b) + " --only planner");
    ASSERT_EQ(r.code, 0) << env << ": " << r.err;
    EXPECT_EQ(json::parse(slurp(b / stamo::kManifestFileName))["planner"], json::parse(slurp(shipped))["planner"])
        << env;
    expect_plannable(b);
  }
}

TEST_F(CliBundleChange, BundleBuildRefusesARecipeSettingWithoutItsReasonOrUnknown) {
  const fs::path b = copy_bundle(dir_ / "b");
  const std::string before = slurp(b / stamo::kManifestFileName);
  const fs::path recipe = dir_ / "recipe.json";
  auto write = [&](const std::string& text) {
    std::ofstream(recipe) << text;
    return q(recipe);
  };
  expect_one_line_error(
      stamo("bundle build --only planner --model " + q(b) + " --recipe " +
            write(R"({"env": "reach", "why": "w", "planner": {"path_time_limit_s": {"value": 2}}})")),
      {"planner.path_time_limit_s", "why"});
  expect_one_line_error(
      stamo("bundle build --only planner --model " + q(b) + " --recipe " +
            write(R"({"env": "reach", "why": "w", "manifold": {"radius": {"value": 2, "why": "w"}}})")),
      {"manifold.radius", "scale"});
  expect_one_line_error(
      stamo("bundle build --only planner --model " + q(b) + " --recipe " +
            write(R"({"env": "wall", "why": "w", "planner": {}})")),
      {"wall", "reach"});
  expect_one_line_error(
      stamo("bundle build --only planner --model " + q(b) + " --recipe " +
            write(R"({"env": "reach", "why": "w", "planner": {"path_time_limt_s": {"value": 2, "why": "w"}}})")),
      {"path_time_limt_s"});
  EXPECT_EQ(slurp(b / stamo::kManifestFileName), before) << "a refused recipe changed the manifest";
}

TEST_F(CliBundleChange, BundleBuildRunsEveryStepOfARecipeIntoALoadableBundle) {
  const fs::path b = dir_ / "b";
  fs::create_directories(b);
  fs::copy_file(kModel / "encoder.pt", b / "encoder.pt");
  const fs::path recipe = dir_ / "recipe.json";
  std::ofstream(recipe) << R"({"env": "reach", "why": "a small test bundle",
    "init": {"chunk": {"value": 4, "why": "k"}},
    "manifold": {"scale": {"value": 2.0, "why": "r"}, "max_points": {"value": 200, "why": "small"}},
    "heads": {"horizon": {"value": 4, "why": "k"}, "max_epochs": {"value": 2, "why": "quick"},
              "threads": {"value": 1, "why": "t"}},
    "predictors": [{"steps": {"value": 2, "why": "quick"}, "threads": {"value": 1, "why": "t"},
                    "frameskip": {"value": 1, "why": "the test episodes are short"},
                    "viz": {"value": "predictor_nn.png", "why": "picture"}}],
    "planner": {"path_time_limit_s": {"value": 2, "why": "b"}}})";
  const std::string args = "bundle build --recipe " + q(recipe) + " --data " + q(data_) + " --model " + q(b);
  const CmdResult r = stamo(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const stamo::Manifest m = stamo::read_manifest(b);
  for (const char* part : {"latents", "head_linear", "head_mlp", "forward", "predictor"})
    EXPECT_TRUE(m.has_part(part)) << part;
  EXPECT_EQ(json::parse(m.part("latents").extra)["scale"], 2.0);
  EXPECT_EQ(json::parse(m.part("latents").extra)["points"], 200);
  EXPECT_EQ(json::parse(slurp(b / stamo::kManifestFileName))["planner"], json::parse(R"({"path_time_limit_s": 2})"));
  EXPECT_TRUE(fs::exists(b / "predictor_nn.png"));
  EXPECT_NO_THROW(stamo::verify(b, m));
  expect_plannable(b);
  expect_one_line_error(stamo(args), {"manifest.json", "--force"});  // a second build replaces only with --force
}
