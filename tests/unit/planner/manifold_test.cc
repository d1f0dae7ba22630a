#include "stamo/path/manifold.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <algorithm>
#include <chrono>
#include <limits>
#include <random>

#include "planner_fixtures.h"
#include "test_temp_dir.h"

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
  const auto file = test_temp_dir() / "manifold.bin";
  m.save(file);
  const LatentManifold l = LatentManifold::load(file);
  EXPECT_EQ(l.size(), m.size());
  EXPECT_DOUBLE_EQ(l.radius(), m.radius());
  EXPECT_EQ(l.chunk(), 4);
  EXPECT_DOUBLE_EQ(l.motion_length(), 0.05);
  EXPECT_EQ(l.hash(), m.hash());
  EXPECT_TRUE((l.points() - m.points()).isZero(0));
  std::filesystem::remove_all(file.parent_path());
}

TEST(LatentManifold, TruncatedOrForeignFileIsRefusedNamingTheFile) {
  const Embedding e;
  const auto file = test_temp_dir() / "manifold.bin";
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
  std::filesystem::remove_all(file.parent_path());
}

TEST(LatentManifold, WrongLatentSizeThrowsInvalidArgument) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  EXPECT_THROW(m.knn_distance(Eigen::VectorXf::Zero(3)), std::invalid_argument);
  std::mt19937_64 rng(1);
  EXPECT_THROW(LatentManifold::build({e(0, 0), e(1, 1)}, ManifoldOptions{}, rng), std::invalid_argument);
}

TEST(LatentManifold, ExtentIsTheDiagonalOfTheDataBoundingBox) {
  std::vector<LatentState> zs;
  for (const auto& [x, y] : {std::pair{0.f, 0.f}, {3.f, 0.f}, {0.f, 4.f}, {1.f, 1.f}, {2.f, 2.f}})
    zs.push_back(LatentState::from_flat(Eigen::Vector2f(x, y), 1, 2));
  std::mt19937_64 rng(1);
  ManifoldOptions o;
  o.k = 1;
  const LatentManifold m = LatentManifold::build(zs, o, rng);
  EXPECT_NEAR(m.extent(), 5.0, 1e-6);  // the box [0, 3] x [0, 4]
  const auto file = test_temp_dir() / "manifold.bin";
  m.save(file);
  EXPECT_NEAR(LatentManifold::load(file).extent(), 5.0, 1e-6);
  std::filesystem::remove_all(file.parent_path());
}

// Latents 1e6 apart once made one chord check allocate (distance / resolution) x size() distances
// (6.2 GB, then std::bad_alloc): a chord that needs more than kMaxChordPoints points is invalid
// without a single point being checked.
TEST(ChordCheck, AChordNeedingMoreThanTheCapIsInvalidWithoutBeingChecked) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  const double res = m.radius() / 2;
  const Eigen::VectorXf a = e(0.2, 0.9).flat();
  Eigen::VectorXf b = a;
  b[0] += 1e6f;
  EXPECT_EQ(chord_steps(a, b, res), -1);
  EXPECT_THROW(chord_points(a, b, res), std::invalid_argument);
  int checked = 0;
  const auto exempt_all = [&](const Eigen::VectorXf&) { return ++checked > 0; };
  EXPECT_FALSE(m.chord_valid(a, b, res, exempt_all));
  EXPECT_EQ(checked, 0) << "points of an over-long chord were checked";
  EXPECT_FALSE(m.segment_valid(a, b, res));
  Eigen::VectorXf inf = a;
  inf[1] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(chord_steps(a, inf, res), -1);
  // Just within the cap, a chord whose every point is exempt is valid (it is checked, block by block).
  Eigen::VectorXf c = a;
  c[0] += static_cast<float>(res * (kMaxChordPoints - 2));
  ASSERT_GT(chord_steps(a, c, res), kChordBlock);
  EXPECT_TRUE(m.chord_valid(a, c, res, exempt_all));
  EXPECT_GT(checked, kChordBlock) << "the check stopped after its first block";
}

// A chord is checked kChordBlock points at a time: the decision is the one over all its points at once.
TEST(ChordCheck, LongChordsCheckedInBlocksDecideAsOneBatchOverAllPoints) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  const double res = 0.0009;  // ~1000 points over a chord of the unit square
  const std::pair<Eigen::Vector2d, Eigen::Vector2d> chords[] = {
      {{0.02, 0.9}, {0.98, 0.9}},   // through the gap: valid
      {{0.2, 0.3}, {0.8, 0.3}},     // through the wall: invalid in the middle
      {{0.02, 0.95}, {0.45, 0.5}},  // valid until it enters the wall near its end
      {{0.5, 0.5}, {0.02, 0.95}},   // from inside the wall: invalid at once
  };
  int valid = 0;
  for (const auto& [p, q] : chords) {
    const Eigen::VectorXf a = e(p.x(), p.y()).flat(), b = e(q.x(), q.y()).flat();
    const long steps = chord_steps(a, b, res);
    ASSERT_GT(steps, 2 * kChordBlock);
    ASSERT_LT(steps, kMaxChordPoints);
    const std::vector<char> in = m.within_radius(chord_points(a, b, steps, 0, steps + 1));
    const bool all = std::all_of(in.begin(), in.end(), [](char c) { return c != 0; });
    EXPECT_EQ(m.chord_valid(a, b, res), all) << p.transpose() << " -> " << q.transpose();
    valid += all;
  }
  EXPECT_EQ(valid, 1);
}

TEST(ChordCheck, APassedDeadlineFailsTheCheckAndSaysSo) {
  const Embedding e;
  const LatentManifold m = wall_manifold(e);
  const Eigen::VectorXf a = e(0.02, 0.9).flat(), b = e(0.98, 0.9).flat();
  bool expired = false;
  EXPECT_TRUE(m.chord_valid(a, b, m.radius() / 2, {}, Deadline::after_ms(60e3), &expired));
  EXPECT_FALSE(expired);
  const Deadline passed = Deadline::after_ms(1, Deadline::Clock::now() - std::chrono::seconds(1));
  EXPECT_TRUE(passed.expired());
  EXPECT_FALSE(m.chord_valid(a, b, m.radius() / 2, {}, passed, &expired));
  EXPECT_TRUE(expired);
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
