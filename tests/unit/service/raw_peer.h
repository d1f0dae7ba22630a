#pragma once

// A hand-made client of the planning service for tests: a request writer and
// a reply reader in the reply partition of one guid, built from the generated
// C types and the DDS API as a C or other-vendor client would, so that a test
// can send any header (repeated, reused) and count what arrives.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "codec.h"  // src/service (internal)
#include "stamo/service/dds.h"
#include "stamo/service/messages.h"

namespace stamo::service::testing {

struct RawPeer {
  dds::Entity p, rq, rr, w, sub, rd;
  /// Joins `domain`; the reader is in reply_partition(guid), or in `partition` if
  /// given; with `wait`, waits up to 5 s until both ends are matched with a service.
  RawPeer(int domain, uint64_t guid, const char* partition = nullptr, bool wait = true) {
    using namespace std::chrono_literals;
    p = dds::make_participant(domain);
    rq = dds::make_topic(p, &stamo_msg_PlanRequest_desc, kRequestTopic);
    rr = dds::make_topic(p, &stamo_msg_PlanReply_desc, kReplyTopic);
    dds::Qos q;
    q.reliable().keep_last(kHistoryDepth);
    w = dds::make_writer(p, rq, q);
    dds::Qos sq;
    sq.partition(partition ? partition : reply_partition(guid));
    sub = dds::make_subscriber(p, sq);
    rd = dds::make_reader(sub, rr, q);
    for (int i = 0; wait && i < 500 && !matched(); ++i) std::this_thread::sleep_for(10ms);
  }
  /// Request writer and reply reader both matched with a service.
  bool matched() const { return dds::matched_readers(w) > 0 && dds::matched_writers(rd) > 0; }
  void send(const PlanRequestData& req, uint64_t guid, int64_t seq) {
    stamo_msg_PlanRequest msg;
    detail::request_to_msg(req, guid, seq, msg);
    ASSERT_GE(dds_write(w.get(), &msg), 0);
  }
  /// Replies received until `n` arrived or `timeout` passed.
  std::vector<PlanReplyData> take(size_t n, std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
    std::vector<PlanReplyData> got;
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (got.size() < n && std::chrono::steady_clock::now() < end) {
      void* s[8] = {nullptr};
      dds_sample_info_t info[8];
      const int k = dds_take(rd.get(), s, info, 8, 8);
      for (int i = 0; i < k; ++i)
        if (info[i].valid_data) got.push_back(detail::reply_from_msg(*static_cast<const stamo_msg_PlanReply*>(s[i])));
      if (k > 0) dds_return_loan(rd.get(), s, k);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return got;
  }
};

}  // namespace stamo::service::testing
