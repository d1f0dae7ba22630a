#pragma once

// The size of a PNG or JPEG image read from its header, without decoding it:
// what the planning service checks before it spends memory or time on an
// image from the network. A pure function (no I/O, no globals, no torch).

#include <cstddef>
#include <cstdint>

namespace stamo::service {

/// The two encoded formats the service accepts.
enum class ImageKind { kPng = 0, kJpeg = 1 };

/// "png" or "jpeg".
const char* to_string(ImageKind kind);

/// What the header of an encoded image says.
struct ImageHeader {
  ImageKind kind = ImageKind::kPng;
  uint32_t width = 0;   ///< pixels, >= 1
  uint32_t height = 0;  ///< pixels, >= 1
};

/// Reads the format and size of the encoded image `data[0, n)`:
/// - PNG: the 8-byte signature, then the IHDR chunk (length 13, CRC checked,
///   width and height in 1..2^31-1, a valid bit depth / colour type pair);
/// - JPEG: SOI (FF D8 FF), then the marker segments up to the first frame
///   header SOF0..SOF15 (not DHT C4, JPG C8, DAC CC), which gives height and
///   width (both >= 1; a height of 0, defined later by DNL, is refused).
/// Reads at most `n` bytes and does O(n) work. Throws std::invalid_argument
/// with a one-line reason for anything else: another format (its first bytes
/// in hex), a truncated header, a corrupt chunk or segment, a zero size.
ImageHeader read_image_header(const uint8_t* data, size_t n);

}  // namespace stamo::service
