#pragma once

// RAII C++ over the Cyclone DDS C API (0.10): every entity is deleted when its
// owner goes out of scope; failures throw std::runtime_error naming the call
// and Cyclone's error string. Only what the planning service needs.

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "stamo/service/security.h"

namespace stamo::service::dds {

/// Throws std::runtime_error("<what>: <dds error>") when `rc` < 0; returns rc.
dds_return_t check(dds_return_t rc, const char* what);

/// Owns one dds_entity_t (participant, topic, reader, writer, condition,
/// waitset); move-only. Deleting a participant deletes its children, so a
/// child Entity must be destroyed before (or together with) its participant.
class Entity {
 public:
  Entity() = default;
  /// Takes ownership of `handle`; throws if it is a negative (error) code.
  Entity(dds_entity_t handle, const char* what);
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : h_(o.h_) { o.h_ = 0; }
  Entity& operator=(Entity&& o) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const { return h_; }
  explicit operator bool() const { return h_ > 0; }
  /// Deletes the entity now (idempotent).
  void reset();
  /// Gives up ownership without deleting the entity; returns its handle.
  dds_entity_t release() {
    const dds_entity_t h = h_;
    h_ = 0;
    return h;
  }

 private:
  dds_entity_t h_ = 0;
};

/// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : q_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(q_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return q_; }

  Qos& reliable(std::chrono::milliseconds max_blocking = std::chrono::milliseconds(100));
  Qos& best_effort();
  Qos& keep_last(int depth);
  Qos& keep_all();
  Qos& volatile_durability();
  Qos& transient_local();
  /// The partition QoS (of a publisher or subscriber): exactly `name`.
  Qos& partition(const std::string& name);

 private:
  dds_qos_t* q_;
};

/// A domain participant on `domain` (-1: DDS_DOMAIN_DEFAULT, i.e. the
/// CYCLONEDDS_URI configuration's id). With `security` enabled, the
/// participant authenticates, is access-controlled and encrypts with that
/// identity (security.h); its files are checked first (std::runtime_error
/// naming a bad file), and a participant the plugins refuse throws.
Entity make_participant(int domain, const SecurityOptions* security = nullptr);
/// A topic of the generated type `desc`.
Entity make_topic(const Entity& participant, const dds_topic_descriptor_t* desc,
                  const std::string& name, const Qos* qos = nullptr);
/// A reader / writer of `topic` under `parent`: a participant (implicit
/// subscriber / publisher in the default partition) or a subscriber / publisher.
Entity make_reader(const Entity& parent, const Entity& topic, const Qos& qos);
Entity make_writer(const Entity& parent, const Entity& topic, const Qos& qos);

/// Number of currently matched remote readers of `writer`.
uint32_t matched_readers(const Entity& writer);
/// Number of currently matched remote writers of `reader`.
uint32_t matched_writers(const Entity& reader);

/// A waitset with a guard condition that another thread can trigger to wake
/// it (used for shutdown), plus any number of attached conditions.
class WaitSet {
 public:
  explicit WaitSet(const Entity& participant);
  /// Attaches `condition` (owned by the caller) with `arg` returned by wait().
  void attach(const Entity& condition, intptr_t arg);
  /// Blocks until a condition triggers or `timeout`; returns how many did.
  int wait(std::chrono::nanoseconds timeout);
  /// Wakes wait() (thread-safe); it stays triggered until clear_wake().
  void wake();
  void clear_wake();
  /// The argument attached with the guard condition.
  static constexpr intptr_t kWakeArg = -1;

 private:
  Entity guard_;
  Entity ws_;
};

/// Creates domain `domain` in this process with the CYCLONEDDS_URI
/// configuration followed by `xml_fragment` (a `<CycloneDDS>...</CycloneDDS>`
/// element whose settings override the environment's), so that participants
/// made afterwards with make_participant(domain) use it; -1 means the
/// environment's default domain id (default_domain_id()). Returns an empty
/// Entity if the domain already exists in this process (its configuration
/// cannot change then); throws std::runtime_error on other failures. Deleting
/// the returned Entity deletes the domain and every participant in it.
Entity make_domain(int domain, const std::string& xml_fragment);
/// The domain id DDS_DOMAIN_DEFAULT stands for: the `<Domain id="N">` (or
/// `<Id>N</Id>`) of the CYCLONEDDS_URI configuration (inline XML or
/// file://FILE), else 0.
int default_domain_id();

/// What Cyclone DDS itself writes on standard error, for the whole process:
/// `verbosity` 0 keeps its errors only (e.g. a refused security identity);
/// >= 1 also its warnings and informational lines (e.g. "selected interface
/// \"lo\" is not multicast-capable"). Categories a CYCLONEDDS_URI asks for in
/// `<Tracing><Verbosity>` are still written. Takes effect for domains created
/// afterwards: call it before the first participant.
void set_log_verbosity(int verbosity);

/// A publisher / subscriber of `participant` with `qos` (e.g. a partition).
Entity make_publisher(const Entity& participant, const Qos& qos);
Entity make_subscriber(const Entity& participant, const Qos& qos);

}  // namespace stamo::service::dds
