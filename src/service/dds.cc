#include "stamo/service/dds.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <regex>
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

// Partitions, publishers and subscribers, domains with extra configuration.

Qos& Qos::partition(const std::string& name) {
  dds_qset_partition1(q_, name.c_str());
  return *this;
}

int default_domain_id() {
  const char* env = std::getenv("CYCLONEDDS_URI");
  if (!env || !*env) return 0;
  std::string cfg = env;
  if (cfg.find('<') == std::string::npos) {
    // A file name (file://PATH or PATH; the first of a comma-separated list).
    std::string path = cfg.substr(0, cfg.find(','));
    if (path.rfind("file://", 0) == 0) path = path.substr(7);
    std::ifstream f(path);
    cfg.assign(1 << 20, '\0');
    f.read(cfg.data(), static_cast<std::streamsize>(cfg.size()));
    cfg.resize(static_cast<size_t>(std::max<std::streamsize>(0, f.gcount())));
  }
  static const std::regex attr(R"re(<Domain\s[^>]*id\s*=\s*"(\d+)")re");
  static const std::regex elem(R"re(<Id>\s*(\d+)\s*</Id>)re");
  std::smatch m;
  if (std::regex_search(cfg, m, attr) || std::regex_search(cfg, m, elem)) {
    try {
      return std::stoi(m[1].str());
    } catch (const std::exception&) {
    }
  }
  return 0;
}

Entity make_domain(int domain, const std::string& xml_fragment) {
  const int id = domain < 0 ? default_domain_id() : domain;
  const char* env = std::getenv("CYCLONEDDS_URI");
  std::string cfg = env && *env ? std::string(env) + "," + xml_fragment : xml_fragment;
  const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(id), cfg.c_str());
  if (d == DDS_RETCODE_PRECONDITION_NOT_MET) return Entity();
  if (d < 0) {
    throw std::runtime_error("dds_create_domain(" + std::to_string(id) + "): " + dds_strretcode(d) +
                             " (check CYCLONEDDS_URI)");
  }
  return Entity(d, "dds_create_domain");
}

void set_log_verbosity(int verbosity) {
  dds_set_log_mask(verbosity >= 1 ? DDS_LOG_MASK : (DDS_LC_FATAL | DDS_LC_ERROR));
}

Entity make_publisher(const Entity& participant, const Qos& qos) {
  return Entity(dds_create_publisher(participant.get(), qos.get(), nullptr), "dds_create_publisher");
}

Entity make_subscriber(const Entity& participant, const Qos& qos) {
  return Entity(dds_create_subscriber(participant.get(), qos.get(), nullptr), "dds_create_subscriber");
}

}  // namespace stamo::service::dds
