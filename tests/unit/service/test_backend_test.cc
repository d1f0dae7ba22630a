#include <gtest/gtest.h>

#include "stamo/service/plan_backend.h"

namespace stamo::service {
namespace {

cv::Mat gradient(int shift) {
  cv::Mat m(64, 64, CV_8UC3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y) % 251);
  return m;
}

TEST(TestBackend, SameInputGivesTheSamePlanBitForBit) {
  auto b = make_test_backend();
  PlanInput in;
  in.start_image = gradient(0);
  in.goal_image = gradient(5);
  const PlanResult a = b->plan(in), c = b->plan(in);
  ASSERT_TRUE(a) << a.message;
  EXPECT_TRUE((a.actions.array() == c.actions.array()).all());
  ASSERT_EQ(a.waypoints.size(), 9u);  // min(max_waypoints 32, 8) segments
  EXPECT_EQ(a.actions.rows(), 8 * 4);
  EXPECT_EQ(a.actions.cols(), 2);
  EXPECT_GT((a.waypoints.front().matrix() - a.waypoints.back().matrix()).norm(), 0.0f);
}

TEST(TestBackend, WrongImageSizeAndNanLatentAreInvalidInput) {
  auto b = make_test_backend();
  PlanInput in;
  in.start_image = cv::Mat(32, 32, CV_8UC3, cv::Scalar::all(0));
  in.goal_image = in.start_image;
  EXPECT_EQ(b->plan(in).status, PlanStatus::kInvalidInput);
  PlanInput l;
  l.start_latent = LatentState(2, 8);
  l.goal_latent = LatentState(2, 8);
  l.goal_latent.matrix()(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(b->plan(l).status, PlanStatus::kInvalidInput);
}

TEST(TestBackend, SpecParsesNameAndDelayAndRejectsGarbage) {
  const auto o = parse_test_backend_spec("slow:250");
  EXPECT_EQ(o.name, "slow");
  EXPECT_EQ(o.delay_ms, 250);
  EXPECT_EQ(parse_test_backend_spec("fast").delay_ms, 0);
  EXPECT_THROW(parse_test_backend_spec("x:abc"), std::invalid_argument);
  EXPECT_THROW(parse_test_backend_spec(":5"), std::invalid_argument);
}

TEST(BackendRegistry, RejectsDuplicateNamesAndFindsByName) {
  BackendRegistry r;
  r.add(make_test_backend({.name = "a"}));
  r.add(make_test_backend({.name = "b"}));
  EXPECT_THROW(r.add(make_test_backend({.name = "a"})), std::invalid_argument);
  EXPECT_EQ(r.find("b")->description().name, "b");
  EXPECT_EQ(r.find("c"), nullptr);
  EXPECT_EQ(r.names(), (std::vector<std::string>{"a", "b"}));
}

}  // namespace
}  // namespace stamo::service
