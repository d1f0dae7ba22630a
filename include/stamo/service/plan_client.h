#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>

#include "stamo/service/messages.h"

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
};

/// Client of the DDS planning service. plan() is thread-safe: several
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stamo::service
