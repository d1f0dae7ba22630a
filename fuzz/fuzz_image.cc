// libFuzzer target: an encoded image as the service gets it. read_image_header (PNG IHDR / JPEG
// SOFn, no decoding); only if the header passes the size limit, cv::imdecode. Properties: no
// crash, no sanitizer report, no leak; the header parser refuses with std::invalid_argument only;
// an image that decodes has exactly the size its header announced (so the limit checked on the
// header is the limit of the decoded image: no bomb gets past it).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "stamo/service/image_header.h"

namespace {
// Small enough that a decode costs microseconds; the parser is the same for any limit.
constexpr uint32_t kMaxSide = 256;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  cv::setNumThreads(1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  stamo::service::ImageHeader h;
  try {
    h = stamo::service::read_image_header(data, size);
  } catch (const std::invalid_argument&) {
    return 0;  // refused before any decoding
  }
  if (h.width == 0 || h.height == 0) std::abort();
  if (h.width > kMaxSide || h.height > kMaxSide) return 0;  // the service refuses it here
  cv::Mat img;
  try {
    img = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<uint8_t*>(data)), cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    return 0;
  }
  if (!img.empty() && (img.cols != static_cast<int>(h.width) || img.rows != static_cast<int>(h.height))) {
    std::fprintf(stderr, "fuzz_image: header says %s %ux%u, decoded %dx%d\n", stamo::service::to_string(h.kind),
                 h.width, h.height, img.cols, img.rows);
    std::abort();
  }
  return 0;
}
