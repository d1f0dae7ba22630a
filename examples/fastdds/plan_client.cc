// A client of the StaMo planning service written against eProsima Fast DDS
// 2.x only, with the types fastddsgen generates from idl/plan.idl: the proof
// that `stamo serve` (Cyclone DDS) speaks plain DDS to another vendor.
//
//   fastdds_plan_client MODEL START.png GOAL.png [DOMAIN] [--planner P] [--head H]
//                       [--search S] [--seed N] [--max-waypoints K] [--no-refine]
//
// Prints the reply as one JSON object on stdout (status, message, rows, cols,
// chunk, actions with 17 significant digits, mode, confidence, model_hash,
// service_id). Exit 0 on STATUS_OK, 2 on STATUS_INVALID_REQUEST or bad
// arguments, 1 otherwise (no service, timeout, other statuses).
//
// Discovery on loopback: load examples/fastdds/profile.xml
// (FASTRTPS_DEFAULT_PROFILES_FILE=examples/fastdds/profile.xml; docs/service.md,
// "Other DDS vendors").
//
// Protocol (docs/service.md): write a PlanRequest on "rq/stamo/planRequest"
// in the default partition with a header {guid, seq}; the service writes one
// PlanReply with the same header on "rr/stamo/planReply", only in the
// partition "stamo.reply.<guid as 16 lowercase hex digits>", so this client's
// reply subscriber is in that partition. Reliable, volatile, keep-last 64 on
// both. Wait until both ends are matched, then re-send the same request until
// its reply arrives (the service plans a repeated header once).
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "planPubSubTypes.h"

namespace fd = eprosima::fastdds::dds;

namespace {

std::vector<uint8_t> read_file(const char* path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return {};
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// JSON string with the characters JSON requires escaped.
std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

const char* status_name(stamo::msg::Status s) {
  switch (s) {
    case stamo::msg::STATUS_OK: return "ok";
    case stamo::msg::STATUS_BUSY: return "busy";
    case stamo::msg::STATUS_DEADLINE_EXCEEDED: return "deadline_exceeded";
    case stamo::msg::STATUS_INVALID_REQUEST: return "invalid_request";
    case stamo::msg::STATUS_NO_PATH: return "no_path";
    default: return "internal_error";
  }
}

const char* mode_name(stamo::msg::PathMode m) {
  switch (m) {
    case stamo::msg::PATH_OMPL: return "ompl";
    case stamo::msg::PATH_ROADMAP: return "roadmap";
    default: return "straight";
  }
}

void print_reply(const stamo::msg::PlanReply& r) {
  std::printf("{\"status\": \"%s\", \"message\": %s, \"rows\": %u, \"cols\": %u, \"chunk\": %u, \"actions\": [",
              status_name(r.status()), json_string(r.message()).c_str(), r.rows(), r.cols(), r.chunk());
  const auto& a = r.actions();
  for (uint32_t i = 0; i < r.rows() && static_cast<size_t>(i + 1) * r.cols() <= a.size(); ++i) {
    std::printf("%s[", i ? ", " : "");
    for (uint32_t j = 0; j < r.cols(); ++j) std::printf("%s%.17g", j ? ", " : "", a[static_cast<size_t>(i) * r.cols() + j]);
    std::printf("]");
  }
  std::printf("], \"mode\": \"%s\", \"confidence\": %.17g, \"model_hash\": %s, \"service_id\": %s}\n",
              mode_name(r.mode()), r.confidence(), json_string(r.model_hash()).c_str(),
              json_string(r.service_id()).c_str());
}

int usage(const char* argv0) {
  std::fprintf(stderr,
               "usage: %s MODEL START.png GOAL.png [DOMAIN] [--planner P] [--head H] [--search S] [--seed N] "
               "[--max-waypoints K] [--no-refine]\n",
               argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> pos;
  std::string planner, head, search;  // "" = the defaults (idl/plan.idl)
  unsigned long long seed = 1;
  long max_waypoints = 8;
  bool refine = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--help" || a == "-h") {
      usage(argv[0]);
      return 0;
    } else if (a == "--no-refine") {
      refine = false;
    } else if (a == "--planner" || a == "--head" || a == "--search" || a == "--seed" || a == "--max-waypoints") {
      if (!(v = value())) return usage(argv[0]);
      if (a == "--planner") planner = v;
      if (a == "--head") head = v;
      if (a == "--search") search = v;
      if (a == "--seed") seed = std::strtoull(v, nullptr, 10);
      if (a == "--max-waypoints") max_waypoints = std::strtol(v, nullptr, 10);
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return usage(argv[0]);
    } else {
      pos.push_back(a);
    }
  }
  if (pos.size() < 3 || pos.size() > 4) return usage(argv[0]);
  const fd::DomainId_t domain = pos.size() > 3 ? static_cast<fd::DomainId_t>(std::stoul(pos[3])) : 0;
  const std::vector<uint8_t> start = read_file(pos[1].c_str()), goal = read_file(pos[2].c_str());
  if (start.empty() || goal.empty()) {
    std::fprintf(stderr, "cannot read %s\n", start.empty() ? pos[1].c_str() : pos[2].c_str());
    return 2;
  }

  auto* factory = fd::DomainParticipantFactory::get_instance();
  fd::DomainParticipant* participant = factory->create_participant(domain, fd::PARTICIPANT_QOS_DEFAULT);
  if (!participant) {
    std::fprintf(stderr, "create_participant(domain %u) failed\n", static_cast<unsigned>(domain));
    return 1;
  }
  fd::TypeSupport rq_type(new stamo::msg::PlanRequestPubSubType());
  fd::TypeSupport rr_type(new stamo::msg::PlanReplyPubSubType());
  rq_type.register_type(participant);  // type names "stamo::msg::PlanRequest" / "stamo::msg::PlanReply"
  rr_type.register_type(participant);
  fd::Topic* rq = participant->create_topic("rq/stamo/planRequest", rq_type.get_type_name(), fd::TOPIC_QOS_DEFAULT);
  fd::Topic* rr = participant->create_topic("rr/stamo/planReply", rr_type.get_type_name(), fd::TOPIC_QOS_DEFAULT);

  // The IDL's bounds are large (64 MiB images, 96 MiB of reply sequences): allocate payloads
  // by their actual size, never preallocated at the bound.
  const auto memory = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  fd::Publisher* pub = participant->create_publisher(fd::PUBLISHER_QOS_DEFAULT);  // default partition
  fd::DataWriterQos wq = fd::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fd::RELIABLE_RELIABILITY_QOS;
  wq.durability().kind = fd::VOLATILE_DURABILITY_QOS;
  wq.history().kind = fd::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 64;
  wq.endpoint().history_memory_policy = memory;
  fd::DataWriter* writer = pub->create_datawriter(rq, wq);

  // This client's identity (not 0) and its reply partition.
  std::random_device rd;
  uint64_t guid = 0;
  while (guid == 0) guid = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  char partition[40];
  std::snprintf(partition, sizeof partition, "stamo.reply.%016llx", static_cast<unsigned long long>(guid));
  fd::SubscriberQos sq = fd::SUBSCRIBER_QOS_DEFAULT;
  sq.partition().push_back(partition);
  fd::Subscriber* sub = participant->create_subscriber(sq);
  fd::DataReaderQos rqos = fd::DATAREADER_QOS_DEFAULT;
  rqos.reliability().kind = fd::RELIABLE_RELIABILITY_QOS;
  rqos.durability().kind = fd::VOLATILE_DURABILITY_QOS;
  rqos.history().kind = fd::KEEP_LAST_HISTORY_QOS;
  rqos.history().depth = 64;
  rqos.endpoint().history_memory_policy = memory;
  fd::DataReader* reader = sub->create_datareader(rr, rqos);
  if (!rq || !rr || !pub || !writer || !sub || !reader) {
    std::fprintf(stderr, "creating the DDS entities failed\n");
    factory->delete_participant(participant);
    return 1;
  }

  // Wait (up to 20 s) until a service matches both ends.
  bool matched = false;
  for (int i = 0; i < 2000 && !matched; ++i) {
    fd::PublicationMatchedStatus pm;
    fd::SubscriptionMatchedStatus sm;
    writer->get_publication_matched_status(pm);
    reader->get_subscription_matched_status(sm);
    matched = pm.current_count > 0 && sm.current_count > 0;
    if (!matched) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  int rc = 1;
  if (!matched) {
    std::fprintf(stderr, "no planning service on domain %u (discovery: examples/fastdds/profile.xml)\n",
                 static_cast<unsigned>(domain));
  } else {
    stamo::msg::PlanRequest req;
    req.header().guid(guid);
    req.header().seq(1);
    req.model(pos[0]);
    req.start().format(stamo::msg::IMAGE_ENCODED);
    req.start().data(start);
    req.goal().format(stamo::msg::IMAGE_ENCODED);
    req.goal().data(goal);
    req.options().refine(refine);
    req.options().head(head);
    req.options().planner(planner);
    req.options().search(search);
    req.options().max_waypoints(max_waypoints);
    req.options().min_waypoints(1);
    req.options().deadline_ms(0);  // the service's maximum planning time
    req.options().seed(seed);
    req.options().return_waypoints(false);
    bool answered = false;
    for (int attempt = 0; attempt < 60 && !answered; ++attempt) {
      writer->write(&req);  // the same header every time
      for (int poll = 0; poll < 50 && !answered; ++poll) {
        stamo::msg::PlanReply r;
        fd::SampleInfo info;
        while (!answered && reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
          if (!info.valid_data || r.header().guid() != guid || r.header().seq() != 1) continue;
          answered = true;
          print_reply(r);
          rc = r.status() == stamo::msg::STATUS_OK ? 0 : r.status() == stamo::msg::STATUS_INVALID_REQUEST ? 2 : 1;
        }
        if (!answered) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    if (!answered) std::fprintf(stderr, "no reply within 30 s\n");
  }
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return rc;
}
