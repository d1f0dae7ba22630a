// libFuzzer target: a planning request from the bytes of a DDS sample, as the service gets it.
// Cyclone's CDR reader (normalize + read, fuzz/cdr.h) -> detail::check_request (the limits,
// with and without a model, default and tight limits) and request_digest -> request_from_msg.
// Properties: no crash, no sanitizer report, no leak; check_request never throws and its
// message is one printable line of at most 1 KiB; a request that decodes without a wire error
// survives request_to_msg -> CDR -> read -> request_from_msg unchanged (bit for bit); a sample
// written back with Cyclone's writer reads back with the same request_digest.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "cdr.h"
#include "codec.h"
#include "request_limits.h"

namespace {

using stamo::service::ImageData;
using stamo::service::PlanRequestData;

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "fuzz_request: %s\n", what.c_str());
  std::abort();
}

/// Aborts unless `msg` is "" or one line of printable ASCII of at most 1 KiB.
void check_message(const std::string& msg) {
  if (msg.size() > 1024) fail("check_request message of " + std::to_string(msg.size()) + " bytes");
  for (unsigned char c : msg)
    if (c < 0x20 || c > 0x7e) fail("check_request message with byte " + std::to_string(c) + ": " + msg);
}

const stamo::service::ModelDescription& model() {
  static const stamo::service::ModelDescription m = [] {
    stamo::service::ModelDescription d;
    d.name = "reach";
    d.width = d.height = 64;
    d.tokens = 2;
    d.dim = 32;
    return d;
  }();
  return m;
}

const stamo::service::ServiceLimits& tight_limits() {
  static const stamo::service::ServiceLimits l = [] {
    stamo::service::ServiceLimits t;
    t.max_request_bytes = 2048;
    t.max_image_side = 16;
    t.max_waypoints = 4;
    t.max_string_bytes = 8;
    t.max_latent_abs = 1.5;
    return t;
  }();
  return l;
}

/// The wire fields of two requests that differ (diagnostics of a failed round trip).
std::string wire_diff(const stamo_msg_PlanRequest& a, const stamo_msg_PlanRequest& b) {
  std::string d;
  auto str = [&](const char* x, const char* y, const char* what) {
    if (std::string(x ? x : "") != std::string(y ? y : "")) d += std::string(" ") + what;
  };
  auto img = [&](const stamo_msg_Image& x, const stamo_msg_Image& y, const char* what) {
    if (x.format != y.format || x.width != y.width || x.height != y.height || x.data._length != y.data._length)
      d += std::string(" ") + what + "(" + std::to_string(x.format) + "," + std::to_string(x.width) + "x" +
           std::to_string(x.height) + "," + std::to_string(x.data._length) + " vs " + std::to_string(y.format) + "," +
           std::to_string(y.width) + "x" + std::to_string(y.height) + "," + std::to_string(y.data._length) + ")";
  };
  auto lat = [&](const stamo_msg_Latent& x, const stamo_msg_Latent& y, const char* what) {
    if (x.tokens != y.tokens || x.dim != y.dim || x.values._length != y.values._length)
      d += std::string(" ") + what + "(" + std::to_string(x.tokens) + "x" + std::to_string(x.dim) + "," +
           std::to_string(x.values._length) + " vs " + std::to_string(y.tokens) + "x" + std::to_string(y.dim) + "," +
           std::to_string(y.values._length) + ")";
  };
  str(a.model, b.model, "model");
  img(a.start, b.start, "start");
  img(a.goal, b.goal, "goal");
  lat(a.start_latent, b.start_latent, "start_latent");
  lat(a.goal_latent, b.goal_latent, "goal_latent");
  str(a.options.head, b.options.head, "head");
  str(a.options.planner, b.options.planner, "planner");
  str(a.options.search, b.options.search, "search");
  if (a.options.refine != b.options.refine || a.options.return_waypoints != b.options.return_waypoints ||
      a.options.max_waypoints != b.options.max_waypoints || a.options.min_waypoints != b.options.min_waypoints ||
      a.options.seed != b.options.seed || std::memcmp(&a.options.deadline_ms, &b.options.deadline_ms, 8) != 0)
    d += " options";
  return d.empty() ? " (no field differs)" : d;
}

bool same_bits(const void* a, const void* b, size_t n) { return n == 0 || std::memcmp(a, b, n) == 0; }

bool same_image(const ImageData& a, const ImageData& b) {
  return a.format == b.format && a.width == b.width && a.height == b.height && a.bytes == b.bytes;
}

bool same_latent(const stamo::LatentState& a, const stamo::LatentState& b) {
  return a.tokens() == b.tokens() && a.dim() == b.dim() &&
         same_bits(a.matrix().data(), b.matrix().data(), sizeof(float) * static_cast<size_t>(a.size()));
}

bool same_request(const PlanRequestData& a, const PlanRequestData& b) {
  const auto& x = a.options;
  const auto& y = b.options;
  return a.model == b.model && same_image(a.start, b.start) && same_image(a.goal, b.goal) &&
         same_latent(a.start_latent, b.start_latent) && same_latent(a.goal_latent, b.goal_latent) &&
         x.refine == y.refine && x.head == y.head && x.path_planner == y.path_planner && x.search == y.search &&
         x.max_waypoints == y.max_waypoints && x.min_waypoints == y.min_waypoints &&
         same_bits(&x.deadline_ms, &y.deadline_ms, sizeof(double)) && x.seed == y.seed &&
         a.return_waypoints == b.return_waypoints;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  stamo::fuzz::CdrRequest wire;
  if (!wire.read(data, size)) return 0;  // Cyclone drops the sample before the service sees it
  const auto& msg = wire.msg();
  const stamo::service::ServiceLimits defaults;
  check_message(stamo::service::detail::check_request(msg, defaults));
  check_message(stamo::service::detail::check_request(msg, defaults, &model()));
  check_message(stamo::service::detail::check_request(msg, tight_limits(), &model()));
  // The sample written back by Cyclone and read again is the same request (same digest).
  {
    const std::vector<uint8_t> bytes = stamo::fuzz::write_cdr(msg);
    stamo::fuzz::CdrRequest back;
    if (!back.read(bytes.data(), bytes.size())) fail("sample written by Cyclone does not read back");
    if (stamo::service::detail::request_digest(back.msg()) != stamo::service::detail::request_digest(msg))
      fail("digest changed in Cyclone's write/read round trip:" + wire_diff(msg, back.msg()));
  }
  const size_t payload = stamo::service::detail::request_payload_bytes(msg);
  if (payload > size) fail("payload bytes " + std::to_string(payload) + " > sample bytes " + std::to_string(size));
  const stamo::service::detail::IncomingRequest in = stamo::service::detail::request_from_msg(msg);
  if (!in.wire_error.empty()) return 0;
  // The C++ value goes back on the wire unchanged. Image sizes of 2^30 and more are clamped on
  // the way in (by design); such a request is not compared.
  if (msg.start.width >= (1u << 30) || msg.start.height >= (1u << 30) || msg.goal.width >= (1u << 30) ||
      msg.goal.height >= (1u << 30))
    return 0;
  stamo_msg_PlanRequest again{};
  stamo::service::detail::request_to_msg(in.data, in.guid, in.seq, again);
  const std::vector<uint8_t> bytes = stamo::fuzz::write_cdr(again);
  stamo::fuzz::CdrRequest wire2;
  if (!wire2.read(bytes.data(), bytes.size())) fail("re-encoded request does not read back");
  const stamo::service::detail::IncomingRequest in2 = stamo::service::detail::request_from_msg(wire2.msg());
  if (!in2.wire_error.empty() || in2.guid != in.guid || in2.seq != in.seq || !same_request(in.data, in2.data))
    fail("request changed in the round trip (wire error '" + in2.wire_error + "')");

  return 0;
}
