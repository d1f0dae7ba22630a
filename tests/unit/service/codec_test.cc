#include "codec.h"

#include <gtest/gtest.h>

#include <limits>
#include <opencv2/imgcodecs.hpp>

namespace stamo::service {
namespace {

PlanResult sample_result() {
  PlanResult r;
  r.status = PlanStatus::kOk;
  r.actions.resize(6, 3);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 3; ++j) r.actions(i, j) = 0.1 * i - 0.37 * j + 1e-17 * (i + 1);
  r.chunk = 2;
  for (int w = 0; w < 4; ++w) {
    LatentState z(2, 5);
    for (int t = 0; t < 2; ++t)
      for (int d = 0; d < 5; ++d) z.matrix()(t, d) = static_cast<float>(w * 100 + t * 10 + d) / 7.0f;
    r.waypoints.push_back(z);
  }
  r.mode = PathMode::kOmpl;
  r.confidence = 0.625;
  r.timings.encode_ms = 1.5;
  r.timings.total_ms = 4.25;
  return r;
}

TEST(ServiceCodec, ReplyRoundTripKeepsActionsAndWaypointsBitForBit) {
  const PlanResult r = sample_result();
  detail::WireReply w;
  w.guid = 42;
  w.seq = 7;
  w.status = ReplyStatus::kOk;
  w.model_hash = "abc";
  w.set_result(r, true);
  stamo_msg_PlanReply msg;
  w.to_msg(msg);
  const PlanReplyData d = detail::reply_from_msg(msg);
  EXPECT_EQ(d.guid, 42u);
  EXPECT_EQ(d.seq, 7);
  EXPECT_EQ(d.status, ReplyStatus::kOk);
  EXPECT_EQ(d.model_hash, "abc");
  ASSERT_EQ(d.result.actions.rows(), 6);
  ASSERT_EQ(d.result.actions.cols(), 3);
  EXPECT_TRUE((d.result.actions.array() == r.actions.array()).all());
  ASSERT_EQ(d.result.waypoints.size(), r.waypoints.size());
  for (size_t i = 0; i < r.waypoints.size(); ++i) {
    EXPECT_TRUE((d.result.waypoints[i].matrix().array() == r.waypoints[i].matrix().array()).all()) << i;
  }
  EXPECT_EQ(d.result.chunk, 2);
  EXPECT_EQ(d.result.mode, PathMode::kOmpl);
  EXPECT_EQ(d.result.confidence, 0.625);
  EXPECT_EQ(d.result.timings.total_ms, 4.25);
}

TEST(ServiceCodec, ReplyWithoutWaypointsCarriesNone) {
  detail::WireReply w;
  w.status = ReplyStatus::kOk;
  w.set_result(sample_result(), false);
  stamo_msg_PlanReply msg;
  w.to_msg(msg);
  EXPECT_TRUE(detail::reply_from_msg(msg).result.waypoints.empty());
}

TEST(ServiceCodec, RequestRoundTripKeepsEveryField) {
  PlanRequestData q;
  q.model = "push";
  q.start = ImageData::raw(cv::Mat(4, 3, CV_8UC3, cv::Scalar(1, 2, 3)));
  q.goal = ImageData::encoded({9, 8, 7});
  q.options.refine = false;
  q.options.head = "mlp";
  q.options.path_planner = PathPlanner::kPrm;
  q.options.search = PlanSearch::kCem;
  q.options.max_waypoints = 9;
  q.options.min_waypoints = 2;
  q.options.deadline_ms = 12.5;
  q.options.seed = 99;
  q.return_waypoints = false;
  stamo_msg_PlanRequest msg;
  detail::request_to_msg(q, 5, 6, msg);
  const detail::IncomingRequest in = detail::request_from_msg(msg);
  EXPECT_TRUE(in.wire_error.empty()) << in.wire_error;
  EXPECT_EQ(in.guid, 5u);
  EXPECT_EQ(in.seq, 6);
  EXPECT_EQ(in.data.model, "push");
  EXPECT_EQ(in.data.start.format, ImageData::Format::kRawRgb8);
  EXPECT_EQ(in.data.start.width, 3);
  EXPECT_EQ(in.data.start.height, 4);
  EXPECT_EQ(in.data.start.bytes, q.start.bytes);
  EXPECT_EQ(in.data.goal.bytes, q.goal.bytes);
  EXPECT_FALSE(in.data.options.refine);
  EXPECT_EQ(in.data.options.head, "mlp");
  EXPECT_EQ(in.data.options.path_planner, PathPlanner::kPrm);
  EXPECT_EQ(in.data.options.search, PlanSearch::kCem);
  EXPECT_EQ(in.data.options.max_waypoints, 9);
  EXPECT_EQ(in.data.options.min_waypoints, 2);
  EXPECT_EQ(in.data.options.deadline_ms, 12.5);
  EXPECT_EQ(in.data.options.seed, 99u);
  EXPECT_FALSE(in.data.return_waypoints);
  // start pixels, goal bytes 3, "push" 4, "mlp" 3, "prm" 3, "cem" 3
  EXPECT_EQ(in.wire_bytes, q.start.bytes.size() + 3 + 4 + 3 + 3 + 3);
}

TEST(ServiceCodec, AnEmptyPlannerNameMeansTheDefaultPlannerAndEmptyHeadAndSearchStayBundleDefaults) {
  PlanRequestData q;
  q.model = "m";
  q.start_latent = LatentState(1, 2);
  q.goal_latent = LatentState(1, 2);
  q.options.path_planner = PathPlanner::kNone;
  stamo_msg_PlanRequest msg;
  detail::request_to_msg(q, 1, 1, msg);
  EXPECT_STREQ(msg.options.planner, "none");
  EXPECT_STREQ(msg.options.search, "");  // no search asked: the bundle's default
  msg.options.planner = const_cast<char*>("");  // another client's sample
  const detail::IncomingRequest in = detail::request_from_msg(msg);
  EXPECT_TRUE(in.wire_error.empty()) << in.wire_error;
  EXPECT_EQ(in.data.options.path_planner, kDefaultPathPlanner);
  EXPECT_EQ(in.data.options.head, "");                // the planner resolves "" to the bundle's default head
  EXPECT_FALSE(in.data.options.search.has_value());  // ... and search
  msg.options.planner = nullptr;                      // a hand-made sample
  EXPECT_EQ(detail::request_from_msg(msg).data.options.path_planner, kDefaultPathPlanner);
}

TEST(ServiceCodec, AnUnknownPlannerOrSearchNameIsAWireErrorWithTheParseReason) {
  PlanRequestData q;
  q.model = "m";
  q.start_latent = LatentState(1, 2);
  q.goal_latent = LatentState(1, 2);
  stamo_msg_PlanRequest msg;
  detail::request_to_msg(q, 1, 1, msg);
  msg.options.planner = const_cast<char*>("dijkstra\n");
  EXPECT_EQ(detail::request_from_msg(msg).wire_error,
            "unknown path planner 'dijkstra\\x0a' (rrtconnect, roadmap, prm, bitstar, none)");
  msg.options.planner = const_cast<char*>("prm");
  msg.options.search = const_cast<char*>("mppi");
  EXPECT_EQ(detail::request_from_msg(msg).wire_error, "unknown search 'mppi' (none, cem)");
}

TEST(ServiceCodec, LatentWhoseValueCountDisagreesWithItsShapeIsFlagged) {
  PlanRequestData q;
  q.start_latent = LatentState(2, 4);
  q.goal_latent = LatentState(2, 4);
  stamo_msg_PlanRequest msg;
  detail::request_to_msg(q, 1, 1, msg);
  msg.start_latent.dim = 5;  // 8 values, shape 2x5
  const detail::IncomingRequest in = detail::request_from_msg(msg);
  EXPECT_NE(in.wire_error.find("start latent has 8 values but shape 2x5"), std::string::npos) << in.wire_error;
}

TEST(ServiceCodec, PngImageDataDecodesBackToTheSameRgbPixels) {
  cv::Mat rgb(5, 7, CV_8UC3);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 30, y * 40, 200);
  const ImageData d = ImageData::png(rgb);
  ASSERT_EQ(d.format, ImageData::Format::kEncoded);
  cv::Mat bgr = cv::imdecode(d.bytes, cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.cols, 7);
  EXPECT_EQ(bgr.at<cv::Vec3b>(2, 3), cv::Vec3b(200, 80, 90));  // BGR on disk order, RGB in memory
}

}  // namespace
}  // namespace stamo::service
