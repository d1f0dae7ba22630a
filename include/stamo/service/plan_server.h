#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "stamo/service/plan_backend.h"
#include "stamo/service/service_limits.h"
#include "stamo/service/security.h"

namespace stamo::service {

/// Options of a planning service (plain struct; `stamo serve` flags and
/// --config keys, docs/service.md).
struct ServerOptions {
  int domain = -1;              ///< DDS domain id; -1: the CYCLONEDDS_URI default
  int workers = 0;              ///< planning threads; 0: hardware concurrency
  int queue_capacity = 64;      ///< requests waiting for a worker; more -> BUSY
  /// What a request may ask (bytes, image side, waypoints, strings, latent
  /// values) and the maximum planning time; over a limit -> INVALID_REQUEST.
  ServiceLimits limits;
  /// DDS-level cap (Cyclone's Internal/MaxSampleSize) on the serialized size of
  /// any sample this service's domain receives or sends; 0: 2 x
  /// limits.max_request_bytes + 1 MiB. A larger sample is dropped by DDS
  /// before it is reassembled, without a reply; one between
  /// max_request_bytes and this gets INVALID_REQUEST. Applied when this
  /// server creates the domain in its process (logged otherwise).
  size_t max_sample_bytes = 0;
  int dedup_capacity = 4096;    ///< recent replies kept to re-send for a repeated header
  size_t dedup_bytes = 64u << 20;  ///< ... and at most this many bytes of them
  /// Reply writers kept, one per client (its reply partition); the least
  /// recently used is deleted beyond this (re-created on its next reply).
  int max_clients = 256;
  /// Replies waiting for the writer thread; beyond this a reply is not written
  /// now but stays cached, and the client's re-send fetches it.
  int reply_queue_capacity = 4096;
  /// "" : "<hostname>/<pid>/<random>". Names the request partition
  /// "stamo.request.<service_id>" (printable ASCII without *?[]\, at most 200
  /// bytes; otherwise the constructor throws std::invalid_argument).
  std::string service_id;
  /// Also read requests in the default partition (clients that do not pick a
  /// replica, e.g. raw DDS clients). There a request for a model this service
  /// does not serve is ignored (another replica may serve it; counted as
  /// not_served); requests in this service's own partition are all answered.
  bool read_default_partition = true;
  bool log_requests = true;     ///< one spdlog line per request with its timings
  SecurityOptions security;     ///< DDS Security identity (docs/security.md); default: off
  /// Throws std::invalid_argument naming the value: domain >= -1 (DDS allows 0..230), workers,
  /// queue_capacity >= 0, limits.validate(), max_clients and reply_queue_capacity >= 1,
  /// dedup_capacity >= 0, max_sample_bytes 0 (the default from the limits) or within
  /// max_request_bytes + 64 KiB .. 2^31 - 1, security.validate().
  void validate() const;
};

/// Counters since start (thread-safe snapshot).
struct ServerStats {
  uint64_t received = 0;    ///< distinct requests (by header)
  uint64_t duplicates = 0;  ///< repeated headers, same content (re-sent reply or still in flight)
  uint64_t ok = 0, busy = 0, invalid = 0, deadline = 0, no_path = 0, internal = 0;
  uint64_t conflicts = 0;   ///< repeated headers with other content (answered INVALID_REQUEST, not cached)
  uint64_t overruns = 0;    ///< answered DEADLINE_EXCEEDED by the deadline watch while the backend still ran
  uint64_t unsent = 0;      ///< reply writes that failed or were deferred (the reply stays cached)
  uint64_t planned = 0;     ///< requests handed to a backend (each distinct request at most once)
  uint64_t not_served = 0;  ///< default-partition requests for a model not served here (ignored)
};

/// The DDS planning service: takes PlanRequests from rq/stamo/planRequest,
/// plans them on a pool of workers with the registry's backends, and writes
/// exactly one PlanReply per distinct request to rr/stamo/planReply, in the
/// requester's reply partition only (reply_partition(guid), messages.h).
/// Three kinds of threads: one receive thread (takes samples, checks them
/// against the limits, never blocks on planning or writing), W workers
/// (decode, plan) and one writer thread (writes replies, keeps one writer per
/// client partition, and answers DEADLINE_EXCEEDED for a request whose
/// backend overruns its deadline). Queue full -> BUSY; past the deadline ->
/// DEADLINE_EXCEEDED (within min(5%, 50 ms) + 1 ms of it, whatever the
/// backend does); malformed or over a limit -> INVALID_REQUEST with a message. A
/// repeated header with the same content is planned once and its reply
/// re-sent; with other content it is answered INVALID_REQUEST. Publishes a
/// ServiceStatus (transient-local) for `stamo status`. Serving starts in the
/// constructor.
class PlanServer {
 public:
  /// Throws std::invalid_argument for an empty registry or bad options, and
  /// std::runtime_error if DDS entities cannot be created.
  PlanServer(BackendRegistry registry, ServerOptions options);
  ~PlanServer();  ///< stop()
  PlanServer(const PlanServer&) = delete;
  PlanServer& operator=(const PlanServer&) = delete;

  /// Drains: requests arriving from now on get BUSY ("shutting down"); queued
  /// and in-flight requests are answered (planned, or DEADLINE_EXCEEDED at
  /// their deadline, at most limits.max_plan_ms after arrival); the replies
  /// are written and acknowledged (up to 2 s); then the status is disposed
  /// and DDS entities deleted. Returns when every worker has returned from
  /// its backend. Idempotent.
  void stop();

  ServerStats stats() const;
  const std::string& service_id() const;
  /// Number of client reply writers held (clients seen and not gone).
  uint32_t matched_clients() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo::service
