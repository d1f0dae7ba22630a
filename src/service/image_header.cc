#include "stamo/service/image_header.h"

#include <cstdio>
#include <stdexcept>
#include <string>

namespace stamo::service {
namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};

uint32_t be32(const uint8_t* p) {
  return (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
         (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
}
uint32_t be16(const uint8_t* p) { return (static_cast<uint32_t>(p[0]) << 8) | static_cast<uint32_t>(p[1]); }

/// CRC-32 (ISO-HDLC, the PNG chunk CRC), bit by bit: a header needs 17 bytes of it.
uint32_t crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::string hex_prefix(const uint8_t* d, size_t n) {
  std::string s;
  char b[4];
  for (size_t i = 0; i < n && i < 8; ++i) {
    std::snprintf(b, sizeof b, "%s%02x", i ? " " : "", d[i]);
    s += b;
  }
  return s.empty() ? "(none)" : s;
}

[[noreturn]] void fail(const std::string& why) { throw std::invalid_argument(why); }

ImageHeader read_png(const uint8_t* d, size_t n) {
  // signature (8), IHDR length (4), "IHDR" (4), 13 data bytes, CRC (4)
  constexpr size_t kNeed = 8 + 4 + 4 + 13 + 4;
  if (n < kNeed) fail("PNG truncated: " + std::to_string(n) + " bytes, its header (IHDR) needs " + std::to_string(kNeed));
  const uint8_t* c = d + 8;
  if (be32(c) != 13 || c[4] != 'I' || c[5] != 'H' || c[6] != 'D' || c[7] != 'R') {
    fail("PNG corrupt: the first chunk is not a 13-byte IHDR");
  }
  if (crc32(c + 4, 17) != be32(c + 21)) fail("PNG corrupt: IHDR CRC mismatch");
  const uint32_t w = be32(c + 8), h = be32(c + 12);
  if (w == 0 || h == 0 || w > 0x7FFFFFFFu || h > 0x7FFFFFFFu) {
    fail("PNG size " + std::to_string(w) + "x" + std::to_string(h) + " is not within 1..2147483647");
  }
  const uint8_t depth = c[16], colour = c[17];
  bool ok = false;
  switch (colour) {
    case 0: ok = depth == 1 || depth == 2 || depth == 4 || depth == 8 || depth == 16; break;
    case 3: ok = depth == 1 || depth == 2 || depth == 4 || depth == 8; break;
    case 2: case 4: case 6: ok = depth == 8 || depth == 16; break;
    default: ok = false;
  }
  if (!ok) fail("PNG corrupt: bit depth " + std::to_string(depth) + " with colour type " + std::to_string(colour));
  if (c[18] != 0 || c[19] != 0 || c[20] > 1) fail("PNG corrupt: unknown compression, filter or interlace method");
  return {ImageKind::kPng, w, h};
}

bool is_sof(uint8_t m) { return m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC; }

ImageHeader read_jpeg(const uint8_t* d, size_t n) {
  size_t i = 2;  // after SOI (FF D8)
  for (;;) {
    if (i >= n) fail("JPEG truncated: no frame header (SOF) in " + std::to_string(n) + " bytes");
    if (d[i] != 0xFF) fail("JPEG corrupt: expected a marker at byte " + std::to_string(i));
    while (i < n && d[i] == 0xFF) ++i;  // fill bytes
    if (i >= n) fail("JPEG truncated: no frame header (SOF) in " + std::to_string(n) + " bytes");
    const uint8_t m = d[i++];
    if (m == 0xD9) fail("JPEG corrupt: end of image (EOI) before a frame header (SOF)");
    if (m == 0xDA) fail("JPEG corrupt: scan (SOS) before a frame header (SOF)");
    if (m == 0x00 || m == 0xD8) fail("JPEG corrupt: unexpected marker 0x" + hex_prefix(&m, 1) + " at byte " + std::to_string(i - 1));
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // TEM, RSTn: no length
    if (n - i < 2) fail("JPEG truncated: segment 0x" + hex_prefix(&m, 1) + " at byte " + std::to_string(i - 2));
    const size_t len = be16(d + i);
    if (len < 2) fail("JPEG corrupt: segment 0x" + hex_prefix(&m, 1) + " has length " + std::to_string(len));
    if (len > n - i) {
      fail("JPEG truncated: segment 0x" + hex_prefix(&m, 1) + " at byte " + std::to_string(i - 2) + " needs " +
           std::to_string(len) + " bytes, " + std::to_string(n - i) + " left");
    }
    if (is_sof(m)) {
      if (len < 8) fail("JPEG corrupt: frame header of " + std::to_string(len) + " bytes");
      const uint32_t h = be16(d + i + 3), w = be16(d + i + 5), comps = d[i + 7];
      if (d[i + 2] == 0 || comps == 0 || len < 8 + 3 * static_cast<size_t>(comps)) {
        fail("JPEG corrupt: frame header with precision " + std::to_string(d[i + 2]) + ", " + std::to_string(comps) +
             " components, length " + std::to_string(len));
      }
      if (h == 0) fail("JPEG height 0 (defined later by a DNL marker) is not supported");
      if (w == 0) fail("JPEG width 0 in the frame header");
      return {ImageKind::kJpeg, w, h};
    }
    i += len;
  }
}

}  // namespace

const char* to_string(ImageKind kind) { return kind == ImageKind::kPng ? "png" : "jpeg"; }

ImageHeader read_image_header(const uint8_t* data, size_t n) {
  if (data == nullptr || n == 0) fail("image: no bytes");
  if (n >= 2 && data[0] == kPngSignature[0] && data[1] == kPngSignature[1]) {
    for (size_t i = 0; i < 8; ++i) {
      if (i >= n) fail("PNG truncated: " + std::to_string(n) + " bytes, shorter than the signature");
      if (data[i] != kPngSignature[i]) fail("image is not PNG or JPEG (first bytes " + hex_prefix(data, n) + ")");
    }
    return read_png(data, n);
  }
  if (n >= 2 && data[0] == 0xFF && data[1] == 0xD8) {
    if (n < 3) fail("JPEG truncated: 2 bytes");
    if (data[2] != 0xFF) fail("image is not PNG or JPEG (first bytes " + hex_prefix(data, n) + ")");
    return read_jpeg(data, n);
  }
  fail("image is not PNG or JPEG (first bytes " + hex_prefix(data, n) + ")");
}

}  // namespace stamo::service
