// Bad input to the DINO-WM baseline: a bundle without a predictor, a predictor
// for other features (encoder hash, feature shape), options out of range.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "stamo/latent/bundle.h"
#include "stamo/latent/stamo_encoder.h"
#include "stamo/dinowm/dinowm_planner.h"
#include "test_temp_dir.h"

namespace stamo {
namespace {
namespace fs = std::filesystem;

/// A bundle with a fresh (untrained) built-in encoder and no other parts.
fs::path make_bundle(const std::string& name) {
  const fs::path dir = test_temp_dir(name);
  StamoEncoder enc(StamoEncoderOptions{}, 1);
  enc.save(dir);
  Manifest m;
  m.env = "reach";
  m.action.dim = 2;
  m.action.low = {-0.05, -0.05};
  m.action.high = {0.05, 0.05};
  m.chunk = 4;
  set_encoder(dir, m, enc.info(), kStamoEncoderFile);
  write_manifest(dir, m);
  return dir;
}

LatentDynamicsOptions matching(const fs::path& dir) {
  const auto info = load_encoder(dir)->info();
  LatentDynamicsOptions o;
  o.tokens = info.dense_tokens;
  o.feature_dim = info.dense_dim;
  o.action_dim = 2;
  o.frameskip = 4;
  o.embed_dim = 16;
  o.layers = 1;
  o.heads = 2;
  o.mlp_dim = 16;
  return o;
}

void add_predictor(const fs::path& dir, const LatentDynamics& p) {
  p.save(dir);
  Manifest m = read_manifest(dir);
  add_part(dir, m, "predictor", kPredictorFile);
  write_manifest(dir, m);
}

std::string error_of(const fs::path& dir) {
  try {
    load_dinowm_planner(dir.string());
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(DinoWmBadInput, BundleWithoutPredictorNamesTheMissingPart) {
  const auto dir = make_bundle("nopred");
  const std::string msg = error_of(dir);
  EXPECT_NE(msg.find("predictor"), std::string::npos) << msg;
  EXPECT_NE(msg.find("train-predictor"), std::string::npos) << msg;
  fs::remove_all(dir);
}

TEST(DinoWmBadInput, MatchingPredictorLoads) {
  const auto dir = make_bundle("ok");
  LatentDynamics p(matching(dir), 1);
  p.set_encoder_hash(read_manifest(dir).encoder.hash);
  add_predictor(dir, p);
  EXPECT_EQ(error_of(dir), "");
  fs::remove_all(dir);
}

TEST(DinoWmBadInput, PredictorForAnotherEncoderHashNamesBothHashes) {
  const auto dir = make_bundle("hash");
  LatentDynamics p(matching(dir), 1);
  p.set_encoder_hash("00000000deadbeef");
  add_predictor(dir, p);  // the part's encoder_hash is right, the file's own record is not
  const std::string msg = error_of(dir);
  EXPECT_NE(msg.find("00000000deadbeef"), std::string::npos) << msg;
  EXPECT_NE(msg.find(read_manifest(dir).encoder.hash), std::string::npos) << msg;
  // A part registered for another encoder is refused by the manifest check too.
  Manifest m = read_manifest(dir);
  m.parts["predictor"].encoder_hash = "1111111111111111";
  write_manifest(dir, m);
  const std::string msg2 = error_of(dir);
  EXPECT_NE(msg2.find("1111111111111111"), std::string::npos) << msg2;
  fs::remove_all(dir);
}

TEST(DinoWmBadInput, PredictorForOtherFeatureShapeNamesBothShapes) {
  const auto dir = make_bundle("shape");
  auto o = matching(dir);
  o.tokens = 16;  // e.g. trained on a 4x4 grid
  LatentDynamics p(o, 1);
  p.set_encoder_hash(read_manifest(dir).encoder.hash);
  add_predictor(dir, p);
  const std::string msg = error_of(dir);
  const auto info = load_encoder(dir)->info();
  EXPECT_NE(msg.find("16x" + std::to_string(o.feature_dim)), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::to_string(info.dense_tokens) + "x" + std::to_string(info.dense_dim)), std::string::npos)
      << msg;
  fs::remove_all(dir);
}

TEST(DinoWmBadInput, CorruptPredictorFileNamesTheFile) {
  const auto dir = make_bundle("corrupt");
  LatentDynamics p(matching(dir), 1);
  add_predictor(dir, p);
  { std::ofstream(dir / kPredictorFile, std::ios::trunc) << "garbage"; }
  const std::string msg = error_of(dir);
  EXPECT_NE(msg.find("predictor.pt"), std::string::npos) << msg;
  fs::remove_all(dir);
}

/// Runs the CLI; returns the exit code and fills `err` with stderr.
int run_cli(const std::string& args, std::string* err) {
  // One file per process: ctest runs the tests of this binary in parallel processes.
  const fs::path errf =
      fs::temp_directory_path() / ("dinowm_bad_input_stderr_" + std::to_string(::getpid()) + ".txt");
  const std::string cmd = std::string(STAMO_BIN) + " " + args + " >/dev/null 2>" + errf.string();
  const int status = std::system(cmd.c_str());
  std::ifstream in(errf);
  err->assign(std::istreambuf_iterator<char>(in), {});
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(DinoWmBadInput, CompareRefusesHorizonsAndBudgetsOutOfRangeWithExit2NamingTheValue) {
  std::string err;
  EXPECT_EQ(run_cli("compare --env reach --horizon 0", &err), 2);
  EXPECT_NE(err.find("horizon"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --cem-topk 400", &err), 2);
  EXPECT_NE(err.find("topk"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --cem-iters 0", &err), 2);
  EXPECT_NE(err.find("iterations"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --budget -5", &err), 2);
  EXPECT_NE(err.find("budget"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --episodes 0", &err), 2);
  EXPECT_NE(err.find("episodes"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --first-episode -1", &err), 2);
  EXPECT_NE(err.find("--first-episode must be >= 0, got -1"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --env reach --model /nonexistent/bundle", &err), 2);
  EXPECT_NE(err.find("/nonexistent/bundle"), std::string::npos) << err;
}

// --chart-from draws a report's chart without running anything: the bars follow the report (stamo-open
// 4/4, dinowm-open 1/4), and a missing file, a JSON that is not a report or a missing --out are refused.
TEST(DinoWmBadInput, CompareChartFromAReportDrawsItsBarsAndRefusesBadReports) {
  const fs::path dir = fs::temp_directory_path() / ("stamo_chart_from_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto method = [](int successes, double call_ms) {
    nlohmann::json eps = nlohmann::json::array();
    for (int i = 0; i < 4; ++i)
      eps.push_back({{"episode", i}, {"success", i < successes}, {"call_ms", {call_ms, call_ms}}});
    return nlohmann::json{{"successes", successes}, {"episodes", 4}, {"plan_call_ms_p50", call_ms},
                          {"per_episode", eps}};
  };
  const nlohmann::json report = {{"env", "reach"},
                                 {"episodes", 4},
                                 {"stamo_path", "roadmap"},
                                 {"dinowm_options", {{"method", "cem"}, {"objective", "all"}}},
                                 {"methods", {{"stamo-open", method(4, 2.0)}, {"dinowm-open", method(1, 20000.0)}}}};
  std::ofstream(dir / "r.json") << report.dump();
  std::ofstream(dir / "not_a_report.json") << R"({"env": "reach"})";
  std::string err;
  ASSERT_EQ(run_cli("compare --chart-from " + (dir / "r.json").string() + " --out " + (dir / "c.png").string(), &err), 0)
      << err;
  const cv::Mat img = cv::imread((dir / "c.png").string(), cv::IMREAD_COLOR);  // BGR
  ASSERT_EQ(img.cols, 760);
  ASSERT_EQ(img.rows, 360);
  const cv::Vec3b blue(180, 119, 31), white(255, 255, 255), light(230, 180, 120);
  EXPECT_EQ(img.at<cv::Vec3b>(80, 134), blue);    // stamo-open's success bar reaches the top (4/4)
  EXPECT_EQ(img.at<cv::Vec3b>(80, 284), white);   // dinowm-open's (1/4) does not
  EXPECT_EQ(img.at<cv::Vec3b>(280, 284), light);  // but it is there near the axis
  EXPECT_EQ(run_cli("compare --chart-from " + (dir / "missing.json").string() + " --out " + (dir / "c.png").string(),
                    &err),
            2);
  EXPECT_NE(err.find("cannot read"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --chart-from " + (dir / "not_a_report.json").string() + " --out " +
                        (dir / "c.png").string(),
                    &err),
            2);
  EXPECT_NE(err.find("not a stamo compare report"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --chart-from " + (dir / "r.json").string(), &err), 2);
  EXPECT_NE(err.find("--chart-from needs --out"), std::string::npos) << err;
  EXPECT_EQ(run_cli("compare --episodes 2", &err), 2);
  EXPECT_NE(err.find("--env is required"), std::string::npos) << err;
  fs::remove_all(dir);
}

TEST(DinoWmBadInput, TrainPredictorRefusesAMissingBundleOrDataset) {
  std::string err;
  EXPECT_EQ(run_cli("train-predictor --model /nonexistent/b --data /nonexistent/d.hdf5", &err), 2);
  EXPECT_NE(err.find("/nonexistent/b"), std::string::npos) << err;
  const auto dir = make_bundle("cli");
  EXPECT_EQ(run_cli("train-predictor --model " + dir.string() + " --data /nonexistent/d.hdf5", &err), 2);
  EXPECT_NE(err.find("/nonexistent/d.hdf5"), std::string::npos) << err;
  EXPECT_EQ(run_cli("train-predictor --model " + dir.string() + " --data /nonexistent/d.hdf5 --history 2", &err), 2);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace stamo
