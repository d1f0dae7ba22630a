// LIBERO stores its camera images upside down (MuJoCo's OpenGL rows); the dataset reader
// returns them upright by default. The files are written in LIBERO's layout by h5py
// (tests/fixtures/make_libero_file.py, Debian's python3-h5py), as LIBERO's own are.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "stamo/data/dataset.h"

namespace fs = std::filesystem;
using stamo::data::Dataset;
using stamo::data::ImageFlip;

namespace {

constexpr int kH = 24, kW = 32;  // the fixture's image size

/// The fixture's upright pixel (y, x) of step t of demo d.
cv::Vec3b upright(int y, int x, int t, int d) {
  return {static_cast<uint8_t>((4 * y + t) % 256), static_cast<uint8_t>((4 * x + d) % 256),
          static_cast<uint8_t>(y < kH / 4 ? 200 : 10)};
}

/// A LIBERO-layout file with data attribute macros_image_convention = `convention`
/// ("absent": no such attribute), or skips the test when h5py is missing.
fs::path libero_file(const std::string& convention) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "libero_orientation" / info->name();
  fs::create_directories(dir);
  const fs::path out = dir / ("libero_" + convention + ".hdf5");
  fs::remove(out);
  const std::string cmd = "/usr/bin/python3 " + std::string(STAMO_SOURCE_DIR) +
                          "/tests/fixtures/make_libero_file.py --out " + out.string() + " --convention " +
                          convention;
  if (std::system(cmd.c_str()) != 0 || !fs::exists(out)) return {};
  return out;
}

bool h5py_missing() { return std::system("/usr/bin/python3 -c 'import h5py' 2>/dev/null") != 0; }

/// Every pixel of every step of every demo equals the upright image (flipped: rows reversed).
void expect_images(const Dataset& ds, bool upside_down) {
  ASSERT_EQ(ds.num_episodes(), 2);
  for (int d = 0; d < 2; ++d) {
    const auto ep = ds.episode(d);
    ASSERT_EQ(ep.length(), 5);
    for (int t = 0; t < ep.length(); ++t) {
      const cv::Mat& img = ep.images[static_cast<size_t>(t)];
      ASSERT_EQ(img.rows, kH);
      ASSERT_EQ(img.cols, kW);
      int wrong = 0;
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x)
          wrong += img.at<cv::Vec3b>(y, x) != upright(upside_down ? kH - 1 - y : y, x, t, d);
      EXPECT_EQ(wrong, 0) << "demo " << d << " step " << t;
    }
  }
}

}  // namespace

TEST(LiberoOrientation, OpenGlConventionFileIsReadUpright) {
  if (h5py_missing()) GTEST_SKIP() << "python3-h5py is not installed (scripts/install-deps.sh installs it)";
  const fs::path p = libero_file("opengl");
  ASSERT_FALSE(p.empty());
  const Dataset ds(p);
  EXPECT_EQ(ds.obs_key(), "agentview_rgb");
  EXPECT_TRUE(ds.images_flipped());
  EXPECT_NE(ds.image_orientation().find("macros_image_convention=opengl"), std::string::npos)
      << ds.image_orientation();
  expect_images(ds, /*upside_down=*/false);
  // The top quarter of an upright agentview frame is the blue-ish band.
  EXPECT_EQ(ds.episode(0).images[0].at<cv::Vec3b>(0, 0)[2], 200);
  // The wrist camera too.
  const Dataset wrist(p, "eye_in_hand");
  EXPECT_TRUE(wrist.images_flipped());
  EXPECT_EQ(wrist.episode(1).images[2].at<cv::Vec3b>(0, 0)[2], 200);
}

TEST(LiberoOrientation, FlipNoneReturnsTheStoredUpsideDownRows) {
  if (h5py_missing()) GTEST_SKIP() << "python3-h5py is not installed (scripts/install-deps.sh installs it)";
  const fs::path p = libero_file("opengl");
  ASSERT_FALSE(p.empty());
  const Dataset ds(p, "", {}, ImageFlip::kNone);
  EXPECT_FALSE(ds.images_flipped());
  expect_images(ds, /*upside_down=*/true);
}

TEST(LiberoOrientation, LiberoFileWithoutConventionAttributeIsAlsoFlippedUpright) {
  if (h5py_missing()) GTEST_SKIP() << "python3-h5py is not installed (scripts/install-deps.sh installs it)";
  const fs::path p = libero_file("absent");  // older LIBERO files: bddl_file_name, problem_info
  ASSERT_FALSE(p.empty());
  const Dataset ds(p);
  EXPECT_TRUE(ds.images_flipped());
  expect_images(ds, /*upside_down=*/false);
}

TEST(LiberoOrientation, OpenCvConventionFileIsAlreadyUprightAndNotFlipped) {
  if (h5py_missing()) GTEST_SKIP() << "python3-h5py is not installed (scripts/install-deps.sh installs it)";
  const fs::path p = libero_file("opencv");
  ASSERT_FALSE(p.empty());
  const Dataset ds(p);
  EXPECT_FALSE(ds.images_flipped());
  expect_images(ds, /*upside_down=*/false);
  // kVertical is honoured on any file.
  const Dataset flipped(p, "", {}, ImageFlip::kVertical);
  EXPECT_TRUE(flipped.images_flipped());
  expect_images(flipped, /*upside_down=*/true);
}

TEST(LiberoOrientation, UnknownConventionIsRefusedNamingIt) {
  if (h5py_missing()) GTEST_SKIP() << "python3-h5py is not installed (scripts/install-deps.sh installs it)";
  const fs::path p = libero_file("directx");
  ASSERT_FALSE(p.empty());
  try {
    const Dataset ds(p);
    FAIL() << "an unknown image convention was accepted";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("macros_image_convention"), std::string::npos) << m;
    EXPECT_NE(m.find("directx"), std::string::npos) << m;
  }
  // An explicit orientation reads it.
  EXPECT_FALSE(Dataset(p, "", {}, ImageFlip::kNone).images_flipped());
}
