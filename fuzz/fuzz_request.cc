// libFuzzer target: a planning request from the bytes of a DDS sample, as the service gets it.
// Cyclone's CDR reader (normalize + read, fuzz/cdr.h) -> detail::request_from_msg -> the
// service's request checks. Properties: no crash, no sanitizer report, no leak; a request that
// decodes without a wire error survives request_to_msg -> CDR -> read -> request_from_msg
// unchanged (bit for bit).
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "cdr.h"
#include "codec.h"

namespace {

using stamo::service::ImageData;
using stamo::service::PlanRequestData;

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
  const size_t payload = stamo::service::detail::request_payload_bytes(msg);
  if (payload > size) std::abort();  // counted from the sample: never more than it holds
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
  if (!wire2.read(bytes.data(), bytes.size())) std::abort();
  const stamo::service::detail::IncomingRequest in2 = stamo::service::detail::request_from_msg(wire2.msg());
  if (!in2.wire_error.empty() || in2.guid != in.guid || in2.seq != in.seq || !same_request(in.data, in2.data))
    std::abort();
  return 0;
}
