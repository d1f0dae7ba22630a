// PlanServer and PlanClient in one process over loopback DDS (domain 61).
#include "stamo/service/plan_server.h"

#include <gtest/gtest.h>

#include <future>
#include <limits>
#include <thread>

#include "codec.h"
#include "stamo/service/dds.h"
#include "stamo/service/plan_client.h"
#include "stamo/service/service_status.h"
#include "raw_peer.h"
#include "test_dds_env.h"
#include "test_timing.h"

namespace stamo::service {
namespace {

using namespace std::chrono_literals;
constexpr int kDomain = 61;

cv::Mat gradient(int shift, int size = 64) {
  cv::Mat m(size, size, CV_8UC3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b((x + shift) * 3, y * 4, (x * y) % 251);
  return m;
}

PlanRequestData image_request(const std::string& model = "test") {
  PlanRequestData q;
  q.model = model;
  q.start = ImageData::png(gradient(0));
  q.goal = ImageData::png(gradient(9));
  return q;
}

class PlanServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { testing::use_loopback_dds(); }

  void start(ServerOptions o = {}, std::vector<TestBackendOptions> models = {{}}) {
    BackendRegistry reg;
    for (auto& m : models) reg.add(make_test_backend(m));
    o.domain = kDomain;
    if (o.workers == 0) o.workers = 2;
    o.log_requests = false;
    server_ = std::make_unique<PlanServer>(std::move(reg), o);
    ClientOptions co;
    co.domain = kDomain;
    co.timeout = 5000ms;
    client_ = std::make_unique<PlanClient>(co);
    ASSERT_TRUE(client_->wait_for_service(5s));
  }
  void TearDown() override {
    client_.reset();
    if (server_) server_->stop();
  }
  std::unique_ptr<PlanServer> server_;
  std::unique_ptr<PlanClient> client_;
};

TEST_F(PlanServerTest, PlanOverDdsEqualsInProcessPlanBitForBit) {
  start();
  const PlanRequestData q = image_request();
  const PlanReplyData r = client_->plan(q);
  ASSERT_EQ(r.status, ReplyStatus::kOk) << r.message;
  PlanInput in;
  in.start_image = gradient(0);
  in.goal_image = gradient(9);
  const PlanResult local = make_test_backend()->plan(in);
  ASSERT_TRUE(local);
  ASSERT_EQ(r.result.actions.rows(), local.actions.rows());
  EXPECT_TRUE((r.result.actions.array() == local.actions.array()).all());
  ASSERT_EQ(r.result.waypoints.size(), local.waypoints.size());
  for (size_t i = 0; i < local.waypoints.size(); ++i) {
    EXPECT_TRUE((r.result.waypoints[i].matrix().array() == local.waypoints[i].matrix().array()).all());
  }
  EXPECT_EQ(r.result.confidence, local.confidence);
  EXPECT_EQ(r.guid, client_->guid());
  EXPECT_EQ(r.model_hash, make_test_backend()->description().hash);
  EXPECT_EQ(r.service_id, server_->service_id());
}

TEST_F(PlanServerTest, RawRgbAndLatentRequestsArePlanned) {
  start();
  PlanRequestData q;
  q.model = "test";
  q.start = ImageData::raw(gradient(0));
  q.goal = ImageData::raw(gradient(3));
  EXPECT_EQ(client_->plan(q).status, ReplyStatus::kOk);
  PlanRequestData l;
  l.model = "test";
  l.start_latent = LatentState(2, 8);
  l.goal_latent = LatentState(2, 8);
  l.goal_latent.matrix().setConstant(0.5f);
  l.return_waypoints = false;
  const PlanReplyData r = client_->plan(l);
  EXPECT_EQ(r.status, ReplyStatus::kOk) << r.message;
  EXPECT_TRUE(r.result.waypoints.empty());
}

TEST_F(PlanServerTest, MalformedRequestsGetInvalidRequestWithAMessageAndServingContinues) {
  ServerOptions o;
  o.limits.max_request_bytes = 200000;
  start(o);
  auto expect_invalid = [&](PlanRequestData q, const std::string& needle) {
    const PlanReplyData r = client_->plan(q);
    EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest) << needle;
    EXPECT_NE(r.message.find(needle), std::string::npos) << "message: " << r.message;
  };
  PlanRequestData q = image_request();
  q.start = ImageData::encoded({1, 2, 3, 4, 5});
  expect_invalid(q, "cannot decode 5 bytes");
  q = image_request();
  q.goal = ImageData::png(gradient(0, 32));
  expect_invalid(q, "goal image is 32x32 but model 'test' expects 64x64");
  expect_invalid(image_request("nope"), "unknown model 'nope'");
  q = image_request();
  q.start = ImageData::raw(gradient(0));
  q.start.bytes.pop_back();
  expect_invalid(q, "needs 12288 bytes, got 12287");
  PlanRequestData l;
  l.model = "test";
  l.start_latent = LatentState(2, 8);
  l.goal_latent = LatentState(2, 8);
  l.goal_latent.matrix()(0, 3) = std::numeric_limits<float>::quiet_NaN();
  expect_invalid(l, "goal latent contains NaN");
  l.goal_latent = LatentState(3, 8);
  expect_invalid(l, "goal latent is 3x8 but model 'test' expects 2x8");
  q = image_request();
  q.start = ImageData::encoded(std::vector<uint8_t>(300000, 7));
  expect_invalid(q, "over the limit of 200000");
  q = image_request();
  q.options.max_waypoints = 0;
  expect_invalid(q, "waypoints must satisfy");
  EXPECT_EQ(client_->plan(image_request()).status, ReplyStatus::kOk);
  EXPECT_EQ(server_->stats().invalid, 8u);
}

TEST_F(PlanServerTest, FullQueueAnswersBusyAndEveryRequestIsAnswered) {
  ServerOptions o;
  o.workers = 1;
  o.queue_capacity = 1;
  start(o, {{.name = "test", .delay_ms = 1500}});
  // The first request occupies the only worker (the planned counter moves when a worker takes it),
  // then four arrive while it plans: one fits the queue, the other three are BUSY.
  std::vector<std::future<PlanReplyData>> fs;
  fs.push_back(std::async(std::launch::async, [&] { return client_->plan(image_request()); }));
  for (int i = 0; i < 500 && server_->stats().planned == 0; ++i) std::this_thread::sleep_for(2ms);
  ASSERT_EQ(server_->stats().planned, 1u);
  for (int i = 0; i < 4; ++i) fs.push_back(std::async(std::launch::async, [&] { return client_->plan(image_request()); }));
  int ok = 0, busy = 0;
  for (auto& f : fs) {
    const PlanReplyData r = f.get();
    ok += r.status == ReplyStatus::kOk;
    busy += r.status == ReplyStatus::kBusy;
  }
  EXPECT_EQ(ok + busy, 5);
  EXPECT_GE(busy, 1);
  EXPECT_GE(ok, 2);  // one planning, one queued
}

TEST_F(PlanServerTest, PlanningPastTheDeadlineIsDeadlineExceeded) {
  start({}, {{.name = "test", .delay_ms = 80}});
  PlanRequestData q = image_request();
  q.options.deadline_ms = 20;
  const PlanReplyData r = client_->plan(q);
  EXPECT_EQ(r.status, ReplyStatus::kDeadlineExceeded) << r.message;
  EXPECT_EQ(r.result.actions.size(), 0);
  q.options.deadline_ms = 2000;
  EXPECT_EQ(client_->plan(q).status, ReplyStatus::kOk);
}

TEST_F(PlanServerTest, RepeatedHeaderIsPlannedOnceAndItsReplyResent) {
  start();
  testing::RawPeer peer(kDomain, 777);
  ASSERT_TRUE(peer.matched());
  const PlanRequestData req = image_request();
  peer.send(req, 777, 1);
  std::this_thread::sleep_for(200ms);
  peer.send(req, 777, 1);
  const std::vector<PlanReplyData> got = peer.take(2);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].seq, 1);
  EXPECT_EQ(got[0].guid, 777u);
  EXPECT_TRUE((got[0].result.actions.array() == got[1].result.actions.array()).all());
  const ServerStats st = server_->stats();
  EXPECT_EQ(st.received, 1u);
  EXPECT_EQ(st.duplicates, 1u);
  EXPECT_EQ(st.ok, 1u);
}

// Replicas (docs/service.md): in the shared default partition a service
// ignores a request for a model it does not serve (another replica may serve
// it); addressed to its own partition, the same request is answered.
TEST_F(PlanServerTest, DefaultPartitionRequestForAnotherModelIsIgnoredButAnsweredInOwnPartition) {
  ServerOptions o;
  o.service_id = "replica-x";
  start(o);
  testing::RawPeer peer(kDomain, 780);
  ASSERT_TRUE(peer.matched());
  peer.send(image_request("other-model"), 780, 1);
  EXPECT_TRUE(peer.take(1, 500ms).empty()) << "answered a request for a model it does not serve";
  EXPECT_EQ(server_->stats().not_served, 1u);
  EXPECT_EQ(server_->stats().received, 0u);
  // The same raw client, writing in the replica's request partition.
  dds::Qos pq;
  pq.partition(request_partition("replica-x"));
  dds::Entity pub = dds::make_publisher(peer.p, pq);
  dds::Qos q;
  q.reliable().keep_last(kHistoryDepth);
  dds::Entity w = dds::make_writer(pub, peer.rq, q);
  for (int i = 0; i < 500 && dds::matched_readers(w) == 0; ++i) std::this_thread::sleep_for(10ms);
  stamo_msg_PlanRequest msg;
  const PlanRequestData other = image_request("other-model");  // msg points into it: alive until written
  detail::request_to_msg(other, 780, 2, msg);
  ASSERT_GE(dds_write(w.get(), &msg), 0);
  const auto got = peer.take(1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(got[0].message.find("unknown model 'other-model'"), std::string::npos) << got[0].message;
  // And PlanClient finds the replica in the status and addresses it.
  const auto ids = client_->replicas();
  ASSERT_EQ(ids.size(), 1u);
  EXPECT_EQ(ids[0], "replica-x");
  EXPECT_EQ(client_->plan(image_request()).status, ReplyStatus::kOk);
  EXPECT_EQ(server_->stats().planned, 1u);
}

TEST(RequestPartitionTest, NamesTheServiceAndRefusesWildcardsAndControlCharacters) {
  EXPECT_EQ(request_partition("host/12/ab"), "stamo.request.host/12/ab");
  EXPECT_THROW(request_partition(""), std::invalid_argument);
  EXPECT_THROW(request_partition("a*"), std::invalid_argument);
  EXPECT_THROW(request_partition("a?b"), std::invalid_argument);
  EXPECT_THROW(request_partition("x\nz"), std::invalid_argument);
  EXPECT_THROW(request_partition(std::string(201, 'a')), std::invalid_argument);
  ServerOptions o;
  o.service_id = "bad*id";
  BackendRegistry reg;
  reg.add(make_test_backend());
  EXPECT_THROW(PlanServer(std::move(reg), o), std::invalid_argument);
}

TEST_F(PlanServerTest, AReusedHeaderWithOtherContentIsInvalidAndTheFirstReplyStaysCached) {
  start();
  testing::RawPeer peer(kDomain, 778);
  ASSERT_TRUE(peer.matched());
  const PlanRequestData a = image_request();
  PlanRequestData b = image_request();
  b.options.seed = 12345;  // the same header, other content
  peer.send(a, 778, 1);
  auto first = peer.take(1);
  ASSERT_EQ(first.size(), 1u);
  ASSERT_EQ(first[0].status, ReplyStatus::kOk) << first[0].message;
  peer.send(b, 778, 1);
  auto second = peer.take(1);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second[0].status, ReplyStatus::kInvalidRequest);
  EXPECT_NE(second[0].message.find("was already used for a request with other content"), std::string::npos)
      << second[0].message;
  peer.send(a, 778, 1);  // a genuine re-send still gets the first plan
  auto third = peer.take(1);
  ASSERT_EQ(third.size(), 1u);
  EXPECT_EQ(third[0].status, ReplyStatus::kOk);
  EXPECT_TRUE((third[0].result.actions.array() == first[0].result.actions.array()).all());
  const ServerStats st = server_->stats();
  EXPECT_EQ(st.received, 1u);
  EXPECT_EQ(st.ok, 1u);
  EXPECT_EQ(st.conflicts, 1u);
  EXPECT_EQ(st.duplicates, 1u);
}

TEST_F(PlanServerTest, ABackendExceptionIsInternalErrorAndLeavesNoHeaderInFlight) {
  start({}, {{.name = "test"}, {.name = "boom", .throw_message = "backend exploded"}});
  testing::RawPeer peer(kDomain, 779);
  ASSERT_TRUE(peer.matched());
  const PlanRequestData q = image_request("boom");
  peer.send(q, 779, 1);
  auto r = peer.take(1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, ReplyStatus::kInternalError);
  EXPECT_NE(r[0].message.find("backend exploded"), std::string::npos) << r[0].message;
  // The re-send is answered from the cache (a header stuck "in flight" would be ignored).
  peer.send(q, 779, 1);
  r = peer.take(1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, ReplyStatus::kInternalError);
  EXPECT_EQ(server_->stats().duplicates, 1u);
  EXPECT_EQ(client_->plan(image_request()).status, ReplyStatus::kOk);
}

TEST_F(PlanServerTest, ASlowBackendDoesNotBlockIntake) {
  ServerOptions o;
  o.workers = 1;
  start(o, {{.name = "test"}, {.name = "slow", .delay_ms = 1500}});
  auto slow = std::async(std::launch::async, [&] { return client_->plan(image_request("slow")); });
  std::this_thread::sleep_for(200ms);  // the only worker is planning the slow request
  // Requests refused by the receive thread, and a BUSY-free queueing, are answered meanwhile.
  for (int i = 0; i < 5; ++i) {
    const PlanReplyData r = client_->plan(image_request("nope"));
    EXPECT_EQ(r.status, ReplyStatus::kInvalidRequest);
    EXPECT_EQ(slow.wait_for(0ms), std::future_status::timeout) << "answered only after the slow plan, " << i;
  }
  EXPECT_EQ(slow.get().status, ReplyStatus::kOk);
}

TEST_F(PlanServerTest, ADeadlineIsAnsweredWithin20PercentWhateverTheBackendDoes) {
  ServerOptions o;
  o.workers = 2;
  start(o, {{.name = "test"}, {.name = "slow", .delay_ms = 3000}, {.name = "late", .delay_ms = 3000, .honour_deadline = false}});
  for (const std::string model : {"slow", "late"}) {
    PlanRequestData q = image_request(model);
    q.options.deadline_ms = 300;
    const PlanReplyData r = client_->plan(q);
    EXPECT_EQ(r.status, ReplyStatus::kDeadlineExceeded) << model << ": " << r.message;
    EXPECT_LE(r.service_ms, latest_reply_ms(300)) << model;  // the service's promise
    EXPECT_LE(r.round_trip_ms, latest_round_trip_ms(300)) << model;
    EXPECT_GE(r.round_trip_ms, 300.0) << model;
  }
  EXPECT_EQ(server_->stats().overruns, 1u);  // "late" ignored its deadline; the service answered for it
}

TEST_F(PlanServerTest, TheMaximumPlanningTimeAppliesWhenARequestSaysZeroAndCapsLongerDeadlines) {
  ServerOptions o;
  o.workers = 3;  // two stay busy with the overrunning plans (the cost of a backend that ignores deadlines)
  o.limits.max_plan_ms = 250;
  start(o, {{.name = "test"}, {.name = "late", .delay_ms = 3000, .honour_deadline = false}});
  for (double asked : {0.0, 60000.0}) {
    PlanRequestData q = image_request("late");
    q.options.deadline_ms = asked;
    const PlanReplyData r = client_->plan(q);
    EXPECT_EQ(r.status, ReplyStatus::kDeadlineExceeded) << r.message;
    EXPECT_LE(r.service_ms, latest_reply_ms(250)) << asked;
    EXPECT_LE(r.round_trip_ms, latest_round_trip_ms(250)) << asked;
    EXPECT_NE(r.message.find("250.0 ms"), std::string::npos) << r.message;
  }
  EXPECT_EQ(client_->plan(image_request()).status, ReplyStatus::kOk);
}

TEST_F(PlanServerTest, RepliesReachOnlyTheirRequester) {
  start();
  ClientOptions co;
  co.domain = kDomain;
  co.timeout = 5000ms;
  PlanClient other(co);
  ASSERT_TRUE(other.wait_for_service(5s));
  testing::RawPeer spy(kDomain, 0x5157);  // a third client that sends nothing
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(client_->plan(image_request()).status, ReplyStatus::kOk);
    ASSERT_EQ(other.plan(image_request()).status, ReplyStatus::kOk);
  }
  EXPECT_EQ(client_->foreign_replies(), 0u);
  EXPECT_EQ(other.foreign_replies(), 0u);
  EXPECT_TRUE(spy.take(1, 300ms).empty());
}

TEST_F(PlanServerTest, StatusDiscoveryListsTheServiceAndItsModelsUntilItStops) {
  ServerOptions o;
  o.limits.max_waypoints = 100;
  start(o, {{.name = "alpha"}, {.name = "beta", .dim = 16}});
  auto found = discover_services(kDomain, 800ms);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].limits.max_waypoints, 100);
  EXPECT_EQ(found[0].limits.max_plan_ms, ServiceLimits{}.max_plan_ms);
  EXPECT_EQ(found[0].limits.max_request_bytes, ServiceLimits{}.max_request_bytes);
  EXPECT_EQ(found[0].service_id, server_->service_id());
  ASSERT_EQ(found[0].models.size(), 2u);
  EXPECT_EQ(found[0].models[1].name, "beta");
  EXPECT_EQ(found[0].models[1].dim, 16);
  client_.reset();
  server_->stop();
  EXPECT_TRUE(discover_services(kDomain, 500ms).empty());
}

TEST_F(PlanServerTest, ClientTimesOutWithAMessageWhenNoServiceRuns) {
  testing::use_loopback_dds();
  ClientOptions co;
  co.domain = kDomain + 1;
  PlanClient c(co);
  const PlanReplyData r = c.plan(image_request(), 300ms);
  EXPECT_EQ(r.status, ReplyStatus::kTimeout);
  EXPECT_NE(r.message.find("no planning service matched"), std::string::npos) << r.message;
}

TEST(ServiceOptions, ServerAndClientOptionsValidateWithoutTouchingDds) {
  EXPECT_NO_THROW(ServerOptions{}.validate());
  ServerOptions s;
  s.domain = 231;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s = {};
  s.max_sample_bytes = 1;  // below max_request_bytes + 64 KiB
  EXPECT_THROW(s.validate(), std::invalid_argument);
  s = {};
  s.dedup_capacity = -1;
  EXPECT_THROW(s.validate(), std::invalid_argument);
  EXPECT_NO_THROW(ClientOptions{}.validate());
  ClientOptions c;
  c.first_resend = std::chrono::milliseconds(2000);  // above max_resend
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  c.timeout = std::chrono::milliseconds(0);
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_THROW({ const PlanClient client(c); }, std::invalid_argument);
}

}  // namespace
}  // namespace stamo::service
