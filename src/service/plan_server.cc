#include "stamo/service/plan_server.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <queue>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include "codec.h"
#include "reply_router.h"
#include "request_limits.h"
#include "stamo/service/dds.h"

namespace stamo::service {
namespace {

using Clock = std::chrono::steady_clock;
using detail::IncomingRequest;
using detail::WireReply;
using Key = std::pair<uint64_t, int64_t>;

/// Longest reply message (after escaping); longer ones are cut.
constexpr size_t kMaxMessageBytes = 1024;
/// The status (with the load) is republished on change at most this often (5 Hz).
constexpr std::chrono::milliseconds kStatusPeriod{200};
/// Wire bounds of PlanReply's sequences (idl/plan.idl).
constexpr size_t kMaxWireActions = 4194304, kMaxWireWaypointValues = 16777216;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string default_service_id() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "unknown");
  std::random_device rd;
  char buf[400];
  std::snprintf(buf, sizeof buf, "%s/%d/%04x", host, static_cast<int>(getpid()), rd() & 0xffff);
  return buf;
}

std::string hostname() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) return "unknown";
  return host;
}

/// One distinct request from arrival to its (single) reply.
struct Flight {
  uint64_t guid = 0;
  int64_t seq = 0;
  uint64_t digest = 0;
  Clock::time_point arrived;
  double budget_ms = 0;         ///< effective deadline, from arrival
  Clock::time_point deadline;   ///< arrived + budget_ms
  std::string model;            ///< printable, for the log line
  std::shared_ptr<const PlanBackend> backend;
  std::atomic<bool> answered{false};  ///< the first finish() wins
};

struct Job {
  std::shared_ptr<Flight> flight;
  IncomingRequest req;
};

/// What the writer thread does next.
struct OutEvent {
  enum Kind { kReply, kReaderSeen, kReaderGone } kind = kReply;
  std::shared_ptr<const WireReply> reply;
  detail::ReplyRouter::EndpointKey key{};
  uint64_t guid = 0;
};

struct CacheEntry {
  uint64_t digest = 0;
  std::shared_ptr<const WireReply> reply;
  size_t bytes = 0;
};

size_t reply_bytes(const WireReply& r) {
  return sizeof(WireReply) + r.message.size() + r.model_hash.size() + r.service_id.size() +
         sizeof(double) * r.actions.size() + sizeof(float) * r.waypoints.size();
}

std::string size_str(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

/// Decodes one wire image (its header already checked) into RGB CV_8UC3; returns an error message or "".
std::string decode_image(const ImageData& img, const char* which, cv::Mat& out) {
  const std::string w = which;
  if (img.format == ImageData::Format::kEncoded) {
    cv::Mat bgr;
    try {
      bgr = cv::imdecode(cv::Mat(1, static_cast<int>(img.bytes.size()), CV_8UC1, const_cast<uint8_t*>(img.bytes.data())),
                         cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      bgr.release();
    }
    if (bgr.empty()) return w + " image: cannot decode " + std::to_string(img.bytes.size()) + " bytes as PNG or JPEG";
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
    return "";
  }
  if (img.format == ImageData::Format::kRawRgb8) {
    out = cv::Mat(img.height, img.width, CV_8UC3);
    std::copy(img.bytes.begin(), img.bytes.end(), out.data);
    return "";
  }
  return w + " image is missing";
}

/// Builds the planner input from a request whose shape check_request() passed;
/// returns an error message or "".
std::string make_input(const PlanRequestData& d, const ModelDescription& model, PlanInput& in) {
  in.options = d.options;
  if (d.start.format != ImageData::Format::kNone) {
    for (auto [img, which, mat] : {std::tuple{&d.start, "start", &in.start_image}, std::tuple{&d.goal, "goal", &in.goal_image}}) {
      std::string err = decode_image(*img, which, *mat);
      if (!err.empty()) return err;
      if (mat->cols != model.width || mat->rows != model.height) {  // the header said otherwise
        return std::string(which) + " image decodes to " + size_str(mat->cols, mat->rows) + " but model '" +
               printable(model.name) + "' expects " + size_str(model.width, model.height);
      }
    }
    return "";
  }
  in.start_latent = d.start_latent;
  in.goal_latent = d.goal_latent;
  return "";
}

ReplyStatus reply_status(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk: return ReplyStatus::kOk;
    case PlanStatus::kInvalidInput: return ReplyStatus::kInvalidRequest;
    case PlanStatus::kNoPath: return ReplyStatus::kNoPath;
    case PlanStatus::kDeadlineExceeded: return ReplyStatus::kDeadlineExceeded;
  }
  return ReplyStatus::kInternalError;
}

}  // namespace

struct PlanServer::Impl {
  BackendRegistry registry;
  ServerOptions opt;
  std::string id;

  dds::Entity domain;  // only if this server created the domain (then MaxSampleSize applies)
  dds::Entity participant, req_topic, rep_topic, status_topic, reader, status_writer, readcond;
  // Requests addressed to this replica are read in its own partition (reader);
  // shared_reader reads the default partition (clients that do not pick a replica).
  dds::Entity req_subscriber, shared_reader, shared_readcond;
  std::string req_partition;
  struct Load {
    uint32_t queue_depth = 0, in_flight = 0;
    uint64_t received = 0, planned = 0;
    bool operator==(const Load&) const = default;
  };
  Load published;                       // the writer thread's
  Clock::time_point published_at{};
  dds::Entity sub_reader, sub_readcond;  // built-in DCPSSubscription: clients' reply readers
  std::unique_ptr<dds::WaitSet> waitset;
  std::unique_ptr<detail::ReplyRouter> router;  // the writer thread's (and stop()'s after it ended)
  std::atomic<uint32_t> clients{0};

  // Queue of accepted jobs.
  std::mutex qmu;
  std::condition_variable qcv;
  std::deque<Job> queue;
  bool accepting = true;  // false once draining starts (under qmu)
  bool workers_stop = false;

  // Duplicate detection: in flight, and recently answered (FIFO eviction by count and bytes).
  std::mutex dmu;
  std::map<Key, std::shared_ptr<Flight>> in_flight;
  std::map<Key, CacheEntry> done;
  std::deque<Key> done_order;
  size_t done_bytes = 0;

  // The writer thread's input: replies and discovery events, and the deadline watch.
  std::mutex omu;
  std::condition_variable ocv;
  std::deque<OutEvent> out;
  using Watch = std::pair<Clock::time_point, std::shared_ptr<Flight>>;
  struct Later {
    bool operator()(const Watch& a, const Watch& b) const { return a.first > b.first; }
  };
  std::priority_queue<Watch, std::vector<Watch>, Later> watch;
  bool out_stop = false;

  mutable std::mutex smu;
  ServerStats stats;

  std::atomic<bool> recv_stop{false};
  std::thread receiver, writer_thread;
  std::vector<std::thread> workers;
  std::once_flag stopped;

  void count(uint64_t ServerStats::*field) {
    std::lock_guard lk(smu);
    ++(stats.*field);
  }

  // ---- writer thread ----------------------------------------------------

  /// Hands an event to the writer thread without blocking. A reply beyond
  /// reply_queue_capacity is not written now (it is cached; the client's
  /// re-send fetches it).
  void post(OutEvent e) {
    {
      std::lock_guard lk(omu);
      if (static_cast<int>(out.size()) >= opt.reply_queue_capacity) {
        if (e.kind == OutEvent::kReply) {
          std::lock_guard sl(smu);
          ++stats.unsent;
        }
        return;
      }
      out.push_back(std::move(e));
    }
    ocv.notify_one();
  }
  void post_reply(std::shared_ptr<const WireReply> r) { post(OutEvent{OutEvent::kReply, std::move(r), {}, 0}); }

  void watch_deadline(const std::shared_ptr<Flight>& f) {
    // Fire a little after the deadline, so that a backend that honours it answers itself.
    const double grace_ms = std::min(50.0, 0.05 * f->budget_ms) + 1.0;
    const auto at = f->deadline + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(grace_ms));
    {
      std::lock_guard lk(omu);
      watch.emplace(at, f);
    }
    ocv.notify_one();
  }

  void write_now(const WireReply& r) {
    stamo_msg_PlanReply msg;
    r.to_msg(msg);
    const dds_return_t rc = router->write(msg);
    clients = static_cast<uint32_t>(router->size());
    if (rc < 0) {
      count(&ServerStats::unsent);
      spdlog::warn("reply guid={:016x} seq={} not written: {} (the client's re-send will fetch it)", r.guid, r.seq,
                   dds_strretcode(rc));
    }
  }

  void writer_loop() {
    for (;;) {
      std::deque<OutEvent> batch;
      std::vector<std::shared_ptr<Flight>> expired;
      bool stop = false;
      {
        std::unique_lock lk(omu);
        for (;;) {
          const auto now = Clock::now();
          while (!watch.empty() && (watch.top().second->answered || watch.top().first <= now)) {
            if (!watch.top().second->answered) expired.push_back(watch.top().second);
            watch.pop();
          }
          if (!out.empty() || !expired.empty()) break;
          if (out_stop) {
            stop = true;
            break;
          }
          // Wake at least every status period to republish a changed load.
          const auto tick = now + kStatusPeriod;
          ocv.wait_until(lk, watch.empty() ? tick : std::min(tick, watch.top().first));
          if (Clock::now() >= tick) break;
        }
        batch.swap(out);
      }
      for (auto& f : expired) {
        try {
          auto r = error_reply(f->guid, f->seq, ReplyStatus::kDeadlineExceeded,
                               fmt::format("no result within the deadline of {:.1f} ms (the backend overran it; its "
                                           "result will be discarded)",
                                           f->budget_ms),
                               f->backend.get());
          if (finish(f, r)) count(&ServerStats::overruns);
        } catch (const std::exception& e) {
          spdlog::error("deadline reply failed: {}", e.what());
        }
      }
      for (auto& e : batch) {
        try {
          switch (e.kind) {
            case OutEvent::kReply: write_now(*e.reply); break;
            case OutEvent::kReaderSeen: router->reader_seen(e.key, e.guid); break;
            case OutEvent::kReaderGone: router->reader_gone(e.key); break;
          }
          clients = static_cast<uint32_t>(router->size());
        } catch (const std::exception& e2) {
          if (e.kind == OutEvent::kReply) count(&ServerStats::unsent);
          spdlog::error("writer thread: {}", e2.what());
        }
      }
      maybe_publish_load();
      if (stop) return;
    }
  }

  Load load() {
    Load l;
    {
      std::lock_guard lk(qmu);
      l.queue_depth = static_cast<uint32_t>(queue.size());
    }
    {
      std::lock_guard lk(dmu);
      l.in_flight = static_cast<uint32_t>(in_flight.size());
    }
    {
      std::lock_guard lk(smu);
      l.received = stats.received;
      l.planned = stats.planned;
    }
    return l;
  }

  /// Writer thread: republishes the status when the load changed, at most
  /// once per kStatusPeriod.
  void maybe_publish_load() {
    const auto now = Clock::now();
    if (now - published_at < kStatusPeriod) return;
    const Load l = load();
    if (l == published) return;
    try {
      publish_status(l);
    } catch (const std::exception& e) {
      spdlog::warn("status not published: {}", e.what());
    }
    published = l;
    published_at = now;
  }

  // ---- replies ------------------------------------------------------------

  std::shared_ptr<WireReply> error_reply(uint64_t guid, int64_t seq, ReplyStatus st, std::string msg,
                                         const PlanBackend* backend) {
    auto r = std::make_shared<WireReply>();
    r->guid = guid;
    r->seq = seq;
    r->status = st;
    r->message = std::move(msg);
    if (backend) r->model_hash = backend->description().hash;
    return r;
  }

  void log_reply(const WireReply& r, const std::string& model) {
    if (!opt.log_requests) return;
    const auto& t = r.timings;
    auto line = fmt::format(
        "request guid={:016x} seq={} model={} status={} queue={:.2f}ms decode={:.2f}ms encode={:.2f}ms "
        "path={:.2f}ms head={:.2f}ms refine={:.2f}ms plan={:.2f}ms total={:.2f}ms",
        r.guid, r.seq, model.empty() ? "-" : model, to_string(r.status), t.queue_ms, t.decode_ms, t.encode_ms,
        t.path_ms, t.head_ms, t.refine_ms, t.plan_ms, t.service_ms);
    if (!r.message.empty()) line += " message=\"" + r.message + "\"";  // printable() already
    if (r.status == ReplyStatus::kOk) spdlog::info("{}", line);
    else spdlog::warn("{}", line);
  }

  /// The one reply of flight `f`: records it (the re-send cache), counts,
  /// logs and hands it to the writer thread. False (and nothing done) if `f`
  /// was answered already (by the deadline watch or a worker).
  bool finish(const std::shared_ptr<Flight>& f, std::shared_ptr<WireReply> r) {
    if (f->answered.exchange(true)) return false;
    r->service_id = id;
    r->timings.service_ms = ms_between(f->arrived, Clock::now());
    r->message = printable(r->message, kMaxMessageBytes);
    const Key k{f->guid, f->seq};
    {
      std::lock_guard lk(dmu);
      in_flight.erase(k);
      CacheEntry e{f->digest, r, reply_bytes(*r)};
      if (done.emplace(k, e).second) {
        done_order.push_back(k);
        done_bytes += e.bytes;
      }
      while (!done_order.empty() &&
             (static_cast<int>(done_order.size()) > opt.dedup_capacity || done_bytes > opt.dedup_bytes)) {
        auto it = done.find(done_order.front());
        if (it != done.end()) {
          done_bytes -= it->second.bytes;
          done.erase(it);
        }
        done_order.pop_front();
      }
    }
    {
      std::lock_guard lk(smu);
      switch (r->status) {
        case ReplyStatus::kOk: ++stats.ok; break;
        case ReplyStatus::kBusy: ++stats.busy; break;
        case ReplyStatus::kInvalidRequest: ++stats.invalid; break;
        case ReplyStatus::kDeadlineExceeded: ++stats.deadline; break;
        case ReplyStatus::kNoPath: ++stats.no_path; break;
        default: ++stats.internal; break;
      }
    }
    log_reply(*r, f->model);
    post_reply(std::move(r));
    return true;
  }

  /// If `f` is still in flight (an exception escaped before its reply), answer it INTERNAL_ERROR.
  void finish_internal(const std::shared_ptr<Flight>& f, const char* what) noexcept {
    try {
      finish(f, error_reply(f->guid, f->seq, ReplyStatus::kInternalError, what, f->backend.get()));
    } catch (...) {
      // Out of memory: at least do not leave the header stuck "in flight".
      try {
        std::lock_guard lk(dmu);
        in_flight.erase(Key{f->guid, f->seq});
      } catch (...) {
      }
    }
  }

  // ---- receive thread -------------------------------------------------------

  /// One request sample: duplicate/conflict detection, the limits, then a job.
  void on_sample(const stamo_msg_PlanRequest& m, bool shared) {
    const auto arrived = Clock::now();
    if (shared) {
      // The default partition is shared by every replica: answer only what
      // this one can plan (another replica may serve the model).
      const char* model_c = m.model ? m.model : "";
      if (std::strlen(model_c) > opt.limits.max_string_bytes || !registry.find(model_c)) {
        count(&ServerStats::not_served);
        return;
      }
    }
    const Key k{m.header.guid, m.header.seq};
    const uint64_t digest = detail::request_digest(m);
    std::shared_ptr<const WireReply> again;
    bool conflict = false;
    auto f = std::make_shared<Flight>();
    {
      std::lock_guard lk(dmu);
      if (auto it = done.find(k); it != done.end()) {
        if (it->second.digest == digest) again = it->second.reply;
        else conflict = true;
      } else if (auto fl = in_flight.find(k); fl != in_flight.end()) {
        if (fl->second->digest != digest) {
          conflict = true;
        } else {
          std::lock_guard sl(smu);
          ++stats.duplicates;
          return;
        }
      } else {
        f->guid = k.first;
        f->seq = k.second;
        f->digest = digest;
        f->arrived = arrived;
        in_flight.emplace(k, f);
      }
    }
    if (again) {
      count(&ServerStats::duplicates);
      spdlog::debug("request guid={:016x} seq={} repeated: reply re-sent", k.first, k.second);
      post_reply(std::move(again));
      return;
    }
    if (conflict) {
      count(&ServerStats::conflicts);
      auto r = error_reply(k.first, k.second, ReplyStatus::kInvalidRequest,
                           fmt::format("header guid={:016x} seq={} was already used for a request with other "
                                       "content; use a new seq for a new request",
                                       k.first, k.second),
                           nullptr);
      r->service_id = id;
      if (opt.log_requests) spdlog::warn("request guid={:016x} seq={} status=invalid_request message=\"{}\"", k.first,
                                         k.second, r->message);
      post_reply(std::move(r));  // not cached: the first request keeps its reply
      return;
    }
    count(&ServerStats::received);
    try {
      accept(m, f);
    } catch (const std::exception& e) {
      spdlog::error("request guid={:016x} seq={}: handling failed: {}", k.first, k.second, e.what());
      finish_internal(f, "request handling failed");
    } catch (...) {
      finish_internal(f, "request handling failed");
    }
  }

  void accept(const stamo_msg_PlanRequest& m, const std::shared_ptr<Flight>& f) {
    const ServiceLimits& lim = opt.limits;
    const char* model_c = m.model ? m.model : "";
    const size_t model_len = std::strlen(model_c);
    f->model = printable(std::string_view(model_c, model_len), 64);
    auto backend = model_len <= lim.max_string_bytes ? registry.find(model_c) : nullptr;
    f->backend = backend;
    std::string err = detail::check_request(m, lim, backend ? &backend->description() : nullptr);
    if (err.empty() && !backend) {
      std::string names;
      for (const auto& n : registry.names()) names += (names.empty() ? "" : ", ") + printable(n);
      err = "unknown model '" + f->model + "' (served: " + names + ")";
    }
    if (!err.empty()) {
      finish(f, error_reply(f->guid, f->seq, ReplyStatus::kInvalidRequest, std::move(err), backend.get()));
      return;
    }
    const double asked = m.options.deadline_ms;
    f->budget_ms = asked > 0 ? std::min(asked, lim.max_plan_ms) : lim.max_plan_ms;
    f->deadline = f->arrived + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(f->budget_ms));
    Job job{f, detail::request_from_msg(m)};
    if (!job.req.wire_error.empty()) {
      finish(f, error_reply(f->guid, f->seq, ReplyStatus::kInvalidRequest, job.req.wire_error, backend.get()));
      return;
    }
    enum { kQueued, kFull, kDraining } outcome;
    {
      std::lock_guard lk(qmu);
      if (!accepting) {
        outcome = kDraining;
      } else if (static_cast<int>(queue.size()) >= opt.queue_capacity) {
        outcome = kFull;
      } else {
        queue.push_back(std::move(job));
        outcome = kQueued;
      }
    }
    switch (outcome) {
      case kQueued:
        watch_deadline(f);
        qcv.notify_one();
        break;
      case kDraining:
        finish(f, error_reply(f->guid, f->seq, ReplyStatus::kBusy, "service is shutting down", backend.get()));
        break;
      case kFull:
        finish(f, error_reply(f->guid, f->seq, ReplyStatus::kBusy,
                              "queue full (" + std::to_string(opt.queue_capacity) + " waiting)", backend.get()));
        break;
    }
  }

  /// Clients' reply readers appearing and leaving (built-in DCPSSubscription).
  void on_subscriptions() {
    constexpr int kMax = 32;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    for (;;) {
      std::fill(std::begin(samples), std::end(samples), nullptr);
      const int n = dds_take(sub_reader.get(), samples, infos, kMax, kMax);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        const auto& ep = *static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
        OutEvent e;
        std::memcpy(e.key.data(), ep.key.v, e.key.size());
        if (infos[i].instance_state != DDS_IST_ALIVE) {
          e.kind = OutEvent::kReaderGone;
          post(e);
          continue;
        }
        if (!infos[i].valid_data || !ep.topic_name || std::strcmp(ep.topic_name, kReplyTopic) != 0 || !ep.qos) continue;
        uint32_t np = 0;
        char** ps = nullptr;
        if (!dds_qget_partition(ep.qos, &np, &ps)) continue;
        for (uint32_t p = 0; p < np; ++p) {
          const uint64_t g = ps[p] ? guid_of_reply_partition(ps[p]) : 0;
          if (g != 0) {
            e.kind = OutEvent::kReaderSeen;
            e.guid = g;
            post(e);
          }
          dds_free(ps[p]);
        }
        dds_free(ps);
      }
      dds_return_loan(sub_reader.get(), samples, n);
      if (n < kMax) return;
    }
  }

  void receive_loop() {
    while (!recv_stop) {
      try {
        waitset->wait(std::chrono::milliseconds(200));
      } catch (const std::exception& e) {
        spdlog::error("waitset: {}", e.what());
      }
      if (recv_stop) break;
      try {
        on_subscriptions();
      } catch (const std::exception& e) {
        spdlog::error("client discovery: {}", e.what());
      }
      take_requests(reader, false);
      if (shared_reader) take_requests(shared_reader, true);
    }
  }

  void take_requests(const dds::Entity& rd, bool shared) {
    constexpr int kMax = 32;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    for (;;) {
      std::fill(std::begin(samples), std::end(samples), nullptr);
      const int n = dds_take(rd.get(), samples, infos, kMax, kMax);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        try {
          on_sample(*static_cast<const stamo_msg_PlanRequest*>(samples[i]), shared);
        } catch (const std::exception& e) {
          spdlog::error("request handling failed: {}", e.what());
        }
      }
      dds_return_loan(rd.get(), samples, n);
      if (n < kMax) break;
    }
  }

  // ---- workers ----------------------------------------------------------------

  void worker_loop() {
    for (;;) {
      Job job;
      {
        std::unique_lock lk(qmu);
        qcv.wait(lk, [&] { return workers_stop || !queue.empty(); });
        if (queue.empty()) return;  // stopping and drained
        job = std::move(queue.front());
        queue.pop_front();
      }
      const std::shared_ptr<Flight> f = job.flight;
      if (f->answered) continue;  // the deadline watch answered it while it waited
      try {
        process(job);
      } catch (const std::exception& e) {
        finish(f, error_reply(f->guid, f->seq, ReplyStatus::kInternalError, e.what(), f->backend.get()));
      } catch (...) {
        finish_internal(f, "planning failed with an unknown exception");
      }
    }
  }

  void process(Job& job) {
    const std::shared_ptr<Flight>& f = job.flight;
    const auto t0 = Clock::now();
    const ModelDescription& model = f->backend->description();
    const PlanRequestData& d = job.req.data;
    auto r = error_reply(f->guid, f->seq, ReplyStatus::kInternalError, "", f->backend.get());
    r->timings.queue_ms = ms_between(f->arrived, t0);
    const double budget = f->budget_ms;
    if (t0 >= f->deadline) {
      r->status = ReplyStatus::kDeadlineExceeded;
      r->message = fmt::format("waited {:.1f} ms in the queue, past the deadline of {:.1f} ms", r->timings.queue_ms,
                               budget);
      finish(f, r);
      return;
    }
    PlanInput in;
    std::string err = make_input(d, model, in);
    const auto t1 = Clock::now();
    r->timings.decode_ms = ms_between(t0, t1);
    if (!err.empty()) {
      r->status = ReplyStatus::kInvalidRequest;
      r->message = err;
      finish(f, r);
      return;
    }
    // The backend gets what is left of the budget.
    in.options.deadline_ms = std::max(0.01, budget - ms_between(f->arrived, t1));
    in.options.max_path_checks = opt.limits.max_path_checks;  // the work cap: the service's own, not on the wire
    PlanResult res;
    count(&ServerStats::planned);
    try {
      res = f->backend->plan(in);
    } catch (const std::invalid_argument& e) {
      res = PlanResult{};
      res.status = PlanStatus::kInvalidInput;
      res.message = e.what();
    }
    const double elapsed = ms_between(f->arrived, Clock::now());
    r->status = reply_status(res.status);
    r->message = res.message;
    if (r->status == ReplyStatus::kOk && elapsed > budget) {
      r->status = ReplyStatus::kDeadlineExceeded;
      r->message = fmt::format("planning finished {:.1f} ms after arrival, past the deadline of {:.1f} ms", elapsed,
                               budget);
    }
    if (r->status == ReplyStatus::kOk) {
      r->set_result(res, d.return_waypoints);
      if (r->actions.size() > kMaxWireActions || r->waypoints.size() > kMaxWireWaypointValues) {
        auto big = error_reply(f->guid, f->seq, ReplyStatus::kInternalError,
                               "the plan (" + std::to_string(r->actions.size()) + " action values, " +
                                   std::to_string(r->waypoints.size()) + " waypoint values) exceeds the reply type's bounds",
                               f->backend.get());
        big->timings = r->timings;
        r = big;
      }
    } else {
      r->timings.encode_ms = res.timings.encode_ms;
      r->timings.path_ms = res.timings.path_ms;
      r->timings.head_ms = res.timings.head_ms;
      r->timings.refine_ms = res.timings.refine_ms;
      r->timings.plan_ms = res.timings.total_ms;
    }
    if (!finish(f, r)) {
      spdlog::debug("request guid={:016x} seq={}: result after its deadline reply discarded ({:.1f} ms)", f->guid,
                    f->seq, elapsed);
    }
  }

  // ---- status -----------------------------------------------------------------

  void publish_status(const Load& ld) {
    std::vector<ModelDescription> models = registry.descriptions();
    std::vector<stamo_msg_ModelInfo> infos(models.size());
    for (size_t i = 0; i < models.size(); ++i) {
      infos[i].name = const_cast<char*>(models[i].name.c_str());
      infos[i].hash = const_cast<char*>(models[i].hash.c_str());
      infos[i].environment = const_cast<char*>(models[i].environment.c_str());
      infos[i].width = static_cast<uint32_t>(models[i].width);
      infos[i].height = static_cast<uint32_t>(models[i].height);
      infos[i].tokens = static_cast<uint32_t>(models[i].tokens);
      infos[i].dim = static_cast<uint32_t>(models[i].dim);
    }
    const std::string host = hostname();
    stamo_msg_ServiceStatus st{};
    st.service_id = const_cast<char*>(id.c_str());
    st.hostname = const_cast<char*>(host.c_str());
    st.pid = static_cast<int32_t>(getpid());
    st.workers = static_cast<uint32_t>(opt.workers);
    st.queue_capacity = static_cast<uint32_t>(opt.queue_capacity);
    st.started_unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
    st.models._maximum = st.models._length = static_cast<uint32_t>(infos.size());
    st.models._buffer = infos.data();
    st.models._release = false;
    const ServiceLimits& l = opt.limits;
    st.max_request_bytes = l.max_request_bytes;
    st.max_image_side = static_cast<uint32_t>(l.max_image_side);
    st.max_waypoints = l.max_waypoints;
    st.max_string_bytes = static_cast<uint32_t>(l.max_string_bytes);
    st.max_latent_abs = l.max_latent_abs;
    st.max_plan_ms = l.max_plan_ms;
    st.request_partition = const_cast<char*>(req_partition.c_str());
    st.queue_depth = ld.queue_depth;
    st.in_flight = ld.in_flight;
    st.received = ld.received;
    st.planned = ld.planned;
    dds::check(dds_write(status_writer.get(), &st), "dds_write(service status)");
  }

  void dispose_status() {
    stamo_msg_ServiceStatus st{};
    st.service_id = const_cast<char*>(id.c_str());
    st.hostname = const_cast<char*>("");
    st.request_partition = const_cast<char*>("");
    dds_writedispose(status_writer.get(), &st);
  }
};

void ServerOptions::validate() const {
  if (domain < -1 || domain > 230) throw std::invalid_argument("PlanServer: domain must be -1 or in [0, 230], got " + std::to_string(domain));
  if (workers < 0) throw std::invalid_argument("PlanServer: workers must be >= 0, got " + std::to_string(workers));
  if (queue_capacity < 0) {
    throw std::invalid_argument("PlanServer: queue capacity must be >= 0, got " + std::to_string(queue_capacity));
  }
  limits.validate();
  if (max_clients < 1) throw std::invalid_argument("PlanServer: max_clients must be >= 1, got " + std::to_string(max_clients));
  if (reply_queue_capacity < 1) {
    throw std::invalid_argument("PlanServer: reply_queue_capacity must be >= 1, got " + std::to_string(reply_queue_capacity));
  }
  if (dedup_capacity < 0) throw std::invalid_argument("PlanServer: dedup_capacity must be >= 0, got " + std::to_string(dedup_capacity));
  const size_t min_sample = limits.max_request_bytes + (64u << 10);
  if (max_sample_bytes != 0 && (max_sample_bytes < min_sample || max_sample_bytes > (size_t{1} << 31) - 1)) {
    throw std::invalid_argument("PlanServer: max_sample_bytes " + std::to_string(max_sample_bytes) +
                                " is not within max_request_bytes + 64 KiB (" + std::to_string(min_sample) +
                                ") .. 2147483647");
  }
  security.validate();
}

PlanServer::PlanServer(BackendRegistry registry, ServerOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  if (registry.empty()) throw std::invalid_argument("PlanServer: no models to serve");
  options.validate();
  if (options.max_sample_bytes == 0) options.max_sample_bytes = 2 * options.limits.max_request_bytes + (1u << 20);
  if (options.workers == 0) options.workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (options.dedup_capacity < 1) options.dedup_capacity = 1;
  s.registry = std::move(registry);
  s.opt = options;
  s.id = options.service_id.empty() ? default_service_id() : options.service_id;
  s.req_partition = request_partition(s.id);  // checks the id

  // The DDS-level sample cap: only settable when this process creates the domain.
  const int domain_id = options.domain < 0 ? dds::default_domain_id() : options.domain;
  s.domain = dds::make_domain(domain_id, "<CycloneDDS><Domain id=\"any\"><Internal><MaxSampleSize>" +
                                             std::to_string(options.max_sample_bytes) +
                                             "B</MaxSampleSize></Internal></Domain></CycloneDDS>");
  if (!s.domain) {
    spdlog::warn("DDS domain {} already exists in this process: its maximum sample size stays as configured there "
                 "(max_sample_bytes {} not applied)",
                 domain_id, options.max_sample_bytes);
  }
  s.participant = dds::make_participant(domain_id, &options.security);
  if (options.security.enabled()) spdlog::info("DDS security on: identity {}", options.security.dir);
  s.req_topic = dds::make_topic(s.participant, &stamo_msg_PlanRequest_desc, kRequestTopic);
  s.rep_topic = dds::make_topic(s.participant, &stamo_msg_PlanReply_desc, kReplyTopic);
  s.status_topic = dds::make_topic(s.participant, &stamo_msg_ServiceStatus_desc, kStatusTopic);
  dds::Qos rq;
  rq.reliable().keep_last(kHistoryDepth).volatile_durability();
  dds::Qos sq;
  sq.reliable().keep_last(1).transient_local();
  dds::Qos pq;
  pq.partition(s.req_partition);
  s.req_subscriber = dds::make_subscriber(s.participant, pq);
  s.reader = dds::make_reader(s.req_subscriber, s.req_topic, rq);
  if (options.read_default_partition) s.shared_reader = dds::make_reader(s.participant, s.req_topic, rq);
  s.status_writer = dds::make_writer(s.participant, s.status_topic, sq);
  s.router = std::make_unique<detail::ReplyRouter>(s.participant, s.rep_topic, options.max_clients, kHistoryDepth,
                                                   std::chrono::milliseconds(20));
  s.readcond = dds::Entity(dds_create_readcondition(s.reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
  s.sub_reader = dds::Entity(dds_create_reader(s.participant.get(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr),
                             "dds_create_reader(DCPSSubscription)");
  s.sub_readcond = dds::Entity(dds_create_readcondition(s.sub_reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
  s.waitset = std::make_unique<dds::WaitSet>(s.participant);
  s.waitset->attach(s.readcond, 1);
  s.waitset->attach(s.sub_readcond, 2);
  if (s.shared_reader) {
    s.shared_readcond =
        dds::Entity(dds_create_readcondition(s.shared_reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
    s.waitset->attach(s.shared_readcond, 3);
  }
  s.publish_status(s.load());

  s.writer_thread = std::thread([&s] { s.writer_loop(); });
  for (int i = 0; i < s.opt.workers; ++i) s.workers.emplace_back([&s] { s.worker_loop(); });
  s.receiver = std::thread([&s] { s.receive_loop(); });
  std::string names;
  for (const auto& n : s.registry.names()) names += (names.empty() ? "" : ", ") + n;
  const ServiceLimits& l = s.opt.limits;
  spdlog::info("service {} on domain {} (requests in partition {}{}): {} workers, queue {}, models: {}; limits: request {} B (DDS sample {} B), "
               "image side {}, waypoints {}, strings {} B, |latent| {}, plan {} ms, path checks {}",
               s.id, domain_id, s.req_partition, s.shared_reader ? " and the default one" : "", s.opt.workers, s.opt.queue_capacity, names, l.max_request_bytes,
               s.opt.max_sample_bytes, l.max_image_side, l.max_waypoints, l.max_string_bytes, l.max_latent_abs,
               l.max_plan_ms, l.max_path_checks);
}

PlanServer::~PlanServer() { stop(); }

void PlanServer::stop() {
  Impl& s = *impl_;
  std::call_once(s.stopped, [&s] {
    {
      std::lock_guard lk(s.qmu);
      s.accepting = false;  // from now on: BUSY "shutting down"
      s.workers_stop = true;
    }
    s.qcv.notify_all();
    for (auto& w : s.workers) w.join();  // every accepted job answered
    s.recv_stop = true;
    if (s.waitset) s.waitset->wake();
    if (s.receiver.joinable()) s.receiver.join();
    {
      std::lock_guard lk(s.omu);
      s.out_stop = true;
    }
    s.ocv.notify_all();
    if (s.writer_thread.joinable()) s.writer_thread.join();  // every reply written
    if (s.router) s.router->wait_for_acks(std::chrono::milliseconds(2000));
    s.dispose_status();
    ServerStats st;
    {
      std::lock_guard lk(s.smu);
      st = s.stats;
    }
    spdlog::info("service {} stopped: {} requests ({} ok, {} busy, {} invalid, {} deadline, {} no path, {} internal), "
                 "{} duplicates, {} conflicts, {} overruns, {} unsent, {} planned, {} not served",
                 s.id, st.received, st.ok, st.busy, st.invalid, st.deadline, st.no_path, st.internal, st.duplicates,
                 st.conflicts, st.overruns, st.unsent, st.planned, st.not_served);
    s.waitset.reset();
    s.sub_readcond.reset();
    s.sub_reader.reset();
    s.readcond.reset();
    s.reader.reset();
    s.shared_readcond.reset();
    s.shared_reader.reset();
    s.req_subscriber.reset();
    s.status_writer.reset();
    s.router.reset();
    s.clients = 0;
    s.participant.reset();
    // Delete the domain this server created unless other participants of this process still use it.
    if (s.domain && dds_get_children(s.domain.get(), nullptr, 0) > 0) {
      (void)s.domain.release();
    }
    s.domain.reset();
  });
}

ServerStats PlanServer::stats() const {
  std::lock_guard lk(impl_->smu);
  return impl_->stats;
}

const std::string& PlanServer::service_id() const { return impl_->id; }

uint32_t PlanServer::matched_clients() const { return impl_->clients; }

}  // namespace stamo::service
