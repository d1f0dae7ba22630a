// Runs the built `stamo` binary against the shipped bundle models/reach: encode, bundle info,
// plan, interpolate, eval, and the bad-input paths (missing/undecodable image, missing model,
// unknown head). Scratch files go to STAMO_BINARY_DIR/test-scratch/cli_model/<test>/.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct CmdResult {
  int code = -1;  ///< exit code; 128+N for a signal N (shell convention), -1 if not exited
  std::string out, err;
};

const fs::path kModel = fs::path(STAMO_SOURCE_DIR) / "models" / "reach";
const fs::path kStart = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / "reach_start.png";
const fs::path kGoal = fs::path(STAMO_SOURCE_DIR) / "examples" / "data" / "reach_goal.png";

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  if (!s.empty() && s.back() != '\n') ++n;
  return n;
}

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

/// Per-test scratch directory, emptied at the start of the test.
fs::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "cli_model" /
                       (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Runs `stamo <args>` through the shell, capturing stdout, stderr and the exit code.
CmdResult run_stamo(const fs::path& scratch, const std::string& args) {
  static int counter = 0;
  const std::string tag = "run" + std::to_string(counter++);
  const fs::path out = scratch / (tag + ".out"), err = scratch / (tag + ".err");
  const std::string cmd = std::string("'") + STAMO_BIN + "' " + args + " >" + q(out) + " 2>" + q(err);
  const int status = std::system(cmd.c_str());
  CmdResult r;
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) r.code = 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

/// A bad-input run: a usage exit (not a crash, not success), nothing on stdout, one error line
/// on stderr that contains `needle`.
void expect_one_line_error(const CmdResult& r, const std::string& needle, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(r.code, 2) << "stderr: " << r.err;
  EXPECT_LT(r.code, 128) << "crashed (signal)";
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("stamo: error: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

json parse_json(const std::string& s) {
  json j = json::parse(s, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON: " << s.substr(0, 400);
  return j;
}

class CliModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kModel / "manifest.json"))
      GTEST_SKIP() << "shipped bundle " << (kModel / "manifest.json").string() << " is missing";
    ASSERT_TRUE(fs::exists(kStart)) << kStart;
    ASSERT_TRUE(fs::exists(kGoal)) << kGoal;
    manifest_ = json::parse(slurp(kModel / "manifest.json"));
    dir_ = scratch_dir();
  }

  CmdResult stamo(const std::string& args) { return run_stamo(dir_, args); }

  std::string plan_args() const {
    return "plan --model " + q(kModel) + " --start " + q(kStart) + " --goal " + q(kGoal);
  }

  json manifest_;
  fs::path dir_;
};

using CliEncode = CliModelTest;
using CliBundle = CliModelTest;
using CliPlan = CliModelTest;
using CliInterpolate = CliModelTest;
using CliEval = CliModelTest;
using CliModelBadInput = CliModelTest;

std::vector<std::vector<double>> latent_of(const json& j) {
  return j.at("latent").get<std::vector<std::vector<double>>>();
}

}  // namespace

TEST_F(CliEncode, JsonLatentIsTokensByDimFiniteAndDeterministic) {
  const int T = manifest_["encoder"]["tokens"], D = manifest_["encoder"]["dim"];
  ASSERT_EQ(T, 2);
  ASSERT_EQ(D, 32);
  const std::string args = "encode " + q(kStart) + " --model " + q(kModel) + " --json";
  const CmdResult a = stamo(args);
  ASSERT_EQ(a.code, 0) << a.err;
  const json ja = parse_json(a.out);
  ASSERT_TRUE(ja.is_object());
  EXPECT_EQ(ja["tokens"], T);
  EXPECT_EQ(ja["dim"], D);
  EXPECT_EQ(ja["encoder"]["kind"], manifest_["encoder"]["kind"]);
  const auto za = latent_of(ja);
  ASSERT_EQ(za.size(), static_cast<size_t>(T));
  for (size_t t = 0; t < za.size(); ++t) {
    ASSERT_EQ(za[t].size(), static_cast<size_t>(D)) << "token " << t;
    for (double v : za[t]) EXPECT_TRUE(std::isfinite(v)) << "token " << t;
  }

  // The same image again: the identical latent.
  const CmdResult b = stamo(args);
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(latent_of(parse_json(b.out)), za);

  // Another image: another latent.
  const CmdResult g = stamo("encode " + q(kGoal) + " --model " + q(kModel) + " --json");
  ASSERT_EQ(g.code, 0) << g.err;
  EXPECT_NE(latent_of(parse_json(g.out)), za);
}

TEST_F(CliEncode, PlainOutputIsNonEmptyAndNamesTheShape) {
  const CmdResult r = stamo("encode " + q(kStart) + " --model " + q(kModel));
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_FALSE(r.out.empty());
  EXPECT_NE(r.out.find("2 x 32"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("token 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("token 1"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
}

TEST_F(CliBundle, InfoNamesTheEnvAndEveryPart) {
  const CmdResult r = stamo("bundle info " + q(kModel));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("reach"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("encoder.pt"), std::string::npos) << r.out;
  for (const auto& [name, part] : manifest_["parts"].items()) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name << " in:\n" << r.out;
    EXPECT_NE(r.out.find(part["file"].get<std::string>()), std::string::npos) << r.out;
  }
}

TEST_F(CliBundle, InfoJsonReportsEveryFileOk) {
  const CmdResult r = stamo("bundle info --json " + q(kModel));
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["ok"], true);
  EXPECT_TRUE(j["problems"].empty()) << j["problems"].dump();
  EXPECT_EQ(j["manifest"]["env"], "reach");
  EXPECT_EQ(j["manifest"]["chunk"], manifest_["chunk"]);
  for (const char* part : {"forward", "head_linear", "head_mlp", "latents"}) {
    EXPECT_TRUE(j["parts"].contains(part)) << part;
    EXPECT_EQ(j["parts"][part]["encoder_fits"], true) << part;
  }
  ASSERT_TRUE(j["files"].is_array());
  EXPECT_EQ(j["files"].size(), manifest_["parts"].size() + 1);  // the encoder and every part
  for (const auto& f : j["files"]) {
    EXPECT_EQ(f["status"], "ok") << f.dump();
    EXPECT_EQ(f["actual"], f["expected"]) << f.dump();
  }
}

TEST_F(CliPlan, JsonPlanIsOkBoundedAndDrawsThePicture) {
  const fs::path png = dir_ / "plan.png";
  const CmdResult r = stamo(plan_args() + " --json --viz " + q(png));
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["status"], "ok") << j.value("message", "");
  EXPECT_EQ(j["refine"], true);
  const int chunk = manifest_["chunk"], A = manifest_["action"]["dim"];
  EXPECT_EQ(j["chunk"], chunk);
  const int segments = j["segments"];
  EXPECT_GE(segments, 1);
  const auto actions = j["actions"].get<std::vector<std::vector<double>>>();
  ASSERT_EQ(actions.size(), static_cast<size_t>(segments * chunk));
  ASSERT_EQ(A, 3);
  const auto lo = manifest_["action"]["low"].get<std::vector<double>>();
  const auto hi = manifest_["action"]["high"].get<std::vector<double>>();
  ASSERT_EQ(lo.size(), 3u);
  ASSERT_EQ(hi.size(), 3u);
  for (size_t s = 0; s < actions.size(); ++s) {
    ASSERT_EQ(actions[s].size(), static_cast<size_t>(A)) << "step " << s;
    for (int k = 0; k < A; ++k) {
      EXPECT_TRUE(std::isfinite(actions[s][k])) << "step " << s;
      EXPECT_GE(actions[s][k], lo[k]) << "step " << s << " dim " << k;
      EXPECT_LE(actions[s][k], hi[k]) << "step " << s << " dim " << k;
    }
  }
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 0u);
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_GT(img.rows, 0);
  EXPECT_GT(img.cols, 0);
}

TEST_F(CliPlan, NoPathIsAOneLineFailureNotAnInternalError) {
  // Any plan whose latent path search gives up (here: a work cap of one manifold check, which the
  // straight line's check alone exceeds) ends with exit 1 and one line naming the status and why,
  // and still prints the plan table.
  const CmdResult r = stamo(plan_args() + " --max-path-checks 1");
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("stamo: no plan: no_path: the latent path search reached its work limit of 1 manifold checks"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("status      no_path"), std::string::npos) << r.out;  // the plan table still prints
  // Without the cap the same request plans.
  EXPECT_EQ(stamo(plan_args()).code, 0);
}

TEST_F(CliPlan, NoRefineAlsoPlans) {
  const CmdResult r = stamo(plan_args() + " --no-refine --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["status"], "ok") << j.value("message", "");
  EXPECT_EQ(j["refine"], false);
  const int chunk = manifest_["chunk"];
  EXPECT_EQ(j["actions"].size(), static_cast<size_t>(j["segments"].get<int>() * chunk));

  // The plain table output of the same command.
  const CmdResult p = stamo(plan_args() + " --no-refine");
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("status"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("ok"), std::string::npos) << p.out;
}

TEST_F(CliInterpolate, WritesTheStrip) {
  const fs::path png = dir_ / "strip.png";
  const CmdResult r = stamo("interpolate --model " + q(kModel) + " --start " + q(kStart) + " --goal " +
                            q(kGoal) + " --steps 4 --out " + q(png));
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(png));
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  // Start, 5 decoded latents, goal side by side: wider than tall.
  EXPECT_GT(img.cols, img.rows);
}

TEST_F(CliEval, MpcThreeEpisodesReportsSuccessRate) {
  const fs::path report = dir_ / "eval.json";
  const CmdResult r = stamo("eval --env reach --model " + q(kModel) +
                            " --episodes 3 --seed 3 --mode mpc --path none --json --out " + q(report));
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["schema"], "stamo-report/1");
  EXPECT_EQ(j["header"]["env"], "reach");
  EXPECT_EQ(j["header"]["episodes"], 3);
  EXPECT_EQ(j["header"]["methods"][0]["name"], "stamo-mpc");
  EXPECT_EQ(j["header"]["methods"][0]["settings"]["mode"], "mpc");
  EXPECT_EQ(j["header"]["methods"][0]["settings"]["path_planner"], "none");
  const json& agg = j["aggregates"]["stamo-mpc"];
  const double rate = agg["success_rate"];
  EXPECT_GE(rate, 0.0);
  EXPECT_LE(rate, 1.0);
  const json& eps = j["per_episode"]["stamo-mpc"];
  ASSERT_TRUE(eps.is_array());
  EXPECT_EQ(eps.size(), 3u);
  int successes = 0;
  for (const auto& e : eps) successes += e["success"].get<bool>();
  EXPECT_EQ(agg["successes"], successes);
  EXPECT_DOUBLE_EQ(rate, successes / 3.0);
  // --out holds the same report.
  ASSERT_TRUE(fs::exists(report));
  EXPECT_EQ(parse_json(slurp(report)), j);
}

TEST_F(CliEval, VizDrawsOneRowPerEpisodeAndTheReportNamesTheSearch) {
  const fs::path png = dir_ / "episodes.png";
  const CmdResult r = stamo("eval --env reach --model " + q(kModel) +
                            " --episodes 3 --seed 2 --mode mpc --path none --json --viz " + q(png) +
                            " --viz-episodes 2");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r.out);
  EXPECT_EQ(j["header"]["methods"][0]["settings"]["search"], "none");  // reach's bundle default
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty()) << "no picture at " << png;
  // Two rows of 64-pixel frames (label 14 + frame 64 + pad 4 each, 4 on top); ten columns.
  EXPECT_EQ(img.rows, 4 + 2 * (14 + 64 + 4));
  EXPECT_EQ(img.cols, 4 + 10 * (64 + 4));
  // The goal image (last column) is the rendered scene, not the white canvas.
  const cv::Mat goal = img(cv::Rect(4 + 9 * 68, 4 + 14, 64, 64));
  EXPECT_LT(cv::mean(goal)[0], 250.0);
}

TEST_F(CliModelBadInput, CemSearchWithoutLatentDynamicsExitsTwoNamingThePart) {
  const CmdResult r = stamo("eval --env reach --model " + q(kModel) + " --episodes 1 --search cem");
  expect_one_line_error(r, "latent_predictor", "eval --search cem on reach");
}

TEST_F(CliModelBadInput, MissingImageExitsTwoNamingTheFile) {
  const fs::path missing = dir_ / "missing.png";
  expect_one_line_error(
      stamo("plan --model " + q(kModel) + " --start " + q(missing) + " --goal " + q(kGoal)),
      missing.string(), "plan --start missing");
  expect_one_line_error(
      stamo("plan --model " + q(kModel) + " --start " + q(kStart) + " --goal " + q(missing)),
      missing.string(), "plan --goal missing");
  expect_one_line_error(stamo("encode " + q(missing) + " --model " + q(kModel)), missing.string(),
                        "encode missing");
  expect_one_line_error(stamo("interpolate --model " + q(kModel) + " --start " + q(missing) + " --goal " +
                              q(kGoal) + " --out " + q(dir_ / "s.png")),
                        missing.string(), "interpolate --start missing");
  EXPECT_FALSE(fs::exists(dir_ / "s.png"));
}

TEST_F(CliModelBadInput, NonImageFileExitsTwoNamingTheFile) {
  const fs::path text = dir_ / "notes.png";
  std::ofstream(text) << "hello, this is not a PNG\n";
  const fs::path viz = dir_ / "plan.png";
  const CmdResult p = stamo("plan --model " + q(kModel) + " --start " + q(text) + " --goal " + q(kGoal) +
                            " --viz " + q(viz));
  expect_one_line_error(p, text.string(), "plan --start text");
  EXPECT_NE(p.err.find("cannot decode image"), std::string::npos) << p.err;
  EXPECT_FALSE(fs::exists(viz));
  expect_one_line_error(
      stamo("plan --model " + q(kModel) + " --start " + q(kStart) + " --goal " + q(text)),
      text.string(), "plan --goal text");
}

TEST_F(CliModelBadInput, EncodeOnNonImageExitsTwo) {
  const fs::path text = dir_ / "notes.png";
  std::ofstream(text) << "hello, this is not a PNG\n";
  const CmdResult r = stamo("encode " + q(text) + " --model " + q(kModel) + " --json");
  expect_one_line_error(r, text.string(), "encode text --json");
  EXPECT_NE(r.err.find("cannot decode image"), std::string::npos) << r.err;

  const fs::path empty = dir_ / "empty.png";
  { std::ofstream touch(empty); }
  expect_one_line_error(stamo("encode " + q(empty) + " --model " + q(kModel)), empty.string(),
                        "encode empty file");
}

TEST_F(CliModelBadInput, MissingModelDirectoryExitsTwoNamingIt) {
  const fs::path nowhere = dir_ / "no_such_model";
  expect_one_line_error(
      stamo("plan --model " + q(nowhere) + " --start " + q(kStart) + " --goal " + q(kGoal)),
      nowhere.string(), "plan");
  expect_one_line_error(stamo("encode " + q(kStart) + " --model " + q(nowhere)), nowhere.string(), "encode");
  expect_one_line_error(stamo("interpolate --model " + q(nowhere) + " --start " + q(kStart) + " --goal " +
                              q(kGoal) + " --out " + q(dir_ / "s.png")),
                        nowhere.string(), "interpolate");
  expect_one_line_error(stamo("eval --env reach --model " + q(nowhere) + " --episodes 1"), nowhere.string(),
                        "eval");
  expect_one_line_error(stamo("bundle info " + q(nowhere)), nowhere.string(), "bundle info");
  EXPECT_FALSE(fs::exists(nowhere));
}

TEST_F(CliModelBadInput, UnknownHeadExitsTwoNamingIt) {
  // --head is checked by the option parser (CLI11); its error is one "stamo: error:" line too.
  for (const std::string& cmd :
       {plan_args() + " --head quadratic",
        "eval --env reach --model " + q(kModel) + " --episodes 1 --head quadratic"}) {
    SCOPED_TRACE(cmd);
    const CmdResult r = stamo(cmd);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    const std::string line = first_line(r.err);
    EXPECT_NE(line.find("--head"), std::string::npos) << r.err;
    EXPECT_NE(line.find("quadratic"), std::string::npos) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_EQ(line.rfind("stamo: error: ", 0), 0u) << r.err;
  }
}
