// encoder_report's foreground under visual variation: with one dataset-wide
// median background, a table whose colour changes per episode is counted as
// foreground; the per-episode median counts only the moving discs.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <cstdio>
#include <random>

#include "stamo/data/dataset.h"
#include "stamo/latent/encoder_report.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

// 12 episodes of 16 frames: two discs moving in straight lines over a table
// whose grey level changes per episode (seeded). States: the discs' centres.
fs::path write_variation_dataset(const fs::path& dir) {
  data::DatasetMeta m;
  m.env = "synthetic_discs";
  m.action_meaning = {"dx", "dy"};
  m.state_names = {"a_x", "a_y", "b_x", "b_y"};
  m.action_low = Eigen::VectorXf::Constant(2, -1.f);
  m.action_high = Eigen::VectorXf::Constant(2, 1.f);
  m.control_hz = 10;
  m.width = m.height = 64;
  const fs::path out = dir / "discs_var.hdf5";
  data::DatasetWriter w(out, m);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> pos(14, 50), grey(60, 200);
  for (int e = 0; e < 12; ++e) {
    const double g = grey(rng);
    const double ax = pos(rng), ay = pos(rng), bx = pos(rng), by = pos(rng);
    const double adx = (pos(rng) - ax) / 16, ady = (pos(rng) - ay) / 16;
    data::Episode ep;
    const int T = 16;
    ep.actions = data::MatrixRowF::Zero(T, 2);
    ep.states.resize(T, 4);
    for (int t = 0; t < T; ++t) {
      cv::Mat img(64, 64, CV_8UC3, cv::Scalar(g, g, g * 0.9));
      const double x = ax + adx * t, y = ay + ady * t;
      cv::circle(img, cv::Point(int(x), int(y)), 6, cv::Scalar(220, 40, 40), cv::FILLED);
      cv::circle(img, cv::Point(int(bx), int(by)), 5, cv::Scalar(40, 60, 230), cv::FILLED);
      ep.images.push_back(img);
      ep.states.row(t) << float(x), float(y), float(bx), float(by);
      ep.actions.row(t) << float(adx), float(ady);
    }
    w.append(ep);
  }
  w.finish(4);  // episodes 0, 4, 8 held out
  return out;
}

TEST(EncoderReport, PerEpisodeBackgroundCountsOnlyTheMovingBodiesAsForeground) {
  const fs::path dir = fs::path(STAMO_BINARY_DIR) / "test_tmp" / "encoder_report_variation";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const data::Dataset ds(write_variation_dataset(dir));
  const StamoEncoder enc({}, 1);  // untrained: only the foreground mask is under test
  EncoderReportOptions o;
  o.horizons = {1};
  o.background = ForegroundBackground::kDataset;
  const EncoderReport whole = encoder_report(enc, ds, o);
  o.background = ForegroundBackground::kEpisode;
  const EncoderReport per = encoder_report(enc, ds, o);
  std::printf("foreground share: dataset median %.3f, per-episode median %.3f\n", whole.fg_fraction,
              per.fg_fraction);
  EXPECT_EQ(whole.background, ForegroundBackground::kDataset);
  EXPECT_EQ(per.background, ForegroundBackground::kEpisode);
  // The moving disc (r = 6) covers ~2.7% of a 64x64 frame; the static disc is
  // in every frame of its episode, so the episode median keeps it as background.
  EXPECT_GT(per.fg_fraction, 0.01);
  EXPECT_LT(per.fg_fraction, 0.06);
  // The table's grey level differs from the dataset median by more than the
  // threshold in most episodes: most pixels count as foreground.
  EXPECT_GT(whole.fg_fraction, 0.5);
  // The whole-image figures do not depend on the background.
  EXPECT_DOUBLE_EQ(whole.psnr, per.psnr);
}

TEST(EncoderReport, UnknownBackgroundIsRefusedNamingIt) {
  // A name is refused where it is parsed (--background), naming it; a value out of range by the report.
  try {
    (void)parse_foreground_background("median");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'median'"), std::string::npos) << e.what();
  }
  const fs::path dir = fs::path(STAMO_BINARY_DIR) / "test_tmp" / "encoder_report_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const data::Dataset ds(write_variation_dataset(dir));
  const StamoEncoder enc({}, 1);
  EncoderReportOptions o;
  o.background = static_cast<ForegroundBackground>(9);
  EXPECT_THROW(encoder_report(enc, ds, o), std::invalid_argument);
}

TEST(EncoderReportOptions, ValidateRefusesEmptyHorizonsAndParsingRefusesUnknownBackgroundsEscapingThem) {
  EXPECT_NO_THROW(EncoderReportOptions{}.validate());
  EncoderReportOptions o;
  o.horizons = {};
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.max_valid_episodes = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.background = static_cast<ForegroundBackground>(7);
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_EQ(parse_foreground_background("episode"), ForegroundBackground::kEpisode);
  EXPECT_EQ(to_string(ForegroundBackground::kDataset), "dataset");
  try {
    (void)parse_foreground_background("bad\x01name");
    ADD_FAILURE() << "background accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).find('\x01'), std::string::npos) << "control character echoed";
  }
}

}  // namespace
}  // namespace stamo
