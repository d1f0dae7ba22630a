#include "request_limits.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "codec.h"
#include "stamo/service/image_header.h"

namespace stamo::service {

void ServiceLimits::validate() const {
  auto bad = [](const char* name, const std::string& v, const char* range) {
    throw std::invalid_argument(std::string("limit ") + name + " = " + v + " is not within " + range);
  };
  if (max_request_bytes < 1024 || max_request_bytes > (size_t{128} << 20)) {
    bad("max_request_bytes", std::to_string(max_request_bytes), "1024..134217728");
  }
  if (max_image_side < 1 || max_image_side > 65535) bad("max_image_side", std::to_string(max_image_side), "1..65535");
  if (max_waypoints < 1 || max_waypoints > 4096) bad("max_waypoints", std::to_string(max_waypoints), "1..4096");
  if (max_string_bytes < 1 || max_string_bytes > 65536) {
    bad("max_string_bytes", std::to_string(max_string_bytes), "1..65536");
  }
  if (!std::isfinite(max_latent_abs) || max_latent_abs <= 0) bad("max_latent_abs", std::to_string(max_latent_abs), "(0, inf)");
  if (!std::isfinite(max_plan_ms) || max_plan_ms <= 0) bad("max_plan_ms", std::to_string(max_plan_ms), "(0, inf)");
  if (max_path_checks < 1 || max_path_checks > 1'000'000'000'000LL)
    bad("max_path_checks", std::to_string(max_path_checks), "1..10^12");
}

std::string printable(std::string_view s, size_t max_bytes) {
  std::string out;
  const size_t n = std::min(s.size(), max_bytes);
  out.reserve(n + 24);
  char buf[8];
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  if (s.size() > n) out += "...(" + std::to_string(s.size()) + " bytes)";
  return out;
}

namespace detail {
namespace {

std::string size_str(uint64_t w, uint64_t h) { return std::to_string(w) + "x" + std::to_string(h); }

size_t bounded_strlen(const char* s) { return s ? std::strlen(s) : 0; }

std::string check_image(const stamo_msg_Image& img, const char* which, const ServiceLimits& lim,
                        const ModelDescription* model) {
  const std::string w = which;
  uint64_t width = 0, height = 0;
  const char* source = "";
  switch (raw_format(img)) {
    case stamo_msg_IMAGE_NONE: return w + " image is missing";
    case stamo_msg_IMAGE_ENCODED: {
      if (img.data._length == 0 || img.data._buffer == nullptr) return w + " image: no bytes";
      try {
        const ImageHeader h = read_image_header(img.data._buffer, img.data._length);
        width = h.width;
        height = h.height;
        source = h.kind == ImageKind::kPng ? " (PNG header)" : " (JPEG header)";
      } catch (const std::invalid_argument& e) {
        return w + " image: cannot decode " + std::to_string(img.data._length) + " bytes as PNG or JPEG: " + e.what();
      }
      if (width > static_cast<uint64_t>(lim.max_image_side) || height > static_cast<uint64_t>(lim.max_image_side)) {
        return w + " image is " + size_str(width, height) + source + ", larger than the limit of " +
               std::to_string(lim.max_image_side) + " (max_image_side)";
      }
      break;
    }
    case stamo_msg_IMAGE_RAW_RGB8: {
      width = img.width;
      height = img.height;
      if (width < 1 || height < 1 || width > static_cast<uint64_t>(lim.max_image_side) ||
          height > static_cast<uint64_t>(lim.max_image_side)) {
        return w + " image: raw size " + size_str(width, height) + " is not within 1.." +
               std::to_string(lim.max_image_side) + " (max_image_side)";
      }
      const uint64_t need = width * height * 3;
      if (img.data._length != need) {
        return w + " image: raw RGB8 " + size_str(width, height) + " needs " + std::to_string(need) + " bytes, got " +
               std::to_string(img.data._length);
      }
      break;
    }
    default: return w + " image has unknown format " + std::to_string(raw_format(img));
  }
  if (model && (width != static_cast<uint64_t>(model->width) || height != static_cast<uint64_t>(model->height))) {
    return w + " image is " + size_str(width, height) + " but model '" + printable(model->name) + "' expects " +
           size_str(model->width, model->height);
  }
  return "";
}

std::string check_latent(const stamo_msg_Latent& z, const char* which, const ServiceLimits& lim,
                         const ModelDescription* model) {
  const std::string w = which;
  const uint64_t n = z.values._length;
  if (n == 0) return w + " latent is missing";
  if (z.values._buffer == nullptr) return w + " latent: no values";
  if (z.tokens == 0 || z.dim == 0 || static_cast<uint64_t>(z.tokens) * z.dim != n) {
    return w + " latent has " + std::to_string(n) + " values but shape " + size_str(z.tokens, z.dim);
  }
  for (uint64_t i = 0; i < n; ++i) {
    const float v = z.values._buffer[i];
    if (!std::isfinite(v)) return w + " latent contains NaN or Inf (value " + std::to_string(i) + ")";
    if (std::fabs(static_cast<double>(v)) > lim.max_latent_abs) {
      char buf[160];
      std::snprintf(buf, sizeof buf, " latent value %g (entry %llu) is outside +-%g (max_latent_abs)", static_cast<double>(v),
                    static_cast<unsigned long long>(i), lim.max_latent_abs);
      return w + buf;
    }
  }
  if (model && (z.tokens != static_cast<uint64_t>(model->tokens) || z.dim != static_cast<uint64_t>(model->dim))) {
    return w + " latent is " + size_str(z.tokens, z.dim) + " but model '" + printable(model->name) + "' expects " +
           size_str(model->tokens, model->dim);
  }
  return "";
}

/// FNV-1a-style over 8-byte words with a final avalanche (splitmix64).
struct Digest {
  uint64_t h = 0xcbf29ce484222325ull;
  void word(uint64_t w) { h = (h ^ w) * 0x100000001b3ull; h ^= h >> 29; }
  void bytes(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    word(n);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t w;
      std::memcpy(&w, b + i, 8);
      word(w);
    }
    uint64_t tail = 0;
    if (i < n) {
      std::memcpy(&tail, b + i, n - i);
      word(tail);
    }
  }
  void str(const char* s) { bytes(s ? s : "", bounded_strlen(s)); }
  void image(const stamo_msg_Image& m) {
    word(static_cast<uint64_t>(static_cast<uint32_t>(raw_format(m))));
    word((static_cast<uint64_t>(m.width) << 32) | m.height);
    bytes(m.data._buffer, m.data._buffer ? m.data._length : 0);
  }
  void latent(const stamo_msg_Latent& m) {
    word((static_cast<uint64_t>(m.tokens) << 32) | m.dim);
    bytes(m.values._buffer, m.values._buffer ? sizeof(float) * m.values._length : 0);
  }
  uint64_t done() const {
    uint64_t z = h + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
};

}  // namespace

std::string check_request(const stamo_msg_PlanRequest& m, const ServiceLimits& lim, const ModelDescription* model) {
  const size_t bytes = request_payload_bytes(m);
  if (bytes > lim.max_request_bytes) {
    return "request payload is " + std::to_string(bytes) + " bytes, over the limit of " +
           std::to_string(lim.max_request_bytes) + " (max_request_bytes)";
  }
  for (auto [s, what] : {std::pair{m.model, "model name"}, std::pair{m.options.head, "options.head"},
                         std::pair{m.options.planner, "options.planner"}, std::pair{m.options.search, "options.search"}}) {
    const size_t len = bounded_strlen(s);
    if (len > lim.max_string_bytes) {
      return std::string(what) + " is " + std::to_string(len) + " bytes, over the limit of " +
             std::to_string(lim.max_string_bytes) + " (max_string_bytes): '" + printable(s, 32) + "'";
    }
  }
  if (bounded_strlen(m.model) == 0) return "model name is empty";
  const auto& o = m.options;
  if (o.max_waypoints < 1 || o.min_waypoints < 1 || o.min_waypoints > o.max_waypoints) {
    return "options: waypoints must satisfy 1 <= min (" + std::to_string(o.min_waypoints) + ") <= max (" +
           std::to_string(o.max_waypoints) + ")";
  }
  if (o.max_waypoints > lim.max_waypoints) {
    return "options: max_waypoints " + std::to_string(o.max_waypoints) + " is over the limit of " +
           std::to_string(lim.max_waypoints) + " (max_waypoints)";
  }
  if (!std::isfinite(o.deadline_ms) || o.deadline_ms < 0) {
    return "options: deadline_ms must be finite and >= 0, got " + std::to_string(o.deadline_ms);
  }
  const bool imgs = raw_format(m.start) != stamo_msg_IMAGE_NONE || raw_format(m.goal) != stamo_msg_IMAGE_NONE;
  const bool lats = m.start_latent.values._length > 0 || m.goal_latent.values._length > 0;
  if (imgs && lats) return "request carries both images and latents; send one kind";
  if (!imgs && !lats) return "request carries neither images nor latents";
  if (imgs) {
    if (std::string e = check_image(m.start, "start", lim, model); !e.empty()) return e;
    return check_image(m.goal, "goal", lim, model);
  }
  if (std::string e = check_latent(m.start_latent, "start", lim, model); !e.empty()) return e;
  return check_latent(m.goal_latent, "goal", lim, model);
}

uint64_t request_digest(const stamo_msg_PlanRequest& m) {
  Digest d;
  d.str(m.model);
  d.image(m.start);
  d.image(m.goal);
  d.latent(m.start_latent);
  d.latent(m.goal_latent);
  const auto& o = m.options;
  d.word(o.refine ? 1 : 0);
  d.str(o.head);
  d.str(o.planner);
  d.str(o.search);
  d.word((static_cast<uint64_t>(static_cast<uint32_t>(o.max_waypoints)) << 32) | static_cast<uint32_t>(o.min_waypoints));
  uint64_t dl;
  std::memcpy(&dl, &o.deadline_ms, sizeof dl);
  d.word(dl);
  d.word(o.seed);
  d.word(o.return_waypoints ? 1 : 0);
  return d.done();
}

}  // namespace detail
}  // namespace stamo::service
