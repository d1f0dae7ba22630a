#include "request_limits.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "codec.h"

namespace stamo::service {
namespace {

using detail::check_request;

std::vector<uint8_t> png(int w, int h) {
  std::vector<uint8_t> buf;
  cv::imencode(".png", cv::Mat(h, w, CV_8UC3, cv::Scalar(1, 2, 3)), buf);
  return buf;
}

ModelDescription model64() {
  ModelDescription m;
  m.name = "test";
  m.width = m.height = 64;
  m.tokens = 2;
  m.dim = 8;
  return m;
}

/// A request and its wire sample (which points into the request's buffers).
struct Wire {
  PlanRequestData d;
  stamo_msg_PlanRequest m{};
  const stamo_msg_PlanRequest& msg() {
    detail::request_to_msg(d, 1, 1, m);
    return m;
  }
};

Wire images(std::vector<uint8_t> start = png(64, 64), std::vector<uint8_t> goal = png(64, 64)) {
  Wire w;
  w.d.model = "test";
  w.d.start = ImageData::encoded(std::move(start));
  w.d.goal = ImageData::encoded(std::move(goal));
  return w;
}

Wire latents(float start_value = 0.5f, float goal_value = -0.5f) {
  Wire w;
  w.d.model = "test";
  w.d.start_latent = LatentState(2, 8);
  w.d.start_latent.matrix().setConstant(start_value);
  w.d.goal_latent = LatentState(2, 8);
  w.d.goal_latent.matrix().setConstant(goal_value);
  return w;
}

bool has(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

TEST(RequestLimits, AWellFormedRequestPasses) {
  const ServiceLimits lim;
  const ModelDescription m = model64();
  Wire w = images();
  EXPECT_EQ(check_request(w.msg(), lim, &m), "");
  Wire l = latents();
  EXPECT_EQ(check_request(l.msg(), lim, &m), "");
  Wire r;
  r.d.model = "test";
  r.d.start = ImageData::raw(cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(9)));
  r.d.goal = r.d.start;
  EXPECT_EQ(check_request(r.msg(), lim, &m), "");
}

TEST(RequestLimits, APngBombIsRefusedFromItsHeaderNamingTheLimit) {
  // Only the header: the check never decodes (a 30000 x 30000 image would take gigabytes).
  std::vector<uint8_t> b = png(64, 64);
  for (int i = 0; i < 4; ++i) b[16 + i] = b[20 + i] = static_cast<uint8_t>(30000 >> (24 - 8 * i));
  // Fix IHDR's CRC so that only the size is wrong.
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 12; i < 29; ++i) {
    c ^= b[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  c ^= 0xFFFFFFFFu;
  for (int i = 0; i < 4; ++i) b[29 + i] = static_cast<uint8_t>(c >> (24 - 8 * i));
  Wire w = images(b);
  const std::string e = check_request(w.msg(), ServiceLimits{});
  EXPECT_TRUE(has(e, "start image is 30000x30000 (PNG header), larger than the limit of 4096 (max_image_side)")) << e;
}

TEST(RequestLimits, TruncatedAndNonPngJpegImagesAreRefused) {
  const ServiceLimits lim;
  std::vector<uint8_t> t = png(64, 64);
  t.resize(20);
  Wire w = images(png(64, 64), t);
  std::string e = check_request(w.msg(), lim);
  EXPECT_TRUE(has(e, "goal image: cannot decode 20 bytes as PNG or JPEG: PNG truncated")) << e;
  std::vector<uint8_t> bmp;
  cv::imencode(".bmp", cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(0)), bmp);
  Wire b = images(bmp);
  e = check_request(b.msg(), lim);
  EXPECT_TRUE(has(e, "start image: cannot decode")) << e;
  EXPECT_TRUE(has(e, "not PNG or JPEG (first bytes 42 4d")) << e;
  Wire empty = images(std::vector<uint8_t>{});
  EXPECT_TRUE(has(check_request(empty.msg(), lim), "start image: no bytes"));
}

TEST(RequestLimits, ImagesOfAnotherSizeThanTheModelsAreRefusedBeforeDecoding) {
  const ModelDescription m = model64();
  Wire w = images(png(64, 64), png(32, 48));
  EXPECT_EQ(check_request(w.msg(), ServiceLimits{}, &m), "goal image is 32x48 but model 'test' expects 64x64");
  EXPECT_EQ(check_request(w.msg(), ServiceLimits{}), "");  // no model: the size is within the limit
}

TEST(RequestLimits, RawImagesMustHaveTheirByteCountAndASideWithinTheLimit) {
  ServiceLimits lim;
  lim.max_image_side = 100;
  Wire r;
  r.d.model = "test";
  r.d.start = ImageData::raw(cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(9)));
  r.d.goal = r.d.start;
  r.d.goal.bytes.pop_back();
  EXPECT_TRUE(has(check_request(r.msg(), lim), "goal image: raw RGB8 64x64 needs 12288 bytes, got 12287"));
  r.d.goal = r.d.start;
  r.d.goal.width = 1000000;  // width x height x 3 would overflow 32 bits
  r.d.goal.height = 1000000;
  EXPECT_TRUE(has(check_request(r.msg(), lim), "raw size 1000000x1000000 is not within 1..100 (max_image_side)"));
}

TEST(RequestLimits, TooManyWaypointsAreRefusedNamingTheLimit) {
  Wire w = images();
  w.d.options.max_waypoints = 100000;
  EXPECT_EQ(check_request(w.msg(), ServiceLimits{}),
            "options: max_waypoints 100000 is over the limit of 256 (max_waypoints)");
  w.d.options.max_waypoints = 256;
  EXPECT_EQ(check_request(w.msg(), ServiceLimits{}), "");
  w.d.options.min_waypoints = 300;
  EXPECT_TRUE(has(check_request(w.msg(), ServiceLimits{}), "waypoints must satisfy 1 <= min (300) <= max (256)"));
}

TEST(RequestLimits, AHugeModelNameIsRefusedWithAShortEscapedMessage) {
  Wire w = images();
  w.d.model = std::string(1 << 20, 'a');
  w.d.model[3] = '\n';
  w.d.model[4] = '\x1b';
  const std::string e = check_request(w.msg(), ServiceLimits{});
  EXPECT_TRUE(has(e, "model name is 1048576 bytes, over the limit of 256 (max_string_bytes)")) << e;
  EXPECT_TRUE(has(e, "aaa\\x0a\\x1baaa")) << e;
  EXPECT_LT(e.size(), 200u);
  for (char c : e) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << static_cast<int>(c);
  Wire h = images();
  h.d.options.head = std::string(300, 'x');
  EXPECT_TRUE(has(check_request(h.msg(), ServiceLimits{}), "options.head is 300 bytes, over the limit of 256"));
  // The client sends only names it parsed; another sender's strings (a hand-made sample) are bounded.
  std::string search(300, 'x'), planner(257, 'p');
  Wire s = images();
  stamo_msg_PlanRequest sm = s.msg();
  sm.options.search = search.data();
  EXPECT_TRUE(has(check_request(sm, ServiceLimits{}), "options.search is 300 bytes, over the limit of 256"));
  Wire p = images();
  stamo_msg_PlanRequest pm = p.msg();
  pm.options.planner = planner.data();
  EXPECT_TRUE(has(check_request(pm, ServiceLimits{}), "options.planner is 257 bytes"));
  Wire none = images();
  none.d.model = "";
  EXPECT_EQ(check_request(none.msg(), ServiceLimits{}), "model name is empty");
}

TEST(RequestLimits, NanAndFarLatentsAreRefused) {
  const ModelDescription m = model64();
  Wire w = latents();
  w.d.goal_latent.matrix()(1, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(has(check_request(w.msg(), ServiceLimits{}, &m), "goal latent contains NaN or Inf"));
  Wire inf = latents(std::numeric_limits<float>::infinity());
  EXPECT_TRUE(has(check_request(inf.msg(), ServiceLimits{}, &m), "start latent contains NaN or Inf"));
  Wire far = latents(0.0f, 1e6f);
  EXPECT_TRUE(has(check_request(far.msg(), ServiceLimits{}, &m),
                  "goal latent value 1e+06 (entry 0) is outside +-100 (max_latent_abs)"))
      << check_request(far.msg(), ServiceLimits{}, &m);
  Wire near = latents(-100.0f, 100.0f);
  EXPECT_EQ(check_request(near.msg(), ServiceLimits{}, &m), "");
  Wire shape;
  shape.d.model = "test";
  shape.d.start_latent = LatentState(3, 8);
  shape.d.goal_latent = LatentState(3, 8);
  EXPECT_EQ(check_request(shape.msg(), ServiceLimits{}, &m), "start latent is 3x8 but model 'test' expects 2x8");
  Wire keep = latents();
  stamo_msg_PlanRequest bad = keep.msg();
  bad.goal_latent.dim = 5;  // 16 values, shape 2x5
  EXPECT_TRUE(has(check_request(bad, ServiceLimits{}), "goal latent has 16 values but shape 2x5"));
}

TEST(RequestLimits, PayloadBytesDeadlineAndKindsAreChecked) {
  ServiceLimits lim;
  lim.max_request_bytes = 4096;
  Wire big = images(std::vector<uint8_t>(5000, 1));
  EXPECT_TRUE(has(check_request(big.msg(), lim), "over the limit of 4096 (max_request_bytes)"));
  Wire d = images();
  d.d.options.deadline_ms = std::nan("");
  EXPECT_TRUE(has(check_request(d.msg(), ServiceLimits{}), "deadline_ms must be finite"));
  d.d.options.deadline_ms = -1;
  EXPECT_TRUE(has(check_request(d.msg(), ServiceLimits{}), "deadline_ms must be finite and >= 0"));
  Wire both = images();
  both.d.start_latent = LatentState(2, 8);
  EXPECT_TRUE(has(check_request(both.msg(), ServiceLimits{}), "both images and latents"));
  Wire neither;
  neither.d.model = "test";
  EXPECT_TRUE(has(check_request(neither.msg(), ServiceLimits{}), "neither images nor latents"));
  Wire half = images();
  half.d.goal = ImageData{};
  EXPECT_EQ(check_request(half.msg(), ServiceLimits{}), "goal image is missing");
  Wire keep = images();
  stamo_msg_PlanRequest m = keep.msg();
  m.start.format = static_cast<stamo_msg_ImageFormat>(7);
  EXPECT_TRUE(has(check_request(m, ServiceLimits{}), "start image has unknown format 7"));
  // Null strings (a hand-made sample) count as empty, never crash.
  m = keep.msg();
  m.options.head = m.options.planner = m.options.search = nullptr;
  EXPECT_EQ(check_request(m, ServiceLimits{}), "");
  m.model = nullptr;
  EXPECT_EQ(check_request(m, ServiceLimits{}), "model name is empty");
}

TEST(RequestLimits, LimitsOutsideTheirRangeAreRefused) {
  ServiceLimits l;
  EXPECT_NO_THROW(l.validate());
  l.max_waypoints = 0;
  EXPECT_THROW(l.validate(), std::invalid_argument);
  l = {};
  l.max_plan_ms = 0;
  EXPECT_THROW(l.validate(), std::invalid_argument);
  l = {};
  l.max_latent_abs = std::nan("");
  EXPECT_THROW(l.validate(), std::invalid_argument);
  l = {};
  l.max_request_bytes = size_t{1} << 30;
  EXPECT_THROW(l.validate(), std::invalid_argument);
}

TEST(RequestDigest, EqualForTheSameContentAndDifferentForAnyChange) {
  Wire a = images(), b = images();
  const uint64_t da = detail::request_digest(a.msg());
  EXPECT_EQ(da, detail::request_digest(b.msg()));
  b.d.options.seed = 2;
  EXPECT_NE(da, detail::request_digest(b.msg()));
  Wire c = images();
  c.d.goal.bytes.back() ^= 1;
  EXPECT_NE(da, detail::request_digest(c.msg()));
  Wire e = images();
  e.d.model = "tesu";
  EXPECT_NE(da, detail::request_digest(e.msg()));
  Wire f = images();
  f.d.options.deadline_ms = 1;
  EXPECT_NE(da, detail::request_digest(f.msg()));
  // The header is not content: a re-send with another seq has the same digest.
  stamo_msg_PlanRequest m = a.msg();
  m.header.seq = 99;
  EXPECT_EQ(detail::request_digest(m), da);
}

TEST(Printable, EscapesControlAndNonAsciiBytesAndTruncates) {
  EXPECT_EQ(printable("plain text"), "plain text");
  EXPECT_EQ(printable(std::string("a\nb\x7f\xc3\xa9", 6)), "a\\x0ab\\x7f\\xc3\\xa9");
  EXPECT_EQ(printable(std::string(100, 'z'), 4), "zzzz...(100 bytes)");
  EXPECT_EQ(printable(""), "");
}

TEST(ReplyPartition, NamesAGuidAndParsesBack) {
  EXPECT_EQ(reply_partition(0x2a7), "stamo.reply.00000000000002a7");
  EXPECT_EQ(guid_of_reply_partition(reply_partition(0xfedcba9876543210ull)), 0xfedcba9876543210ull);
  EXPECT_EQ(guid_of_reply_partition("stamo.reply.*"), 0u);
  EXPECT_EQ(guid_of_reply_partition("stamo.reply.00000000000002A7"), 0u);  // lowercase only
  EXPECT_EQ(guid_of_reply_partition("stamo.reply.0000000000000000"), 0u);
  EXPECT_EQ(guid_of_reply_partition(""), 0u);
}

}  // namespace
}  // namespace stamo::service
