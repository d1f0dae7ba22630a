#include <gtest/gtest.h>

#include <chrono>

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
  EXPECT_TRUE(o.honour_deadline);
  EXPECT_EQ(parse_test_backend_spec("fast").delay_ms, 0);
  const auto s = parse_test_backend_spec("late:40:stubborn");
  EXPECT_EQ(s.delay_ms, 40);
  EXPECT_FALSE(s.honour_deadline);
  EXPECT_THROW(parse_test_backend_spec("x:abc"), std::invalid_argument);
  EXPECT_THROW(parse_test_backend_spec(":5"), std::invalid_argument);
  EXPECT_THROW(parse_test_backend_spec("x:5:other"), std::invalid_argument);
  EXPECT_THROW(parse_test_backend_spec("x:-5"), std::invalid_argument);
}

TEST(TestBackend, WakesAtTheDeadlineAndAnswersDeadlineExceeded) {
  auto b = make_test_backend({.name = "slow", .delay_ms = 2000});
  PlanInput in;
  in.start_image = gradient(0);
  in.goal_image = gradient(5);
  in.options.deadline_ms = 50;
  const auto t0 = std::chrono::steady_clock::now();
  const PlanResult r = b->plan(in);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.status, PlanStatus::kDeadlineExceeded) << r.message;
  EXPECT_LT(ms, 1000.0);  // woke at the deadline, not after the 2 s plan
  in.options.deadline_ms = 0;
  auto fast = make_test_backend({.name = "fast", .delay_ms = 20});
  EXPECT_TRUE(fast->plan(in));
}

TEST(TestBackend, AStubbornBackendSleepsPastTheDeadlineAndAThrowingOneThrows) {
  auto b = make_test_backend({.name = "late", .delay_ms = 120, .honour_deadline = false});
  PlanInput in;
  in.start_image = gradient(0);
  in.goal_image = gradient(5);
  in.options.deadline_ms = 10;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(b->plan(in).status, PlanStatus::kDeadlineExceeded);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(ms, 110.0);
  auto t = make_test_backend({.name = "boom", .throw_message = "boom"});
  EXPECT_THROW(t->plan(in), std::runtime_error);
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

TEST(TestBackendOptions, ValidateRefusesAnEmptyNameBadSizesAndDelays) {
  EXPECT_NO_THROW(TestBackendOptions{}.validate());
  TestBackendOptions o;
  o.name = "";
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.chunk = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.delay_ms = -1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo::service
