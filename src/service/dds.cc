#include "stamo/service/dds.h"

#include <stdexcept>

namespace stamo::service::dds {

dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0) {
    throw std::runtime_error(std::string(what) + ": " + dds_strretcode(rc));
  }
  return rc;
}

Entity::Entity(dds_entity_t handle, const char* what) : h_(check(handle, what)) {}

Entity& Entity::operator=(Entity&& o) noexcept {
  if (this != &o) {
    reset();
    h_ = o.h_;
    o.h_ = 0;
  }
  return *this;
}

void Entity::reset() {
  if (h_ > 0) {
    dds_delete(h_);
  }
  h_ = 0;
}

Qos& Qos::reliable(std::chrono::milliseconds max_blocking) {
  dds_qset_reliability(q_, DDS_RELIABILITY_RELIABLE, DDS_MSECS(max_blocking.count()));
  return *this;
}
Qos& Qos::best_effort() {
  dds_qset_reliability(q_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}
Qos& Qos::keep_last(int depth) {
  if (depth < 1) throw std::invalid_argument("history depth must be >= 1, got " + std::to_string(depth));
  dds_qset_history(q_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}
Qos& Qos::keep_all() {
  dds_qset_history(q_, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  return *this;
}
Qos& Qos::volatile_durability() {
  dds_qset_durability(q_, DDS_DURABILITY_VOLATILE);
  return *this;
}
Qos& Qos::transient_local() {
  dds_qset_durability(q_, DDS_DURABILITY_TRANSIENT_LOCAL);
  return *this;
}

Entity make_participant(int domain, const SecurityOptions* security) {
  const dds_domainid_t id = domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(domain);
  if (security && security->enabled()) {
    Qos q;
    for (const auto& [name, value] : security_properties(*security)) dds_qset_prop(q.get(), name.c_str(), value.c_str());
    dds_entity_t p = dds_create_participant(id, q.get(), nullptr);
    if (p < 0) {
      throw std::runtime_error("dds_create_participant(domain " + std::to_string(domain) + ") with the DDS security "
                               "identity '" + security->dir + "': " + dds_strretcode(p) +
                               " (the plugins refused the credentials; Cyclone's log line above says why)");
    }
    return Entity(p, "dds_create_participant");
  }
  dds_entity_t p = dds_create_participant(id, nullptr, nullptr);
  if (p < 0) {
    throw std::runtime_error("dds_create_participant(domain " + std::to_string(domain) +
                             "): " + dds_strretcode(p) + " (check CYCLONEDDS_URI)");
  }
  return Entity(p, "dds_create_participant");
}

Entity make_topic(const Entity& participant, const dds_topic_descriptor_t* desc,
                  const std::string& name, const Qos* qos) {
  dds_entity_t t = dds_create_topic(participant.get(), desc, name.c_str(),
                                    qos ? qos->get() : nullptr, nullptr);
  if (t == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) {
    throw std::runtime_error("dds_create_topic(" + name + "): " + dds_strretcode(t) +
                             " (this DDS security identity's permissions grant no access to the topic)");
  }
  if (t < 0) {
    throw std::runtime_error("dds_create_topic(" + name + "): " + dds_strretcode(t));
  }
  return Entity(t, "dds_create_topic");
}

Entity make_reader(const Entity& participant, const Entity& topic, const Qos& qos) {
  return Entity(dds_create_reader(participant.get(), topic.get(), qos.get(), nullptr),
                "dds_create_reader");
}

Entity make_writer(const Entity& participant, const Entity& topic, const Qos& qos) {
  return Entity(dds_create_writer(participant.get(), topic.get(), qos.get(), nullptr),
                "dds_create_writer");
}

uint32_t matched_readers(const Entity& writer) {
  dds_publication_matched_status_t st{};
  check(dds_get_publication_matched_status(writer.get(), &st), "dds_get_publication_matched_status");
  return st.current_count;
}

uint32_t matched_writers(const Entity& reader) {
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(reader.get(), &st), "dds_get_subscription_matched_status");
  return st.current_count;
}

WaitSet::WaitSet(const Entity& participant)
    : guard_(dds_create_guardcondition(participant.get()), "dds_create_guardcondition"),
      ws_(dds_create_waitset(participant.get()), "dds_create_waitset") {
  check(dds_waitset_attach(ws_.get(), guard_.get(), kWakeArg), "dds_waitset_attach");
}

void WaitSet::attach(const Entity& condition, intptr_t arg) {
  check(dds_waitset_attach(ws_.get(), condition.get(), arg), "dds_waitset_attach");
}

int WaitSet::wait(std::chrono::nanoseconds timeout) {
  return check(dds_waitset_wait(ws_.get(), nullptr, 0, timeout.count()), "dds_waitset_wait");
}

void WaitSet::wake() { dds_set_guardcondition(guard_.get(), true); }
void WaitSet::clear_wake() { dds_set_guardcondition(guard_.get(), false); }

}  // namespace stamo::service::dds
