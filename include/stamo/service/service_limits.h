#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace stamo::service {

/// What one plan request may ask of the service (plain struct; `stamo serve`
/// flags and --config keys of the same names). Each is checked before the
/// work it protects; a violation is answered STATUS_INVALID_REQUEST with a
/// message naming the limit. docs/service.md lists them.
struct ServiceLimits {
  /// Payload bytes of a request: image bytes + 4 x latent values + the four strings.
  size_t max_request_bytes = 16u << 20;
  /// Largest image side in pixels, read from the PNG/JPEG header before decoding
  /// (or the raw width/height). Images must also be the model's input size.
  int max_image_side = 4096;
  /// Largest options.max_waypoints (segments K of the plan; the reply has K*k actions).
  int max_waypoints = 256;
  /// Longest model, head, planner and search name in bytes.
  size_t max_string_bytes = 256;
  /// Largest |value| of a latent entry (the shipped models' latents lie within
  /// +-2.5): bounds the path length, and so the cost of a chord check.
  double max_latent_abs = 100.0;
  /// Service-wide maximum planning time in ms, counted from arrival: used when a
  /// request says deadline_ms = 0, and caps larger deadlines. Not a request
  /// shape limit (check_request ignores it); the server enforces it.
  double max_plan_ms = 5000.0;
  /// Work cap of one request's latent path search, in manifold point checks (straight line,
  /// roadmap joins and shortcuts, OMPL state and motion checks): the service sets it on every plan
  /// (PlanOptions::max_path_checks), so a search that would run on ends STATUS_NO_PATH with a
  /// message naming max_path_checks, after the same work on any machine. Not a request shape limit.
  long long max_path_checks = 250'000;

  /// Throws std::invalid_argument naming the field if a limit is out of its range
  /// (max_request_bytes 1 KiB..128 MiB, max_image_side 1..65535, max_waypoints
  /// 1..4096, max_string_bytes 1..65536, max_latent_abs and max_plan_ms finite > 0,
  /// max_path_checks 1..10^12).
  void validate() const;
};

/// `s` made safe to echo in a reply message or a log line: bytes outside
/// printable ASCII (control characters, DEL, bytes >= 0x80) become \xNN, and
/// the result is cut after `max_bytes` input bytes with "...(N bytes)"
/// appended. The result is printable ASCII only.
std::string printable(std::string_view s, size_t max_bytes = 64);

}  // namespace stamo::service
