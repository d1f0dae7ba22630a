#include "stamo/service/plan_server.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "codec.h"
#include "stamo/service/dds.h"

namespace stamo::service {
namespace {

using Clock = std::chrono::steady_clock;
using detail::IncomingRequest;
using detail::WireReply;
using Key = std::pair<uint64_t, int64_t>;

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

struct Job {
  IncomingRequest req;
  std::shared_ptr<const PlanBackend> backend;
  Clock::time_point arrived;
};

std::string size_str(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

/// Decodes one wire image into RGB CV_8UC3; returns an error message or "".
std::string decode_image(const ImageData& img, const char* which, int max_side, cv::Mat& out) {
  const std::string w = which;
  if (img.format == ImageData::Format::kEncoded) {
    if (img.bytes.empty()) return w + " image: no bytes";
    cv::Mat bgr;
    try {
      bgr = cv::imdecode(cv::Mat(1, static_cast<int>(img.bytes.size()), CV_8UC1, const_cast<uint8_t*>(img.bytes.data())),
                         cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      bgr.release();
    }
    if (bgr.empty()) return w + " image: cannot decode " + std::to_string(img.bytes.size()) + " bytes as PNG or JPEG";
    if (bgr.cols > max_side || bgr.rows > max_side) {
      return w + " image is " + size_str(bgr.cols, bgr.rows) + ", larger than the limit " + std::to_string(max_side);
    }
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
    return "";
  }
  if (img.format == ImageData::Format::kRawRgb8) {
    if (img.width <= 0 || img.height <= 0 || img.width > max_side || img.height > max_side) {
      return w + " image: raw size " + size_str(img.width, img.height) + " is not within 1.." + std::to_string(max_side);
    }
    const size_t need = static_cast<size_t>(img.width) * img.height * 3;
    if (img.bytes.size() != need) {
      return w + " image: raw RGB8 " + size_str(img.width, img.height) + " needs " + std::to_string(need) +
             " bytes, got " + std::to_string(img.bytes.size());
    }
    out = cv::Mat(img.height, img.width, CV_8UC3);
    std::copy(img.bytes.begin(), img.bytes.end(), out.data);
    return "";
  }
  return w + " image is missing";
}

/// Builds the planner input from a request; returns an error message or "".
std::string make_input(const PlanRequestData& d, const ModelDescription& model, int max_side, PlanInput& in) {
  const bool imgs = d.start.format != ImageData::Format::kNone || d.goal.format != ImageData::Format::kNone;
  const bool lats = !d.start_latent.empty() || !d.goal_latent.empty();
  if (imgs && lats) return "request carries both images and latents; send one kind";
  if (!imgs && !lats) return "request carries neither images nor latents";
  const PlanOptions& o = d.options;
  if (o.max_waypoints < 1 || o.min_waypoints < 1 || o.min_waypoints > o.max_waypoints) {
    return "options: waypoints must satisfy 1 <= min (" + std::to_string(o.min_waypoints) + ") <= max (" +
           std::to_string(o.max_waypoints) + ")";
  }
  if (!std::isfinite(o.deadline_ms) || o.deadline_ms < 0) {
    return "options: deadline_ms must be finite and >= 0, got " + std::to_string(o.deadline_ms);
  }
  in.options = o;
  if (imgs) {
    for (auto [img, which, mat] : {std::tuple{&d.start, "start", &in.start_image}, std::tuple{&d.goal, "goal", &in.goal_image}}) {
      std::string err = decode_image(*img, which, max_side, *mat);
      if (!err.empty()) return err;
      if (mat->cols != model.width || mat->rows != model.height) {
        return std::string(which) + " image is " + size_str(mat->cols, mat->rows) + " but model '" + model.name +
               "' expects " + size_str(model.width, model.height);
      }
    }
    return "";
  }
  for (auto [z, which] : {std::pair{&d.start_latent, "start"}, std::pair{&d.goal_latent, "goal"}}) {
    if (z->empty()) return std::string(which) + " latent is missing";
    if (z->tokens() != model.tokens || z->dim() != model.dim) {
      return std::string(which) + " latent is " + size_str(z->tokens(), z->dim()) + " but model '" + model.name +
             "' expects " + size_str(model.tokens, model.dim);
    }
    if (!z->all_finite()) return std::string(which) + " latent contains NaN or Inf";
  }
  in.start_latent = d.start_latent;
  in.goal_latent = d.goal_latent;
  return "";
}

}  // namespace

struct PlanServer::Impl {
  BackendRegistry registry;
  ServerOptions opt;
  std::string id;

  dds::Entity participant, req_topic, rep_topic, status_topic, reader, writer, status_writer, readcond;
  std::unique_ptr<dds::WaitSet> waitset;

  // Queue of accepted jobs.
  std::mutex qmu;
  std::condition_variable qcv;
  std::deque<Job> queue;
  bool workers_stop = false;

  // Duplicate detection: in flight, and recently answered (FIFO eviction).
  std::mutex dmu;
  std::set<Key> in_flight;
  std::map<Key, std::shared_ptr<const WireReply>> done;
  std::deque<Key> done_order;

  mutable std::mutex smu;
  ServerStats stats;

  std::atomic<bool> draining{false};
  std::atomic<bool> recv_stop{false};
  std::thread receiver;
  std::vector<std::thread> workers;
  std::once_flag stopped;

  void write_reply(const WireReply& r) {
    stamo_msg_PlanReply msg;
    r.to_msg(msg);
    dds_return_t rc = dds_write(writer.get(), &msg);
    for (int attempt = 0; rc == DDS_RETCODE_TIMEOUT && attempt < 3; ++attempt) rc = dds_write(writer.get(), &msg);
    if (rc < 0) {
      spdlog::warn("reply guid={:016x} seq={} not written: {} (the client's re-send will fetch it)", r.guid, r.seq,
                   dds_strretcode(rc));
    }
  }

  /// Records, writes and logs the one reply of a distinct request.
  void finish(std::shared_ptr<WireReply> r, const std::string& model, Clock::time_point arrived) {
    r->service_id = id;
    r->timings.service_ms = ms_between(arrived, Clock::now());
    write_reply(*r);
    {
      std::lock_guard lk(dmu);
      const Key k{r->guid, r->seq};
      in_flight.erase(k);
      if (done.emplace(k, r).second) done_order.push_back(k);
      while (static_cast<int>(done_order.size()) > opt.dedup_capacity) {
        done.erase(done_order.front());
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
    if (opt.log_requests) {
      const auto& t = r->timings;
      auto line = fmt::format(
          "request guid={:016x} seq={} model={} status={} queue={:.2f}ms decode={:.2f}ms encode={:.2f}ms "
          "path={:.2f}ms head={:.2f}ms refine={:.2f}ms plan={:.2f}ms total={:.2f}ms",
          r->guid, r->seq, model.empty() ? "-" : model, to_string(r->status), t.queue_ms, t.decode_ms, t.encode_ms,
          t.path_ms, t.head_ms, t.refine_ms, t.plan_ms, t.service_ms);
      if (!r->message.empty()) line += " message=\"" + r->message + "\"";
      if (r->status == ReplyStatus::kOk) spdlog::info("{}", line);
      else spdlog::warn("{}", line);
    }
  }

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

  /// Receive thread: one loaned take at a time; cheap checks here, planning in workers.
  void on_sample(const stamo_msg_PlanRequest& m) {
    const auto arrived = Clock::now();
    const Key k{m.header.guid, m.header.seq};
    std::shared_ptr<const WireReply> again;
    {
      std::lock_guard lk(dmu);
      if (auto it = done.find(k); it != done.end()) {
        again = it->second;
      } else if (in_flight.count(k)) {
        std::lock_guard sl(smu);
        ++stats.duplicates;
        return;
      } else {
        in_flight.insert(k);
      }
    }
    if (again) {
      {
        std::lock_guard sl(smu);
        ++stats.duplicates;
      }
      spdlog::debug("request guid={:016x} seq={} repeated: reply re-sent", k.first, k.second);
      write_reply(*again);
      return;
    }
    {
      std::lock_guard sl(smu);
      ++stats.received;
    }
    const std::string model = m.model ? m.model : "";
    const size_t bytes = detail::request_payload_bytes(m);
    if (bytes > opt.max_request_bytes) {
      finish(error_reply(k.first, k.second, ReplyStatus::kInvalidRequest,
                         "request payload is " + std::to_string(bytes) + " bytes, over the limit of " +
                             std::to_string(opt.max_request_bytes),
                         nullptr),
             model, arrived);
      return;
    }
    auto backend = registry.find(model);
    if (!backend) {
      std::string names;
      for (const auto& n : registry.names()) names += (names.empty() ? "" : ", ") + n;
      finish(error_reply(k.first, k.second, ReplyStatus::kInvalidRequest,
                         "unknown model '" + model + "' (served: " + names + ")", nullptr),
             model, arrived);
      return;
    }
    Job job{detail::request_from_msg(m), backend, arrived};
    if (!job.req.wire_error.empty()) {
      finish(error_reply(k.first, k.second, ReplyStatus::kInvalidRequest, job.req.wire_error, backend.get()), model,
             arrived);
      return;
    }
    if (draining) {
      finish(error_reply(k.first, k.second, ReplyStatus::kBusy, "service is shutting down", backend.get()), model,
             arrived);
      return;
    }
    bool queued = false;
    {
      std::lock_guard lk(qmu);
      if (static_cast<int>(queue.size()) < opt.queue_capacity) {
        queue.push_back(std::move(job));
        queued = true;
      }
    }
    if (queued) {
      qcv.notify_one();
    } else {
      finish(error_reply(k.first, k.second, ReplyStatus::kBusy,
                         "queue full (" + std::to_string(opt.queue_capacity) + " waiting)", backend.get()),
             model, arrived);
    }
  }

  void receive_loop() {
    constexpr int kMax = 32;
    void* samples[kMax];
    dds_sample_info_t infos[kMax];
    while (!recv_stop) {
      try {
        waitset->wait(std::chrono::milliseconds(200));
      } catch (const std::exception& e) {
        spdlog::error("waitset: {}", e.what());
      }
      if (recv_stop) break;
      for (;;) {
        std::fill(std::begin(samples), std::end(samples), nullptr);
        const int n = dds_take(reader.get(), samples, infos, kMax, kMax);
        if (n <= 0) break;
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          try {
            on_sample(*static_cast<const stamo_msg_PlanRequest*>(samples[i]));
          } catch (const std::exception& e) {
            spdlog::error("request handling failed: {}", e.what());
          }
        }
        dds_return_loan(reader.get(), samples, n);
        if (n < kMax) break;
      }
    }
  }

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
      try {
        process(job);
      } catch (const std::exception& e) {
        finish(error_reply(job.req.guid, job.req.seq, ReplyStatus::kInternalError, e.what(), job.backend.get()),
               job.req.data.model, job.arrived);
      }
    }
  }

  void process(Job& job) {
    const auto t0 = Clock::now();
    const ModelDescription& model = job.backend->description();
    const PlanRequestData& d = job.req.data;
    auto r = error_reply(job.req.guid, job.req.seq, ReplyStatus::kInternalError, "", job.backend.get());
    r->timings.queue_ms = ms_between(job.arrived, t0);
    const double deadline = d.options.deadline_ms;
    if (deadline > 0 && r->timings.queue_ms >= deadline) {
      r->status = ReplyStatus::kDeadlineExceeded;
      r->message = fmt::format("waited {:.1f} ms in the queue, past the deadline of {:.1f} ms", r->timings.queue_ms,
                               deadline);
      finish(r, d.model, job.arrived);
      return;
    }
    PlanInput in;
    std::string err = make_input(d, model, opt.max_image_side, in);
    const auto t1 = Clock::now();
    r->timings.decode_ms = ms_between(t0, t1);
    if (!err.empty()) {
      r->status = ReplyStatus::kInvalidRequest;
      r->message = err;
      finish(r, d.model, job.arrived);
      return;
    }
    if (deadline > 0) in.options.deadline_ms = std::max(0.01, deadline - ms_between(job.arrived, t1));
    PlanResult res;
    try {
      res = job.backend->plan(in);
    } catch (const std::invalid_argument& e) {
      res = PlanResult{};
      res.status = PlanStatus::kInvalidInput;
      res.message = e.what();
    }
    const double elapsed = ms_between(job.arrived, Clock::now());
    switch (res.status) {
      case PlanStatus::kOk: r->status = ReplyStatus::kOk; break;
      case PlanStatus::kInvalidInput: r->status = ReplyStatus::kInvalidRequest; break;
      case PlanStatus::kNoPath: r->status = ReplyStatus::kNoPath; break;
      case PlanStatus::kDeadlineExceeded: r->status = ReplyStatus::kDeadlineExceeded; break;
    }
    r->message = res.message;
    if (r->status == ReplyStatus::kOk && deadline > 0 && elapsed > deadline) {
      r->status = ReplyStatus::kDeadlineExceeded;
      r->message = fmt::format("planning finished {:.1f} ms after arrival, past the deadline of {:.1f} ms", elapsed,
                               deadline);
    }
    if (r->status == ReplyStatus::kOk) {
      r->set_result(res, d.return_waypoints);
    } else {
      r->timings.encode_ms = res.timings.encode_ms;
      r->timings.path_ms = res.timings.path_ms;
      r->timings.head_ms = res.timings.head_ms;
      r->timings.refine_ms = res.timings.refine_ms;
      r->timings.plan_ms = res.timings.total_ms;
    }
    finish(r, d.model, job.arrived);
  }

  void publish_status() {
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
    dds::check(dds_write(status_writer.get(), &st), "dds_write(service status)");
  }

  void dispose_status() {
    stamo_msg_ServiceStatus st{};
    st.service_id = const_cast<char*>(id.c_str());
    st.hostname = const_cast<char*>("");
    dds_writedispose(status_writer.get(), &st);
  }
};

PlanServer::PlanServer(BackendRegistry registry, ServerOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  if (registry.empty()) throw std::invalid_argument("PlanServer: no models to serve");
  if (options.workers < 0) throw std::invalid_argument("PlanServer: workers must be >= 0, got " + std::to_string(options.workers));
  if (options.queue_capacity < 0) {
    throw std::invalid_argument("PlanServer: queue capacity must be >= 0, got " + std::to_string(options.queue_capacity));
  }
  if (options.workers == 0) options.workers = std::max(1u, std::thread::hardware_concurrency());
  if (options.dedup_capacity < 1) options.dedup_capacity = 1;
  s.registry = std::move(registry);
  s.opt = options;
  s.id = options.service_id.empty() ? default_service_id() : options.service_id;

  s.participant = dds::make_participant(options.domain, &options.security);
  if (options.security.enabled()) spdlog::info("DDS security on: identity {}", options.security.dir);
  s.req_topic = dds::make_topic(s.participant, &stamo_msg_PlanRequest_desc, kRequestTopic);
  s.rep_topic = dds::make_topic(s.participant, &stamo_msg_PlanReply_desc, kReplyTopic);
  s.status_topic = dds::make_topic(s.participant, &stamo_msg_ServiceStatus_desc, kStatusTopic);
  dds::Qos rq;
  rq.reliable().keep_last(kHistoryDepth).volatile_durability();
  dds::Qos wq;
  wq.reliable(std::chrono::milliseconds(500)).keep_last(kHistoryDepth).volatile_durability();
  dds::Qos sq;
  sq.reliable().keep_last(1).transient_local();
  s.reader = dds::make_reader(s.participant, s.req_topic, rq);
  s.writer = dds::make_writer(s.participant, s.rep_topic, wq);
  s.status_writer = dds::make_writer(s.participant, s.status_topic, sq);
  s.readcond = dds::Entity(dds_create_readcondition(s.reader.get(), DDS_ANY_STATE), "dds_create_readcondition");
  s.waitset = std::make_unique<dds::WaitSet>(s.participant);
  s.waitset->attach(s.readcond, 1);
  s.publish_status();

  for (int i = 0; i < s.opt.workers; ++i) s.workers.emplace_back([&s] { s.worker_loop(); });
  s.receiver = std::thread([&s] { s.receive_loop(); });
  std::string names;
  for (const auto& n : s.registry.names()) names += (names.empty() ? "" : ", ") + n;
  spdlog::info("service {} on domain {}: {} workers, queue {}, models: {}", s.id,
               options.domain < 0 ? std::string("default") : std::to_string(options.domain), s.opt.workers,
               s.opt.queue_capacity, names);
}

PlanServer::~PlanServer() { stop(); }

void PlanServer::stop() {
  Impl& s = *impl_;
  std::call_once(s.stopped, [&s] {
    s.draining = true;
    {
      std::lock_guard lk(s.qmu);
      s.workers_stop = true;
    }
    s.qcv.notify_all();
    for (auto& w : s.workers) w.join();
    s.recv_stop = true;
    if (s.waitset) s.waitset->wake();
    if (s.receiver.joinable()) s.receiver.join();
    s.dispose_status();
    ServerStats st;
    {
      std::lock_guard lk(s.smu);
      st = s.stats;
    }
    spdlog::info("service {} stopped: {} requests ({} ok, {} busy, {} invalid, {} deadline, {} no path, {} internal), "
                 "{} duplicates",
                 s.id, st.received, st.ok, st.busy, st.invalid, st.deadline, st.no_path, st.internal, st.duplicates);
    s.waitset.reset();
    s.readcond.reset();
    s.reader.reset();
    s.status_writer.reset();
    s.writer.reset();  // lingers (WriterLingerDuration) until readers acknowledged
    s.participant.reset();
  });
}

ServerStats PlanServer::stats() const {
  std::lock_guard lk(impl_->smu);
  return impl_->stats;
}

const std::string& PlanServer::service_id() const { return impl_->id; }

uint32_t PlanServer::matched_clients() const {
  if (!impl_->writer) return 0;
  return dds::matched_readers(impl_->writer);
}

}  // namespace stamo::service
