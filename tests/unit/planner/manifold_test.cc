#include "stamo/planner/manifold.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "planner_fixtures.h"

namespace stamo {
namespace {

using testing::Embedding;
using testing::wall_latents;
using testing::wall_manifold;

TEST(LatentManifold, RadiusIsAQuantileOfTheDataOwnLeaveOneOutDistances) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  // Grid spacing 0.02: the 5th neighbour of an interior point is at 0.02*sqrt(2)
  // (4 at 0.02, then diagonals); a border point's is at most 0.04; scale 1.5.
  EXPECT_GE(m.radius(), 1.5 * 0.02 - 1e-4);
  EXPECT_LE(m.radius(), 1.5 * 0.04 + 1e-4);
  int valid = 0;
  for (int r = 0; r < m.size(); ++r) valid += m.valid(m.points().row(r).transpose());
  // Data points see themselves, so nearly all are valid (the quantile is of leave-one-out distances).
  EXPECT_GE(valid, static_cast<int>(0.95 * m.size()));
}

TEST(LatentManifold, PointsInsideTheWallAreInvalidAndFreeOnesValid) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  EXPECT_FALSE(m.valid(e(0.5, 0.3).flat()));
  EXPECT_TRUE(m.valid(e(0.21, 0.33).flat()));
  EXPECT_FALSE(m.segment_valid(e(0.2, 0.3).flat(), e(0.8, 0.3).flat()));
  EXPECT_TRUE(m.segment_valid(e(0.2, 0.9).flat(), e(0.8, 0.9).flat()));
  EXPECT_DOUBLE_EQ(m.confidence(e(0.21, 0.33).flat()), 1.0);
  EXPECT_LT(m.confidence(e(0.5, 0.3).flat()), 0.5);
}

TEST(LatentManifold, WithinRadiusDecidesAsTheKthNeighbourDistanceDoes) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  // Points all over the square and around it, many near the validity boundary (the wall's face).
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.1, 1.1);
  MatrixRowF zs(3000, 8);
  for (int i = 0; i < zs.rows(); ++i) {
    const double x = i % 3 == 0 ? 0.4 - 0.06 * (u(rng) + 0.1) / 1.2 + 0.01 : u(rng);
    zs.row(i) = e(x, u(rng)).flat().transpose();
  }
  const std::vector<char> in = m.within_radius(zs);
  const Eigen::VectorXd d = m.knn_distances(zs);
  int valid = 0, mismatch = 0;
  for (int i = 0; i < zs.rows(); ++i) {
    valid += in[static_cast<size_t>(i)];
    mismatch += (in[static_cast<size_t>(i)] != 0) != (d[i] <= m.radius());
  }
  EXPECT_EQ(mismatch, 0);
  EXPECT_GT(valid, 300);                 // both answers occur
  EXPECT_LT(valid, zs.rows() - 300);
  EXPECT_TRUE(LatentManifold{}.within_radius(MatrixRowF(0, 0)).empty());
}

TEST(LatentManifold, SubsamplesToMaxPoints) {
  const Embedding e;
  std::mt19937_64 rng(1);
  ManifoldOptions o;
  o.max_points = 500;
  const LatentManifold m = LatentManifold::build(wall_latents(e), o, rng);
  EXPECT_EQ(m.size(), 500);
  EXPECT_EQ(m.tokens(), 2);
  EXPECT_EQ(m.dim(), 4);
}

TEST(LatentManifold, SaveLoadRoundTripKeepsPointsRadiusAndHash) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  const auto file = std::filesystem::temp_directory_path() / "stamo_manifold_test.bin";
  m.save(file);
  const LatentManifold l = LatentManifold::load(file);
  EXPECT_EQ(l.size(), m.size());
  EXPECT_DOUBLE_EQ(l.radius(), m.radius());
  EXPECT_EQ(l.chunk(), 4);
  EXPECT_DOUBLE_EQ(l.motion_length(), 0.05);
  EXPECT_EQ(l.hash(), m.hash());
  EXPECT_TRUE((l.points() - m.points()).isZero(0));
  std::filesystem::remove(file);
}

TEST(LatentManifold, TruncatedOrForeignFileIsRefusedNamingTheFile) {
  const Embedding e;
  const auto file = std::filesystem::temp_directory_path() / "stamo_manifold_trunc.bin";
  wall_manifold(e).save(file);
  std::filesystem::resize_file(file, std::filesystem::file_size(file) - 10);
  try {
    LatentManifold::load(file);
    FAIL() << "truncated file loaded";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find(file.string()), std::string::npos) << err.what();
  }
  { std::ofstream(file) << "hello\n"; }
  EXPECT_THROW(LatentManifold::load(file), std::runtime_error);
  std::filesystem::remove(file);
  EXPECT_THROW(LatentManifold::load(file), std::runtime_error);
}

TEST(LatentManifold, WrongLatentSizeThrowsInvalidArgument) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  EXPECT_THROW(m.knn_distance(Eigen::VectorXf::Zero(3)), std::invalid_argument);
  std::mt19937_64 rng(1);
  EXPECT_THROW(LatentManifold::build({e(0, 0), e(1, 1)}, ManifoldOptions{}, rng), std::invalid_argument);
}

TEST(MedianMotionLength, IsTheMedianOfChunkDisplacements) {
  const Embedding e;
  std::vector<LatentState> ep;
  for (int t = 0; t < 9; ++t) ep.push_back(e(0.01 * t, 0));
  EXPECT_NEAR(median_motion_length({ep}, 4), 0.04, 1e-5);
  EXPECT_EQ(median_motion_length({ep}, 20), 0);
}

}  // namespace
}  // namespace stamo
