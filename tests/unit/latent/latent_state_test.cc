#include "stamo/latent/latent_state.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>

namespace stamo {
namespace {

LatentState random_state(int t, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.f, 3.f);
  MatrixRowF m(t, d);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  return LatentState(m);
}

TEST(LatentState, InterpolationEndpointsAreExactlyTheInputs) {
  const LatentState a = random_state(2, 32, 1), b = random_state(2, 32, 2);
  for (int k : {1, 3, 7, 10}) {
    const auto path = interpolate(a, b, k);
    ASSERT_EQ(path.size(), static_cast<size_t>(k + 1));
    EXPECT_TRUE((path.front().matrix().array() == a.matrix().array()).all()) << "k=" << k;
    EXPECT_TRUE((path.back().matrix().array() == b.matrix().array()).all()) << "k=" << k;
  }
}

TEST(LatentState, InterpolationIsEvenlySpacedOnTheStraightLine) {
  const LatentState a = random_state(2, 16, 3), b = random_state(2, 16, 4);
  const int k = 8;
  const auto path = interpolate(a, b, k);
  const float step = a.distance(b) / k;
  const LatentState seg = a.motion_to(b) * (1.f / k);
  for (int i = 0; i < k; ++i) {
    EXPECT_NEAR(path[i].distance(path[i + 1]), step, 1e-4f) << "segment " << i;
    EXPECT_LT(path[i].motion_to(path[i + 1]).distance(seg), 1e-4f) << "segment " << i;
  }
}

TEST(LatentState, InterpolationRejectsBadSegmentCountAndShapeMismatch) {
  const LatentState a = random_state(2, 8, 5), b = random_state(2, 8, 6);
  EXPECT_THROW(interpolate(a, b, 0), std::invalid_argument);
  EXPECT_THROW(interpolate(a, b, -2), std::invalid_argument);
  EXPECT_THROW(interpolate(a, random_state(2, 9, 7), 4), std::invalid_argument);
  EXPECT_THROW(interpolate(a, random_state(3, 8, 7), 4), std::invalid_argument);
}

TEST(LatentState, ArithmeticRejectsShapeMismatchNamingBothShapes) {
  const LatentState a = random_state(2, 8, 5), c = random_state(2, 4, 6);
  EXPECT_THROW(a + c, std::invalid_argument);
  EXPECT_THROW(a - c, std::invalid_argument);
  EXPECT_THROW(a.distance(c), std::invalid_argument);
  try {
    (void)a.motion_to(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2x8"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2x4"), std::string::npos) << e.what();
  }
}

TEST(LatentState, MotionIsTheDifferenceAndAddsBackToTheGoal) {
  const LatentState a = random_state(2, 8, 8), b = random_state(2, 8, 9);
  const LatentState m = a.motion_to(b);
  EXPECT_LT((a + m).distance(b), 1e-5f);
  EXPECT_LT((b - a).distance(m), 1e-6f);
  EXPECT_NEAR(m.norm(), a.distance(b), 1e-5f);
}

TEST(LatentState, FlatIsTokenMajorAndRoundTrips) {
  MatrixRowF m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  const LatentState s(m);
  const Eigen::VectorXf v = s.flat();
  ASSERT_EQ(v.size(), 6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(v[i], static_cast<float>(i + 1));
  const LatentState r = LatentState::from_flat(v, 2, 3);
  EXPECT_TRUE((r.matrix().array() == m.array()).all());
  EXPECT_THROW(LatentState::from_flat(v, 4, 2), std::invalid_argument);
}

TEST(LatentState, ShapeQueriesAndFiniteness) {
  LatentState z(2, 5);
  EXPECT_EQ(z.tokens(), 2);
  EXPECT_EQ(z.dim(), 5);
  EXPECT_EQ(z.size(), 10);
  EXPECT_FALSE(z.empty());
  EXPECT_TRUE(LatentState().empty());
  EXPECT_TRUE(z.all_finite());
  z.matrix()(1, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(z.all_finite());
  EXPECT_THROW(LatentState(-1, 3), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
