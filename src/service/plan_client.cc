#include "stamo/service/plan_client.h"

#include <atomic>
#include <condition_variable>
#include <map>
#include <set>
#include <string>
#include <vector>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "codec.h"
#include "stamo/common/hash.h"
#include "stamo/service/dds.h"

namespace stamo::service {
namespace {
using namespace std::chrono_literals;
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

uint64_t mix(uint64_t h) {  // splitmix64 finaliser
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ull;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebull;
  return h ^ (h >> 31);
}

/// A replica as its ServiceStatus announces it, with this client's writer in
/// its request partition.
struct Replica {
  std::string id, partition;
  std::set<std::string> models;
  uint32_t workers = 1, in_flight = 0;
  std::atomic<double> max_plan_ms{5000};
  std::atomic<bool> alive{false};  ///< true once its writer exists and its status is alive
  dds::Entity publisher, writer;
  int outstanding = 0;  ///< this client's requests assigned to it (under rmu)
};

/// Replicas whose announced status is at most this many requests per worker
/// above the least loaded one are equally good; the request's hash picks.
constexpr double kLoadSlack = 2.0;
constexpr size_t kMaxReplicas = 4096;

struct Pending {
  bool done = false;
  PlanReplyData reply;
};
}  // namespace

struct PlanClient::Impl {
  ClientOptions opt;
  uint64_t guid = 0;
  dds::Entity participant, req_topic, rep_topic, writer, subscriber, reader, readcond;
  dds::Entity st_topic, st_reader, st_readcond;  // stamo/serviceStatus: the replicas and their load
  mutable std::mutex rmu;
  std::map<std::string, std::shared_ptr<Replica>> replicas;
  mutable std::atomic<int64_t> default_matched_since{0};
  std::atomic<int64_t> first_status_ns{0};  // steady ns of the first replica announced; 0: none yet  // steady ns; 0: not matched
  std::unique_ptr<dds::WaitSet> waitset;

  std::mutex mu;
  std::condition_variable cv;
  std::map<int64_t, std::shared_ptr<Pending>> pending;
  std::atomic<int64_t> next_seq{0};
  std::atomic<uint64_t> resends{0}, unmatched{0}, foreign{0}, failovers{0};
  std::atomic<bool> stop{false};
  std::thread receiver;

  /// Ready to send: the reply reader is matched, and a replica's request
  /// writer is, or (no replica announced, e.g. a service of another vendor)
  /// the default-partition writer has been matched for 300 ms (time for the
  /// transient-local status to arrive).
  bool matched() const {
    if (dds::matched_writers(reader) == 0) return false;
    {
      std::lock_guard lk(rmu);
      bool any = false;
      for (const auto& [id, r] : replicas) {
        if (!r->alive) continue;
        any = true;
        if (dds::matched_readers(r->writer) > 0) return true;
      }
      if (any) return false;
    }
    if (dds::matched_readers(writer) == 0) {
      default_matched_since = 0;
      return false;
    }
    const int64_t now = Clock::now().time_since_epoch().count();
    int64_t since = default_matched_since;
    if (since == 0) {
      default_matched_since = now;
      since = now;
    }
    return now - since >= std::chrono::duration_cast<Clock::duration>(std::chrono::milliseconds(300)).count();
  }

  void on_status() {
    constexpr int kMax = 16;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    for (;;) {
      std::fill(std::begin(samples), std::end(samples), nullptr);
      const int n = dds_take(st_reader.get(), samples, infos, kMax, kMax);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        const auto& m = *static_cast<const stamo_msg_ServiceStatus*>(samples[i]);
        const std::string id = m.service_id ? m.service_id : "";
        std::lock_guard lk(rmu);
        auto it = replicas.find(id);
        if (infos[i].instance_state != DDS_IST_ALIVE) {  // disposed (stopped) or lost (lease)
          if (it != replicas.end()) it->second->alive = false;
          continue;
        }
        if (!infos[i].valid_data || !m.request_partition || !*m.request_partition) continue;
        if (it == replicas.end()) {
          if (replicas.size() >= kMaxReplicas) continue;
          it = replicas.emplace(id, std::make_shared<Replica>()).first;
          it->second->id = id;
        }
        Replica& r = *it->second;
        try {
          if (!r.writer) {  // the partition is a function of the id: made once
            r.partition = m.request_partition;
            dds::Qos pq;
            pq.partition(r.partition);
            r.publisher = dds::make_publisher(participant, pq);
            dds::Qos q;
            q.reliable().keep_last(kHistoryDepth).volatile_durability();
            r.writer = dds::make_writer(r.publisher, req_topic, q);
          }
        } catch (const std::exception&) {
          continue;  // retried with the next status sample
        }
        r.models.clear();
        for (uint32_t k = 0; k < m.models._length; ++k) {
          if (m.models._buffer[k].name) r.models.insert(m.models._buffer[k].name);
        }
        r.workers = std::max<uint32_t>(1, m.workers);
        r.in_flight = m.in_flight;
        r.max_plan_ms = m.max_plan_ms > 0 ? m.max_plan_ms : 5000;
        r.alive = true;
        if (first_status_ns == 0) first_status_ns = Clock::now().time_since_epoch().count();
      }
      dds_return_loan(st_reader.get(), samples, n);
      if (n < kMax) return;
    }
  }

  /// The replica for a request: alive and matched, serving `model` (if none
  /// does, any, which then names the models it serves), not in `tried` if
  /// another is left, least loaded within kLoadSlack, then the highest hash of
  /// (guid, seq, id) so that requests spread. nullptr: no replica announced.
  std::shared_ptr<Replica> pick(const std::string& model, int64_t seq, const std::set<std::string>& tried,
                                bool allow_any = true) {
    std::lock_guard lk(rmu);
    std::vector<std::shared_ptr<Replica>> serving, any;
    for (const auto& [id, r] : replicas) {
      if (!r->alive || dds::matched_readers(r->writer) == 0) continue;
      any.push_back(r);
      if (r->models.count(model)) serving.push_back(r);
    }
    if (serving.empty() && !allow_any) return nullptr;
    auto& cand = serving.empty() ? any : serving;
    if (cand.empty()) return nullptr;
    std::vector<std::shared_ptr<Replica>> fresh;
    for (auto& r : cand) {
      if (!tried.count(r->id)) fresh.push_back(r);
    }
    if (!fresh.empty()) cand.swap(fresh);
    auto load = [](const Replica& r) { return (r.in_flight + r.outstanding) / static_cast<double>(r.workers); };
    double lo = load(*cand.front());
    for (auto& r : cand) lo = std::min(lo, load(*r));
    std::shared_ptr<Replica> best;
    uint64_t best_h = 0;
    for (auto& r : cand) {
      if (load(*r) > lo + kLoadSlack) continue;
      const uint64_t h = mix(guid ^ mix(static_cast<uint64_t>(seq)) ^ fnv1a64(r->id.data(), r->id.size(), kFnv1a64ShortBasis));
      if (!best || h > best_h) {
        best = r;
        best_h = h;
      }
    }
    ++best->outstanding;
    return best;
  }

  void release(const std::shared_ptr<Replica>& r) {
    if (!r) return;
    std::lock_guard lk(rmu);
    --r->outstanding;
  }

  void receive_loop() {
    constexpr int kMax = 32;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    while (!stop) {
      waitset->wait(std::chrono::milliseconds(200));
      if (stop) break;
      on_status();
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

void ClientOptions::validate() const {
  const auto ms = [](std::chrono::milliseconds d) { return std::to_string(d.count()) + " ms"; };
  if (domain < -1 || domain > 230) throw std::invalid_argument("PlanClient: domain must be -1 or in [0, 230], got " + std::to_string(domain));
  if (timeout.count() <= 0) throw std::invalid_argument("PlanClient: timeout must be > 0, got " + ms(timeout));
  if (first_resend.count() <= 0 || max_resend < first_resend)
    throw std::invalid_argument("PlanClient: re-send intervals must satisfy 0 < first_resend <= max_resend, got " +
                                ms(first_resend) + " and " + ms(max_resend));
  if (failover_margin.count() < 0)
    throw std::invalid_argument("PlanClient: failover_margin must be >= 0, got " + ms(failover_margin));
  security.validate();
}

PlanClient::PlanClient(ClientOptions options) : impl_(std::make_unique<Impl>()) {
  options.validate();
  Impl& c = *impl_;
  c.opt = options;
  c.guid = options.guid ? options.guid : random_guid();
  c.participant = dds::make_participant(options.domain, &options.security);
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
  // The replicas announce their request partition, models and load here.
  c.st_topic = dds::make_topic(c.participant, &stamo_msg_ServiceStatus_desc, kStatusTopic);
  dds::Qos stq;
  stq.reliable().keep_last(1).transient_local();
  c.st_reader = dds::make_reader(c.participant, c.st_topic, stq);
  c.st_readcond = dds::Entity(dds_create_readcondition(c.st_reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
  c.waitset = std::make_unique<dds::WaitSet>(c.participant);
  c.waitset->attach(c.readcond, 1);
  c.waitset->attach(c.st_readcond, 2);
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
  c.st_readcond.reset();
  c.st_reader.reset();
  c.replicas.clear();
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
  // Large requests take a while to transfer: do not re-send before the
  // first copy can have arrived (~200 ns per byte, i.e. 3.4 s for 17 MB).
  const auto payload = std::chrono::milliseconds(static_cast<long>(detail::request_payload_bytes(msg) / 5000));
  // The replica that plans it (nullptr: the default partition, no replica announced).
  std::set<std::string> tried;
  // Replicas announce themselves one by one: give the others up to 1 s after
  // the first before sending to one that does not serve the model.
  std::shared_ptr<Replica> target = c.pick(request.model, seq, tried, false);
  while (!target && c.first_status_ns != 0 && Clock::now() < end &&
         Clock::now().time_since_epoch().count() - c.first_status_ns < std::chrono::nanoseconds(1s).count()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    target = c.pick(request.model, seq, tried, false);
  }
  if (!target) target = c.pick(request.model, seq, tried);
  if (target) tried.insert(target->id);
  // A live replica answers within its budget (+5%, + the deadline watch's
  // grace): silence beyond that, or its status disposed or lost, means it
  // is gone, and the same header goes to another replica.
  auto failover_after = [&](const Replica& r) {
    const double cap = r.max_plan_ms;
    const double budget = request.options.deadline_ms > 0 ? std::min(request.options.deadline_ms, cap) : cap;
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(budget * 1.1)) +
           c.opt.failover_margin + payload;
  };
  auto sent_at = Clock::now();
  auto send = [&] {
    dds_write((target ? target->writer : c.writer).get(), &msg);  // a failed write is retried by the re-send
  };
  send();
  auto interval = std::max(c.opt.first_resend, payload);
  auto next_send = Clock::now() + interval;
  std::unique_lock lk(c.mu);
  for (;;) {
    const auto wake = std::min(next_send, end);
    if (c.cv.wait_until(lk, wake, [&] { return p->done; })) break;
    if (Clock::now() >= end) {
      lk.unlock();
      c.release(target);
      return give_up("no reply within " +
                     std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(end - t0).count()) + " ms");
    }
    lk.unlock();
    const auto now = Clock::now();
    if (!target || !target->alive || now - sent_at >= failover_after(*target)) {
      auto next = c.pick(request.model, seq, tried);
      if (next && next != target) {
        c.release(target);
        target = std::move(next);
        tried.insert(target->id);
        sent_at = now;
        ++c.failovers;
        interval = std::max(c.opt.first_resend, payload) / 2;  // doubled below: the first re-send interval again
      } else {
        c.release(next);
      }
    }
    if (target ? dds::matched_readers(target->writer) > 0 : c.matched()) {
      send();
      ++c.resends;
    }
    interval = std::max(std::min(interval * 2, c.opt.max_resend), payload);
    next_send = Clock::now() + interval;
    lk.lock();
  }
  PlanReplyData d = std::move(p->reply);
  c.pending.erase(seq);
  lk.unlock();
  c.release(target);
  d.round_trip_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return d;
}

uint64_t PlanClient::guid() const { return impl_->guid; }
uint64_t PlanClient::resends() const { return impl_->resends; }
uint64_t PlanClient::unmatched_replies() const { return impl_->unmatched; }
uint64_t PlanClient::foreign_replies() const { return impl_->foreign; }
uint64_t PlanClient::failovers() const { return impl_->failovers; }

std::vector<std::string> PlanClient::replicas() const {
  std::lock_guard lk(impl_->rmu);
  std::vector<std::string> ids;
  for (const auto& [id, r] : impl_->replicas) {
    if (r->alive) ids.push_back(id);
  }
  return ids;
}

}  // namespace stamo::service
