#include "stamo/eval/probe.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "stamo/models/features.h"
#include "synthetic.h"

namespace stamo {
namespace {

std::vector<FeatureSet> synthetic_sets() {
  testing::SyntheticWorld clean(2, 8, 1e-3, 1), noisy(2, 8, 0.3, 1);
  std::vector<EpisodeFeatures> states_train, states_test;
  FeatureSet a{"stamo", clean.episodes(40, 25, 10, &states_train), clean.episodes(10, 25, 11, &states_test)};
  FeatureSet b{"noisy", noisy.episodes(40, 25, 10), noisy.episodes(10, 25, 11)};
  FeatureSet s{"state", states_train, states_test};
  return {a, b, s};
}

TEST(ProbeTest, CleanLatentMotionBeatsNoisyFeaturesAndTheMeanActionFloor) {
  ProbeOptions o;
  o.horizons = {1, 4};
  o.mlp_options.hidden = 32;
  o.mlp_options.max_epochs = 30;
  std::vector<std::string> log;
  const ProbeReport r = run_probe(synthetic_sets(), o, [&](const std::string& m) { log.push_back(m); });
  EXPECT_EQ(log.size(), 2u * 3u * 2u);  // horizons x sets x heads
  for (int k : {1, 4}) {
    const double floor = r.mse("mean action", "-", k);
    ASSERT_TRUE(std::isfinite(floor));
    EXPECT_LT(r.mse("stamo", "linear", k), 0.5 * floor) << "k=" << k;
    EXPECT_LT(r.mse("stamo", "linear", k), r.mse("noisy", "linear", k)) << "k=" << k;
    EXPECT_TRUE(std::isfinite(r.mse("stamo", "mlp", k)));
    // Same episodes, same actions: the latent (a linear image of the state) matches the state row.
    EXPECT_NEAR(r.mse("stamo", "linear", k), r.mse("state", "linear", k), 0.05 * floor);
  }
  EXPECT_EQ(r.rows().size(), 1u + 3u * 2u);
  const std::string md = r.markdown("m^2");
  EXPECT_NE(md.find("| stamo | linear |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mean action | - |"), std::string::npos) << md;
  EXPECT_NE(md.find("m^2"), std::string::npos);
  const nlohmann::json j = r.to_json();
  EXPECT_EQ(j["entries"].size(), r.entries.size());

  const cv::Mat plot = plot_probe(r, "synthetic probe", "m^2");
  ASSERT_EQ(plot.type(), CV_8UC3);
  EXPECT_EQ(plot.cols, 960);
  // The stamo line colour (RGB 214, 39, 40) is drawn somewhere.
  cv::Mat mask;
  cv::inRange(plot, cv::Scalar(200, 30, 30), cv::Scalar(225, 50, 50), mask);
  EXPECT_GT(cv::countNonZero(mask), 50);
}

TEST(ProbeTest, TooShortEpisodesAreReportedNotCrashed) {
  ProbeOptions o;
  o.horizons = {30};
  o.mlp = false;
  EXPECT_THROW(run_probe(synthetic_sets(), o), std::invalid_argument);
  o.horizons = {0};
  EXPECT_THROW(run_probe(synthetic_sets(), o), std::invalid_argument);
}

TEST(ProbeOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  ProbeOptions o;
  EXPECT_NO_THROW(o.validate());
  o.horizons = {1, 0};
  try {
    o.validate();
    ADD_FAILURE() << "horizon 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ProbeOptions: every horizon must be >= 1, got 0"), std::string::npos) << e.what();
  }
  o = {};
  o.ridge = o.mlp = false;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.mlp_options.hidden = 0;  // the heads' own options are checked too
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(FeaturesTest, PooledPixelsAndDensePoolingHaveTheDocumentedShape) {
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(255, 0, 0));
  img(cv::Rect(0, 0, 8, 8)).setTo(cv::Scalar(0, 255, 0));
  const Eigen::RowVectorXf p = pooled_pixels(img, 8);
  ASSERT_EQ(p.size(), 8 * 8 * 3);
  EXPECT_FLOAT_EQ(p[0], 0.0f);   // top-left cell is green
  EXPECT_FLOAT_EQ(p[1], 1.0f);
  EXPECT_FLOAT_EQ(p[3], 1.0f);   // next cell red
  EXPECT_THROW(pooled_pixels(cv::Mat(), 8), std::invalid_argument);

  MatrixRowF dense(64, 2);  // 8x8 grid, d = 2
  for (int r = 0; r < 64; ++r) {
    dense(r, 0) = static_cast<float>(r / 8);  // row index
    dense(r, 1) = 1.0f;
  }
  const Eigen::RowVectorXf d = pool_dense(dense, 4);
  ASSERT_EQ(d.size(), 16 * 2);
  EXPECT_FLOAT_EQ(d[0], 0.5f);          // rows 0-1 averaged
  EXPECT_FLOAT_EQ(d[(3 * 4) * 2], 6.5f);  // cell row 3: rows 6-7
  EXPECT_FLOAT_EQ(d[1], 1.0f);
}

}  // namespace
}  // namespace stamo
