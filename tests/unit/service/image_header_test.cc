#include "stamo/service/image_header.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace stamo::service {
namespace {

std::vector<uint8_t> encode(const std::string& ext, int w, int h, std::vector<int> params = {}) {
  cv::Mat m(h, w, CV_8UC3, cv::Scalar(10, 200, 30));
  std::vector<uint8_t> buf;
  EXPECT_TRUE(cv::imencode(ext, m, buf, params));
  return buf;
}

std::string error_of(const std::vector<uint8_t>& b, size_t n) {
  try {
    read_image_header(b.data(), n);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

uint32_t crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

void put32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

/// A PNG signature and IHDR (with a correct CRC) claiming w x h, 1-bit grey; no image data.
std::vector<uint8_t> png_header(uint32_t w, uint32_t h) {
  const uint8_t head[16] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A, 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
  std::vector<uint8_t> b(8 + 8 + 13 + 4, 0);
  std::copy(std::begin(head), std::end(head), b.begin());
  put32(b, 16, w);
  put32(b, 20, h);
  b[24] = 1;  // bit depth
  b[25] = 0;  // grey
  put32(b, 29, crc32(b.data() + 12, 17));
  return b;
}

TEST(ImageHeader, ReadsPngAndJpegSizesAsEncodedByOpenCv) {
  const auto png = encode(".png", 37, 21);
  const ImageHeader p = read_image_header(png.data(), png.size());
  EXPECT_EQ(p.kind, ImageKind::kPng);
  EXPECT_EQ(p.width, 37u);
  EXPECT_EQ(p.height, 21u);
  const auto jpg = encode(".jpg", 64, 48);
  const ImageHeader j = read_image_header(jpg.data(), jpg.size());
  EXPECT_EQ(j.kind, ImageKind::kJpeg);
  EXPECT_EQ(j.width, 64u);
  EXPECT_EQ(j.height, 48u);
  const auto prog = encode(".jpg", 33, 65, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});  // SOF2
  const ImageHeader g = read_image_header(prog.data(), prog.size());
  EXPECT_EQ(g.width, 33u);
  EXPECT_EQ(g.height, 65u);
}

TEST(ImageHeader, AHugePngIsReadFromItsHeaderAlone) {
  const auto b = png_header(30000, 30000);
  const ImageHeader h = read_image_header(b.data(), b.size());
  EXPECT_EQ(h.width, 30000u);
  EXPECT_EQ(h.height, 30000u);
}

TEST(ImageHeader, EveryTruncationOfAPngOrJpegHeaderIsRefusedWithAReason) {
  for (const std::string ext : {".png", ".jpg"}) {
    const auto b = encode(ext, 16, 16);
    // The header ends with IHDR's CRC (33 bytes) or the SOF segment.
    size_t header_end = 33;
    if (ext == ".jpg") {
      for (size_t i = 2; i + 1 < b.size(); ++i)
        if (b[i] == 0xFF && b[i + 1] == 0xC0) {
          header_end = i + 2 + ((b[i + 2] << 8) | b[i + 3]);
          break;
        }
    }
    for (size_t n = 1; n < header_end; ++n) {
      const std::string e = error_of(b, n);
      EXPECT_FALSE(e.empty()) << ext << " truncated to " << n << " bytes was accepted";
      EXPECT_EQ(e.find('\n'), std::string::npos);
    }
    EXPECT_EQ(error_of(b, header_end), "") << ext;
  }
  EXPECT_NE(error_of(encode(".png", 8, 8), 20).find("PNG truncated"), std::string::npos);
}

TEST(ImageHeader, OtherFormatsAndGarbageAreRefusedNamingTheirFirstBytes) {
  const auto bmp = encode(".bmp", 8, 8);
  EXPECT_NE(error_of(bmp, bmp.size()).find("not PNG or JPEG (first bytes 42 4d"), std::string::npos)
      << error_of(bmp, bmp.size());
  const std::vector<uint8_t> gif = {'G', 'I', 'F', '8', '9', 'a', 1, 0, 1, 0};
  EXPECT_NE(error_of(gif, gif.size()).find("not PNG or JPEG"), std::string::npos);
  const std::vector<uint8_t> zeros(100, 0);
  EXPECT_NE(error_of(zeros, zeros.size()).find("not PNG or JPEG"), std::string::npos);
  EXPECT_THROW(read_image_header(nullptr, 0), std::invalid_argument);
}

TEST(ImageHeader, CorruptPngHeadersAreRefused) {
  auto b = png_header(64, 64);
  b[17] ^= 1;  // width changed, CRC not
  EXPECT_NE(error_of(b, b.size()).find("CRC"), std::string::npos);
  EXPECT_NE(error_of(png_header(0, 64), 33).find("not within 1..2147483647"), std::string::npos);
  EXPECT_NE(error_of(png_header(0x80000000u, 1), 33).find("not within"), std::string::npos);
  b = png_header(4, 4);
  b[25] = 2;  // RGB at 1 bit: invalid
  put32(b, 29, crc32(b.data() + 12, 17));
  EXPECT_NE(error_of(b, b.size()).find("bit depth 1 with colour type 2"), std::string::npos);
  b = png_header(4, 4);
  b[12] = 'X';  // first chunk not IHDR
  EXPECT_NE(error_of(b, b.size()).find("IHDR"), std::string::npos);
}

TEST(ImageHeader, CorruptJpegSegmentsAreRefused) {
  // SOI, then SOS before any frame header.
  const std::vector<uint8_t> sos = {0xFF, 0xD8, 0xFF, 0xDA, 0x00, 0x08, 1, 2, 3, 4, 5, 6};
  EXPECT_NE(error_of(sos, sos.size()).find("SOS"), std::string::npos);
  const std::vector<uint8_t> eoi = {0xFF, 0xD8, 0xFF, 0xD9};
  EXPECT_NE(error_of(eoi, eoi.size()).find("EOI"), std::string::npos);
  // A segment of length 1, and one longer than the data.
  const std::vector<uint8_t> len1 = {0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x01, 0xFF, 0xC0};
  EXPECT_NE(error_of(len1, len1.size()).find("length 1"), std::string::npos);
  const std::vector<uint8_t> longseg = {0xFF, 0xD8, 0xFF, 0xE0, 0x40, 0x00, 0, 0};
  EXPECT_NE(error_of(longseg, longseg.size()).find("truncated"), std::string::npos);
  // A frame header with height 0 (DNL) and with width 0.
  std::vector<uint8_t> dnl = {0xFF, 0xD8, 0xFF, 0xC0, 0x00, 0x0B, 8, 0, 0, 0, 16, 1, 1, 0x11, 0};
  EXPECT_NE(error_of(dnl, dnl.size()).find("height 0"), std::string::npos);
  dnl[7] = 0;
  dnl[8] = 16;
  dnl[9] = 0;
  dnl[10] = 0;
  EXPECT_NE(error_of(dnl, dnl.size()).find("width 0"), std::string::npos);
  // Bytes that are not a marker between segments.
  const std::vector<uint8_t> junk = {0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x02, 0x12, 0x34};
  EXPECT_NE(error_of(junk, junk.size()).find("expected a marker"), std::string::npos);
  // A DHT (C4) is not a frame header: the reader goes on to the SOF0 after it.
  const std::vector<uint8_t> dht = {0xFF, 0xD8, 0xFF, 0xC4, 0x00, 0x03, 0x00, 0xFF, 0xC0, 0x00, 0x0B,
                                    8,    0,    5,    0,    7,    1,    1,    0x11, 0};
  const ImageHeader h = read_image_header(dht.data(), dht.size());
  EXPECT_EQ(h.width, 7u);
  EXPECT_EQ(h.height, 5u);
}

}  // namespace
}  // namespace stamo::service
