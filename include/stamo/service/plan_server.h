#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "stamo/service/plan_backend.h"
#include "stamo/service/security.h"

namespace stamo::service {

/// Options of a planning service (plain struct; `stamo serve` flags).
struct ServerOptions {
  int domain = -1;              ///< DDS domain id; -1: the CYCLONEDDS_URI default
  int workers = 0;              ///< planning threads; 0: hardware concurrency
  int queue_capacity = 64;      ///< requests waiting for a worker; more -> BUSY
  size_t max_request_bytes = 16u << 20;  ///< image + latent payload; more -> INVALID_REQUEST
  int max_image_side = 4096;    ///< larger decoded/raw images -> INVALID_REQUEST
  int dedup_capacity = 4096;    ///< recent replies kept to re-send for a repeated header
  std::string service_id;       ///< "" : "<hostname>/<pid>/<random>"
  bool log_requests = true;     ///< one spdlog line per request with its timings
  SecurityOptions security;     ///< DDS Security identity (docs/security.md); default: off
};

/// Counters since start (thread-safe snapshot).
struct ServerStats {
  uint64_t received = 0;    ///< distinct requests (by header)
  uint64_t duplicates = 0;  ///< repeated headers (re-sent reply or still in flight)
  uint64_t ok = 0, busy = 0, invalid = 0, deadline = 0, no_path = 0, internal = 0;
};

/// The DDS planning service: takes PlanRequests from rq/stamo/planRequest,
/// plans them on a pool of workers with the registry's backends, and writes
/// exactly one PlanReply per distinct request header to rr/stamo/planReply.
/// Queue full -> BUSY; past the deadline -> DEADLINE_EXCEEDED; malformed ->
/// INVALID_REQUEST with a message. A repeated header is planned once; its
/// reply is re-sent. Publishes a ServiceStatus (transient-local) for
/// `stamo status`. Serving starts in the constructor.
class PlanServer {
 public:
  /// Throws std::invalid_argument for an empty registry or bad options, and
  /// std::runtime_error if DDS entities cannot be created.
  PlanServer(BackendRegistry registry, ServerOptions options);
  ~PlanServer();  ///< stop()
  PlanServer(const PlanServer&) = delete;
  PlanServer& operator=(const PlanServer&) = delete;

  /// Drains: requests arriving from now on get BUSY ("shutting down"); queued
  /// and in-flight requests are planned and replied to; then the status is
  /// disposed and DDS entities deleted (the writer lingers to deliver).
  /// Idempotent, blocks until done.
  void stop();

  ServerStats stats() const;
  const std::string& service_id() const;
  /// Number of clients whose reply readers are matched.
  uint32_t matched_clients() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo::service
