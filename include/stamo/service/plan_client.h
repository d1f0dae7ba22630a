#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "stamo/service/messages.h"
#include "stamo/service/security.h"

namespace stamo::service {

/// Options of a PlanClient (plain struct).
struct ClientOptions {
  int domain = -1;  ///< DDS domain id; -1: the CYCLONEDDS_URI default
  /// Default time a plan() call waits for its reply (including waiting for a
  /// service to be matched).
  std::chrono::milliseconds timeout{10000};
  /// An unanswered request is re-sent after first_resend, then at doubling
  /// intervals up to max_resend (covers the first-match race and a service
  /// restart; the service plans a repeated header only once).
  std::chrono::milliseconds first_resend{50};
  std::chrono::milliseconds max_resend{1000};
  /// 0: random. Otherwise the guid of this client's request headers (unique
  /// per client on a domain: it names the client's reply partition).
  uint64_t guid = 0;
  /// A request goes to another replica when its replica's status is disposed
  /// or lost, or when no reply came within the replica's budget (the
  /// request's deadline, capped at the replica's max_plan_ms) x 1.1 + this.
  std::chrono::milliseconds failover_margin{250};
  /// DDS Security identity (docs/security.md); default: off.
  SecurityOptions security;
  /// Throws std::invalid_argument naming the value: domain -1 or in [0, 230]; timeout, first_resend
  /// and max_resend > 0 with first_resend <= max_resend; failover_margin >= 0; security.validate().
  void validate() const;
};

/// Client of the DDS planning service, one or several replicas in a domain
/// (docs/service.md, Replicas): reads the replicas' ServiceStatus (models,
/// request partition, load) and writes each request in the partition of one
/// replica that serves its model, the least loaded (within 2 requests per
/// worker; then by a hash of the header, so clients spread); re-sends go to
/// the same replica until it is disposed, lost or silent past its budget,
/// then to another. The first reply per request is taken; later ones count
/// as unmatched. With no replica announced (a service that publishes no
/// status), requests go to the default partition. plan() is thread-safe: several
/// threads may have requests in flight at once; replies are correlated by
/// header {guid, seq}. One participant and one receive thread per client;
/// its reply reader is in the partition reply_partition(guid()), where the
/// service writes this client's replies and no other's.
class PlanClient {
 public:
  /// Throws std::runtime_error if DDS entities cannot be created.
  explicit PlanClient(ClientOptions options = {});
  ~PlanClient();
  PlanClient(const PlanClient&) = delete;
  PlanClient& operator=(const PlanClient&) = delete;

  /// Waits until the request writer and the reply reader are both matched
  /// with a service (the service creates this client's reply writer when it
  /// discovers the reader); false on timeout.
  bool wait_for_service(std::chrono::milliseconds timeout) const;
  /// True if both topics are matched now.
  bool service_matched() const;

  /// Sends `request` and waits for its reply; status kTimeout (with a
  /// message) if none arrives within `timeout` (default: options.timeout).
  /// Never throws for service-side outcomes; throws std::invalid_argument
  /// for a request that cannot be sent (neither images nor latents).
  PlanReplyData plan(const PlanRequestData& request,
                     std::optional<std::chrono::milliseconds> timeout = std::nullopt);

  uint64_t guid() const;
  /// Requests re-sent so far (for diagnostics and tests).
  uint64_t resends() const;
  /// Replies received for this client's guid that matched no pending request
  /// (late duplicates after a timeout or a re-send).
  uint64_t unmatched_replies() const;
  /// Replies received that carry another client's guid (0 unless the reply
  /// routing is broken: replies are written only to their requester's partition).
  uint64_t foreign_replies() const;
  /// Requests moved to another replica (its replica died or stayed silent).
  uint64_t failovers() const;
  /// Service ids of the replicas announced and alive now.
  std::vector<std::string> replicas() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo::service
