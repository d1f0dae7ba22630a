// The shipped encoders under models/<env>/ meet their measured quality on
// held-out episodes of data/<env>.hdf5 (both must exist; otherwise skipped).
// Thresholds sit a little below what `stamo encoder-report` measured for the
// committed bundles (models/README.md), so a regression in the encoder, its
// loader or the data pipeline fails here.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "stamo/data/dataset.h"
#include "stamo/latent/encoder_report.h"
#include "stamo/latent/stamo_encoder.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

struct Thresholds {
  double psnr, fg_psnr, state_r2;
};

// measured values minus a margin; see models/README.md
const std::map<std::string, Thresholds> kThresholds = {
    {"push_cube", {21.5, 14.5, 0.98}},   // measured 22.77 dB, 15.69 dB, min R^2 0.998
    {"reach", {23.5, 15.5, 0.95}},       // measured 24.87 dB, 16.63 dB, min R^2 0.979 (ee_z)
    {"wall", {15.5, 15.0, 0.98}},        // measured 16.72 dB, 16.27 dB, min R^2 0.999
    {"point_maze", {15.5, 15.0, 0.98}},  // measured 16.87 dB, 16.44 dB, min R^2 0.9997
};

class ShippedEncoder : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedEncoder, HeldOutReconstructionAndStateReadoutMeetThresholds) {
  const std::string env = GetParam();
  const fs::path model = fs::path(STAMO_SOURCE_DIR) / "models" / env / kStamoEncoderFile;
  const fs::path data = fs::path(STAMO_SOURCE_DIR) / "data" / (env + ".hdf5");
  if (!fs::exists(model) || !fs::exists(data)) GTEST_SKIP() << "needs " << model << " and " << data;
  const auto enc = StamoEncoder::load(model);
  const data::Dataset ds(data);
  EncoderReportOptions o;
  o.max_train_episodes = 60;
  o.max_valid_episodes = 12;
  o.horizons = {1};
  const EncoderReport r = encoder_report(*enc, ds, o);
  const Thresholds t = kThresholds.at(env);
  EXPECT_GE(r.psnr, t.psnr);
  EXPECT_GE(r.fg_psnr, t.fg_psnr);
  ASSERT_FALSE(r.readouts.empty());
  EXPECT_EQ(r.readouts.front().features, "latent");
  EXPECT_GE(r.readouts.front().state.min_r2, t.state_r2);
}

INSTANTIATE_TEST_SUITE_P(Models, ShippedEncoder, ::testing::Values("push_cube", "reach", "wall", "point_maze"));

}  // namespace
}  // namespace stamo
