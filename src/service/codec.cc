#include "codec.h"

#include <cstdio>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "stamo/service/service_limits.h"

namespace stamo::service {

const char* to_string(ReplyStatus s) {
  switch (s) {
    case ReplyStatus::kOk: return "ok";
    case ReplyStatus::kBusy: return "busy";
    case ReplyStatus::kDeadlineExceeded: return "deadline_exceeded";
    case ReplyStatus::kInvalidRequest: return "invalid_request";
    case ReplyStatus::kNoPath: return "no_path";
    case ReplyStatus::kInternalError: return "internal_error";
    case ReplyStatus::kTimeout: return "timeout";
  }
  return "unknown";
}

std::string request_partition(const std::string& service_id) {
  if (service_id.empty() || service_id.size() > 200) {
    throw std::invalid_argument("service id must be 1..200 bytes, got " + std::to_string(service_id.size()));
  }
  for (const char ch : service_id) {
    if (ch < 0x20 || ch > 0x7e || ch == '*' || ch == '?' || ch == '[' || ch == ']' || ch == '\\') {
      throw std::invalid_argument("service id '" + printable(service_id, 64) +
                                  "' holds a character that a DDS partition name cannot (control, non-ASCII or *?[]\\)");
    }
  }
  return kRequestPartitionPrefix + service_id;
}

std::string reply_partition(uint64_t guid) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%s%016llx", kReplyPartitionPrefix, static_cast<unsigned long long>(guid));
  return buf;
}

uint64_t guid_of_reply_partition(const std::string& p) {
  const std::string prefix = kReplyPartitionPrefix;
  if (p.size() != prefix.size() + 16 || p.compare(0, prefix.size(), prefix) != 0) return 0;
  uint64_t g = 0;
  for (size_t i = prefix.size(); i < p.size(); ++i) {
    const char c = p[i];
    const int v = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (v < 0) return 0;
    g = (g << 4) | static_cast<uint64_t>(v);
  }
  return g;
}

ImageData ImageData::encoded(std::vector<uint8_t> file_bytes) {
  ImageData d;
  d.format = Format::kEncoded;
  d.bytes = std::move(file_bytes);
  return d;
}

ImageData ImageData::png(const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3) throw std::invalid_argument("ImageData::png: expected a non-empty RGB CV_8UC3 image");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<uint8_t> buf;
  if (!cv::imencode(".png", bgr, buf)) throw std::runtime_error("ImageData::png: PNG encoding failed");
  return encoded(std::move(buf));
}

ImageData ImageData::raw(const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3) throw std::invalid_argument("ImageData::raw: expected a non-empty RGB CV_8UC3 image");
  ImageData d;
  d.format = Format::kRawRgb8;
  d.width = rgb.cols;
  d.height = rgb.rows;
  d.bytes.resize(static_cast<size_t>(rgb.cols) * rgb.rows * 3);
  for (int y = 0; y < rgb.rows; ++y) {
    std::copy_n(rgb.ptr<uint8_t>(y), static_cast<size_t>(rgb.cols) * 3, d.bytes.data() + static_cast<size_t>(y) * rgb.cols * 3);
  }
  return d;
}

ImageData ImageData::from_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::invalid_argument("cannot read image file '" + path + "'");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.empty()) throw std::invalid_argument("image file '" + path + "' is empty");
  return encoded(std::move(bytes));
}

namespace detail {
namespace {

char* cstr(const std::string& s) { return const_cast<char*>(s.c_str()); }

void image_to_msg(const ImageData& img, stamo_msg_Image& out) {
  out.format = static_cast<stamo_msg_ImageFormat>(img.format);
  out.width = static_cast<uint32_t>(img.width);
  out.height = static_cast<uint32_t>(img.height);
  out.data._maximum = out.data._length = static_cast<uint32_t>(img.bytes.size());
  out.data._buffer = const_cast<uint8_t*>(img.bytes.data());
  out.data._release = false;
}

void latent_to_msg(const LatentState& z, stamo_msg_Latent& out) {
  out.tokens = static_cast<uint32_t>(z.tokens());
  out.dim = static_cast<uint32_t>(z.dim());
  out.values._maximum = out.values._length = static_cast<uint32_t>(z.size());
  out.values._buffer = const_cast<float*>(z.matrix().data());  // row-major: token after token
  out.values._release = false;
}

ImageData image_from_msg(const stamo_msg_Image& m, const char* which, std::string& err) {
  ImageData d;
  switch (raw_format(m)) {
    case stamo_msg_IMAGE_NONE: d.format = ImageData::Format::kNone; break;
    case stamo_msg_IMAGE_ENCODED: d.format = ImageData::Format::kEncoded; break;
    case stamo_msg_IMAGE_RAW_RGB8: d.format = ImageData::Format::kRawRgb8; break;
    default:
      if (err.empty()) err = std::string(which) + " image has unknown format " + std::to_string(raw_format(m));
      return d;
  }
  d.width = static_cast<int>(std::min<uint32_t>(m.width, 1u << 30));
  d.height = static_cast<int>(std::min<uint32_t>(m.height, 1u << 30));
  d.bytes.assign(m.data._buffer, m.data._buffer + m.data._length);
  return d;
}

LatentState latent_from_msg(const stamo_msg_Latent& m, const char* which, std::string& err) {
  const uint64_t n = m.values._length;
  if (n == 0) return {};
  if (m.tokens == 0 || m.dim == 0 || static_cast<uint64_t>(m.tokens) * m.dim != n) {
    if (err.empty()) {
      err = std::string(which) + " latent has " + std::to_string(n) + " values but shape " +
            std::to_string(m.tokens) + "x" + std::to_string(m.dim);
    }
    return {};
  }
  MatrixRowF mat(static_cast<Eigen::Index>(m.tokens), static_cast<Eigen::Index>(m.dim));
  std::copy_n(m.values._buffer, n, mat.data());
  return LatentState(std::move(mat));
}

}  // namespace

void request_to_msg(const PlanRequestData& req, uint64_t guid, int64_t seq, stamo_msg_PlanRequest& out) {
  out = stamo_msg_PlanRequest{};
  out.header.guid = guid;
  out.header.seq = seq;
  out.model = cstr(req.model);
  image_to_msg(req.start, out.start);
  image_to_msg(req.goal, out.goal);
  latent_to_msg(req.start_latent, out.start_latent);
  latent_to_msg(req.goal_latent, out.goal_latent);
  out.options.refine = req.options.refine;
  out.options.head = cstr(req.options.head);
  // The wire carries the names ("" = the bundle's default search); to_string's names are string
  // literals, so their data() is NUL-terminated and outlives the message.
  out.options.planner = const_cast<char*>(to_string(req.options.path_planner).data());
  out.options.search = req.options.search ? const_cast<char*>(to_string(*req.options.search).data())
                                          : const_cast<char*>("");
  out.options.max_waypoints = req.options.max_waypoints;
  out.options.min_waypoints = req.options.min_waypoints;
  out.options.deadline_ms = req.options.deadline_ms;
  out.options.seed = req.options.seed;
  out.options.return_waypoints = req.return_waypoints;
}

size_t request_payload_bytes(const stamo_msg_PlanRequest& m) {
  auto slen = [](const char* s) { return s ? std::char_traits<char>::length(s) : size_t{0}; };
  return static_cast<size_t>(m.start.data._length) + m.goal.data._length +
         sizeof(float) * (static_cast<size_t>(m.start_latent.values._length) + m.goal_latent.values._length) +
         slen(m.model) + slen(m.options.head) + slen(m.options.planner) + slen(m.options.search);
}

IncomingRequest request_from_msg(const stamo_msg_PlanRequest& m) {
  IncomingRequest in;
  in.guid = m.header.guid;
  in.seq = m.header.seq;
  in.wire_bytes = request_payload_bytes(m);
  PlanRequestData& d = in.data;
  d.model = m.model ? m.model : "";
  d.start = image_from_msg(m.start, "start", in.wire_error);
  d.goal = image_from_msg(m.goal, "goal", in.wire_error);
  d.start_latent = latent_from_msg(m.start_latent, "start", in.wire_error);
  d.goal_latent = latent_from_msg(m.goal_latent, "goal", in.wire_error);
  d.options.refine = m.options.refine;
  d.options.head = m.options.head ? m.options.head : "";
  // "" = the default path planner and the bundle's default search (the IDL's promise). Another
  // name is refused here with the reason the planner gave before the names were parsed at the
  // boundary (the reply: invalid_request, the parse_* message).
  try {
    if (m.options.planner && *m.options.planner) d.options.path_planner = parse_path_planner(m.options.planner);
    if (m.options.search && *m.options.search) d.options.search = parse_plan_search(m.options.search);
  } catch (const std::invalid_argument& e) {
    if (in.wire_error.empty()) in.wire_error = e.what();
  }
  d.options.max_waypoints = m.options.max_waypoints;
  d.options.min_waypoints = m.options.min_waypoints;
  d.options.deadline_ms = m.options.deadline_ms;
  d.options.seed = m.options.seed;
  d.return_waypoints = m.options.return_waypoints;
  return in;
}

void WireReply::to_msg(stamo_msg_PlanReply& out) const {
  out = stamo_msg_PlanReply{};
  out.header.guid = guid;
  out.header.seq = seq;
  out.status = static_cast<stamo_msg_Status>(status);
  out.message = cstr(message);
  out.rows = rows;
  out.cols = cols;
  out.chunk = chunk;
  out.actions._maximum = out.actions._length = static_cast<uint32_t>(actions.size());
  out.actions._buffer = const_cast<double*>(actions.data());
  out.actions._release = false;
  out.waypoint_count = waypoint_count;
  out.tokens = tokens;
  out.dim = dim;
  out.waypoints._maximum = out.waypoints._length = static_cast<uint32_t>(waypoints.size());
  out.waypoints._buffer = const_cast<float*>(waypoints.data());
  out.waypoints._release = false;
  out.mode = mode == PathMode::kOmpl      ? stamo_msg_PATH_OMPL
             : mode == PathMode::kRoadmap ? stamo_msg_PATH_ROADMAP
                                          : stamo_msg_PATH_STRAIGHT;
  out.confidence = confidence;
  out.timings = timings;
  out.model_hash = cstr(model_hash);
  out.service_id = cstr(service_id);
}

void WireReply::set_result(const PlanResult& r, bool with_waypoints) {
  rows = static_cast<uint32_t>(r.actions.rows());
  cols = static_cast<uint32_t>(r.actions.cols());
  chunk = static_cast<uint32_t>(r.chunk);
  actions.resize(static_cast<size_t>(rows) * cols);
  for (uint32_t i = 0; i < rows; ++i)
    for (uint32_t j = 0; j < cols; ++j) actions[static_cast<size_t>(i) * cols + j] = r.actions(i, j);
  waypoints.clear();
  waypoint_count = tokens = dim = 0;
  if (with_waypoints && !r.waypoints.empty()) {
    waypoint_count = static_cast<uint32_t>(r.waypoints.size());
    tokens = static_cast<uint32_t>(r.waypoints.front().tokens());
    dim = static_cast<uint32_t>(r.waypoints.front().dim());
    waypoints.reserve(static_cast<size_t>(waypoint_count) * tokens * dim);
    for (const LatentState& w : r.waypoints) {
      const float* p = w.matrix().data();
      waypoints.insert(waypoints.end(), p, p + w.size());
    }
  }
  mode = r.mode;
  confidence = r.confidence;
  timings.encode_ms = r.timings.encode_ms;
  timings.path_ms = r.timings.path_ms;
  timings.head_ms = r.timings.head_ms;
  timings.refine_ms = r.timings.refine_ms;
  timings.plan_ms = r.timings.total_ms;
}

PlanReplyData reply_from_msg(const stamo_msg_PlanReply& m) {
  PlanReplyData d;
  d.guid = m.header.guid;
  d.seq = m.header.seq;
  const int32_t st = raw_enum(m.status);
  d.status = (st >= 0 && st <= 5) ? static_cast<ReplyStatus>(st) : ReplyStatus::kInternalError;
  d.message = m.message ? m.message : "";
  PlanResult& r = d.result;
  switch (d.status) {
    case ReplyStatus::kOk: r.status = PlanStatus::kOk; break;
    case ReplyStatus::kDeadlineExceeded: r.status = PlanStatus::kDeadlineExceeded; break;
    case ReplyStatus::kNoPath: r.status = PlanStatus::kNoPath; break;
    default: r.status = PlanStatus::kInvalidInput; break;
  }
  r.message = d.message;
  if (static_cast<uint64_t>(m.rows) * m.cols == m.actions._length) {
    r.actions.resize(m.rows, m.cols);
    for (uint32_t i = 0; i < m.rows; ++i)
      for (uint32_t j = 0; j < m.cols; ++j) r.actions(i, j) = m.actions._buffer[static_cast<size_t>(i) * m.cols + j];
  }
  r.chunk = static_cast<int>(m.chunk);
  const uint64_t per = static_cast<uint64_t>(m.tokens) * m.dim;
  if (per > 0 && per * m.waypoint_count == m.waypoints._length) {
    for (uint32_t w = 0; w < m.waypoint_count; ++w) {
      MatrixRowF mat(static_cast<Eigen::Index>(m.tokens), static_cast<Eigen::Index>(m.dim));
      std::copy_n(m.waypoints._buffer + w * per, per, mat.data());
      r.waypoints.emplace_back(std::move(mat));
    }
  }
  const int32_t mode = raw_enum(m.mode);
  r.mode = mode == stamo_msg_PATH_OMPL      ? PathMode::kOmpl
           : mode == stamo_msg_PATH_ROADMAP ? PathMode::kRoadmap
                                              : PathMode::kStraight;
  r.confidence = m.confidence;
  r.timings.encode_ms = m.timings.encode_ms;
  r.timings.path_ms = m.timings.path_ms;
  r.timings.head_ms = m.timings.head_ms;
  r.timings.refine_ms = m.timings.refine_ms;
  r.timings.total_ms = m.timings.plan_ms;
  d.queue_ms = m.timings.queue_ms;
  d.decode_ms = m.timings.decode_ms;
  d.service_ms = m.timings.service_ms;
  d.model_hash = m.model_hash ? m.model_hash : "";
  d.service_id = m.service_id ? m.service_id : "";
  return d;
}

}  // namespace detail
}  // namespace stamo::service
