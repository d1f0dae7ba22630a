#include "stamo/service/plan_client.h"

#include <atomic>
#include <condition_variable>
#include <map>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "codec.h"
#include "stamo/service/dds.h"

namespace stamo::service {
namespace {
using Clock = std::chrono::steady_clock;

uint64_t random_guid() {
  std::random_device rd;
  uint64_t g = 0;
  while (g == 0) {
    g = (static_cast<uint64_t>(rd()) << 32) ^ rd() ^
        static_cast<uint64_t>(Clock::now().time_since_epoch().count());
  }
  return g;
}

struct Pending {
  bool done = false;
  PlanReplyData reply;
};
}  // namespace

struct PlanClient::Impl {
  ClientOptions opt;
  uint64_t guid = 0;
  dds::Entity participant, req_topic, rep_topic, writer, subscriber, reader, readcond;
  std::unique_ptr<dds::WaitSet> waitset;

  std::mutex mu;
  std::condition_variable cv;
  std::map<int64_t, std::shared_ptr<Pending>> pending;
  std::atomic<int64_t> next_seq{0};
  std::atomic<uint64_t> resends{0}, unmatched{0}, foreign{0};
  std::atomic<bool> stop{false};
  std::thread receiver;

  bool matched() const { return dds::matched_readers(writer) > 0 && dds::matched_writers(reader) > 0; }

  void receive_loop() {
    constexpr int kMax = 32;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    while (!stop) {
      waitset->wait(std::chrono::milliseconds(200));
      if (stop) break;
      for (;;) {
        std::fill(std::begin(samples), std::end(samples), nullptr);
        const int n = dds_take(reader.get(), samples, infos, kMax, kMax);
        if (n <= 0) break;
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          const auto& m = *static_cast<const stamo_msg_PlanReply*>(samples[i]);
          if (m.header.guid != guid) {  // another client's reply: the routing failed
            ++foreign;
            continue;
          }
          std::shared_ptr<Pending> p;
          {
            std::lock_guard lk(mu);
            auto it = pending.find(m.header.seq);
            if (it != pending.end() && !it->second->done) p = it->second;
          }
          if (!p) {
            ++unmatched;
            continue;
          }
          PlanReplyData d = detail::reply_from_msg(m);
          {
            std::lock_guard lk(mu);
            p->reply = std::move(d);
            p->done = true;
          }
        }
        dds_return_loan(reader.get(), samples, n);
        cv.notify_all();
        if (n < kMax) break;
      }
    }
  }
};

PlanClient::PlanClient(ClientOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& c = *impl_;
  c.opt = options;
  c.guid = options.guid ? options.guid : random_guid();
  c.participant = dds::make_participant(options.domain);
  c.req_topic = dds::make_topic(c.participant, &stamo_msg_PlanRequest_desc, kRequestTopic);
  c.rep_topic = dds::make_topic(c.participant, &stamo_msg_PlanReply_desc, kReplyTopic);
  dds::Qos q;
  q.reliable().keep_last(kHistoryDepth).volatile_durability();
  c.writer = dds::make_writer(c.participant, c.req_topic, q);
  // Replies to this client are written only in its own partition (messages.h).
  dds::Qos sq;
  sq.partition(reply_partition(c.guid));
  c.subscriber = dds::make_subscriber(c.participant, sq);
  c.reader = dds::make_reader(c.subscriber, c.rep_topic, q);
  c.readcond = dds::Entity(dds_create_readcondition(c.reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
  c.waitset = std::make_unique<dds::WaitSet>(c.participant);
  c.waitset->attach(c.readcond, 1);
  c.receiver = std::thread([&c] {
    try {
      c.receive_loop();
    } catch (...) {
    }
  });
}

PlanClient::~PlanClient() {
  Impl& c = *impl_;
  c.stop = true;
  if (c.waitset) c.waitset->wake();
  if (c.receiver.joinable()) c.receiver.join();
  c.waitset.reset();
  c.readcond.reset();
  c.reader.reset();
  c.subscriber.reset();
  c.writer.reset();
  c.participant.reset();
}

bool PlanClient::wait_for_service(std::chrono::milliseconds timeout) const {
  const auto end = Clock::now() + timeout;
  for (;;) {
    if (impl_->matched()) return true;
    if (Clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

bool PlanClient::service_matched() const { return impl_->matched(); }

PlanReplyData PlanClient::plan(const PlanRequestData& request, std::optional<std::chrono::milliseconds> timeout) {
  Impl& c = *impl_;
  const bool imgs = request.start.format != ImageData::Format::kNone && request.goal.format != ImageData::Format::kNone;
  const bool lats = !request.start_latent.empty() && !request.goal_latent.empty();
  if (!imgs && !lats) throw std::invalid_argument("PlanClient::plan: give both images or both latents");
  const auto t0 = Clock::now();
  const auto end = t0 + timeout.value_or(c.opt.timeout);
  const int64_t seq = ++c.next_seq;
  auto p = std::make_shared<Pending>();
  {
    std::lock_guard lk(c.mu);
    c.pending.emplace(seq, p);
  }
  auto give_up = [&](const std::string& why) {
    std::lock_guard lk(c.mu);
    c.pending.erase(seq);
    PlanReplyData d;
    d.guid = c.guid;
    d.seq = seq;
    d.status = ReplyStatus::kTimeout;
    d.message = why;
    d.round_trip_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    return d;
  };
  // Wait for both ends to be matched, or the first request may go nowhere.
  while (!c.matched()) {
    if (Clock::now() >= end) {
      return give_up("no planning service matched on domain " +
                     (c.opt.domain < 0 ? std::string("(default)") : std::to_string(c.opt.domain)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  stamo_msg_PlanRequest msg;
  detail::request_to_msg(request, c.guid, seq, msg);
  dds_write(c.writer.get(), &msg);  // a failed write is retried by the re-send below
  // Large requests take a while to transfer: do not re-send before the
  // first copy can have arrived (~200 ns per byte, i.e. 3.4 s for 17 MB).
  const auto payload = std::chrono::milliseconds(static_cast<long>(detail::request_payload_bytes(msg) / 5000));
  auto interval = std::max(c.opt.first_resend, payload);
  auto next_send = Clock::now() + interval;
  std::unique_lock lk(c.mu);
  for (;;) {
    const auto wake = std::min(next_send, end);
    if (c.cv.wait_until(lk, wake, [&] { return p->done; })) break;
    if (Clock::now() >= end) {
      lk.unlock();
      return give_up("no reply within " +
                     std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(end - t0).count()) + " ms");
    }
    lk.unlock();
    if (c.matched()) {
      dds_write(c.writer.get(), &msg);
      ++c.resends;
    }
    interval = std::max(std::min(interval * 2, c.opt.max_resend), payload);
    next_send = Clock::now() + interval;
    lk.lock();
  }
  PlanReplyData d = std::move(p->reply);
  c.pending.erase(seq);
  lk.unlock();
  d.round_trip_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return d;
}

uint64_t PlanClient::guid() const { return impl_->guid; }
uint64_t PlanClient::resends() const { return impl_->resends; }
uint64_t PlanClient::unmatched_replies() const { return impl_->unmatched; }
uint64_t PlanClient::foreign_replies() const { return impl_->foreign; }

}  // namespace stamo::service
