#pragma once

// C++ values of the DDS planning messages (idl/plan.idl). The service and the
// client library convert them to and from the generated C types; users of
// PlanClient only see these.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "stamo/latent/latent_state.h"
#include "stamo/models/plan.h"

namespace stamo::service {

/// DDS topic names (ROS 2 service naming) and their QoS: reliable, volatile,
/// keep-last kHistoryDepth on both ends of both topics (per client on the
/// reply topic, whose type is keyed by header.guid).
inline constexpr const char* kRequestTopic = "rq/stamo/planRequest";
inline constexpr const char* kReplyTopic = "rr/stamo/planReply";
/// Reliable, transient-local, keep-last 1 per service (keyed by service_id).
inline constexpr const char* kStatusTopic = "stamo/serviceStatus";
inline constexpr int kHistoryDepth = 64;

/// Replies to the client whose request headers carry `guid` are written only
/// in the DDS partition kReplyPartitionPrefix + 16 lowercase hex digits of the
/// guid; a client's reply reader must be in that partition (its subscriber's
/// partition QoS) to receive them, and receives no other client's replies.
/// Requests are written in a replica's request partition (below), or, by
/// clients that do not read the status topic, in the default partition.
inline constexpr const char* kReplyPartitionPrefix = "stamo.reply.";
/// A service reads the requests addressed to it in the partition
/// kRequestPartitionPrefix + its service id (announced in its ServiceStatus).
inline constexpr const char* kRequestPartitionPrefix = "stamo.request.";
/// "stamo.request.<service_id>". Throws std::invalid_argument if the id is
/// empty, over 200 bytes, or holds a character outside printable ASCII or one
/// of the partition wildcards `*?[]\`.
std::string request_partition(const std::string& service_id);
/// "stamo.reply.00000000000002a7" for guid 0x2a7.
std::string reply_partition(uint64_t guid);
/// The guid named by a reply partition, or 0 if `partition` is not one
/// (exactly the prefix and 16 lowercase hex digits, guid not 0).
uint64_t guid_of_reply_partition(const std::string& partition);

/// Status of a reply (the IDL's Status enum), plus kTimeout, which only the
/// client produces when no reply arrived in time.
enum class ReplyStatus {
  kOk = 0,
  kBusy = 1,
  kDeadlineExceeded = 2,
  kInvalidRequest = 3,
  kNoPath = 4,
  kInternalError = 5,
  kTimeout = 100,
};
/// "ok", "busy", "deadline_exceeded", "invalid_request", "no_path", "internal_error", "timeout".
const char* to_string(ReplyStatus s);

/// An image on the wire: encoded file bytes (PNG/JPEG) or raw RGB8 pixels.
struct ImageData {
  enum class Format { kNone = 0, kEncoded = 1, kRawRgb8 = 2 };
  Format format = Format::kNone;
  int width = 0, height = 0;  ///< raw only
  std::vector<uint8_t> bytes;

  /// PNG/JPEG bytes as read from a file.
  static ImageData encoded(std::vector<uint8_t> file_bytes);
  /// PNG-encodes an RGB CV_8UC3 image.
  static ImageData png(const cv::Mat& rgb);
  /// Raw pixels of an RGB CV_8UC3 image.
  static ImageData raw(const cv::Mat& rgb);
  /// Reads a PNG/JPEG file's bytes; throws std::invalid_argument naming it.
  static ImageData from_file(const std::string& path);
};

/// A plan request. Give both images or both latents.
struct PlanRequestData {
  std::string model;
  ImageData start, goal;
  LatentState start_latent, goal_latent;
  PlanOptions options;
  bool return_waypoints = true;
};

/// A reply as the client sees it.
struct PlanReplyData {
  uint64_t guid = 0;
  int64_t seq = 0;
  ReplyStatus status = ReplyStatus::kTimeout;
  std::string message;
  /// actions, chunk, waypoints (empty unless requested), mode, confidence and
  /// the planner's timings; result.status mirrors `status` where it can.
  PlanResult result;
  double queue_ms = 0, decode_ms = 0, service_ms = 0;
  std::string model_hash;
  std::string service_id;
  double round_trip_ms = 0;  ///< measured by the client
  explicit operator bool() const { return status == ReplyStatus::kOk; }
};

}  // namespace stamo::service
