#include "reply_router.h"

#include <algorithm>

#include "stamo/service/messages.h"

namespace stamo::service::detail {

ReplyRouter::ReplyRouter(const dds::Entity& participant, const dds::Entity& topic, int capacity, int depth,
                         std::chrono::milliseconds max_blocking)
    : participant_(participant), topic_(topic), capacity_(static_cast<size_t>(std::max(1, capacity))) {
  wq_.reliable(max_blocking).keep_last(depth).volatile_durability();
}

ReplyRouter::~ReplyRouter() {
  slots_.clear();  // each Slot deletes its writer, then its publisher
}

ReplyRouter::Slot& ReplyRouter::slot(uint64_t guid) {
  auto it = slots_.find(guid);
  if (it != slots_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
    return it->second;
  }
  while (slots_.size() >= capacity_ && !lru_.empty()) erase(lru_.back());
  dds::Qos pq;
  pq.partition(reply_partition(guid));
  Slot s;
  s.publisher = dds::make_publisher(participant_, pq);
  s.writer = dds::make_writer(s.publisher, topic_, wq_);
  lru_.push_front(guid);
  s.lru = lru_.begin();
  return slots_.emplace(guid, std::move(s)).first->second;
}

void ReplyRouter::erase(uint64_t guid) {
  auto it = slots_.find(guid);
  if (it == slots_.end()) return;
  lru_.erase(it->second.lru);
  slots_.erase(it);
}

void ReplyRouter::reader_seen(const EndpointKey& key, uint64_t guid) {
  auto& guids = readers_[key];
  if (std::find(guids.begin(), guids.end(), guid) != guids.end()) return;
  // Bound the bookkeeping whatever a peer announces (each entry is a few bytes).
  if (readers_.size() > 16 * capacity_) {
    readers_.erase(key);
    return;
  }
  guids.push_back(guid);
  ++slot(guid).readers;
}

void ReplyRouter::reader_gone(const EndpointKey& key) {
  auto it = readers_.find(key);
  if (it == readers_.end()) return;
  for (uint64_t g : it->second) {
    auto s = slots_.find(g);
    if (s != slots_.end() && --s->second.readers <= 0) erase(g);
  }
  readers_.erase(it);
}

dds_return_t ReplyRouter::write(const stamo_msg_PlanReply& msg) {
  return dds_write(slot(msg.header.guid).writer.get(), &msg);
}

void ReplyRouter::wait_for_acks(std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (auto& [g, s] : slots_) {
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(end - std::chrono::steady_clock::now());
    if (left.count() <= 0) return;
    dds_wait_for_acks(s.writer.get(), left.count());
  }
}

}  // namespace stamo::service::detail
