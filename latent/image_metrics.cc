#include "stamo/latent/image_metrics.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>

namespace stamo {
namespace {

void check_pair(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.empty() || b.empty() || a.type() != CV_8UC3 || b.type() != CV_8UC3 || a.size() != b.size())
    throw std::invalid_argument(std::string(what) + ": needs two non-empty RGB CV_8UC3 images of one size (got " +
                                std::to_string(a.cols) + "x" + std::to_string(a.rows) + " and " +
                                std::to_string(b.cols) + "x" + std::to_string(b.rows) + ")");
}

}  // namespace

double SquaredError::psnr() const {
  const double m = mse();
  if (m <= 1e-10) return 100.0;
  return 10.0 * std::log10(1.0 / m);
}

SquaredError squared_error(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  check_pair(a, b, "squared_error");
  SquaredError e;
  for (int r = 0; r < a.rows; ++r) {
    const auto* pa = a.ptr<cv::Vec3b>(r);
    const auto* pb = b.ptr<cv::Vec3b>(r);
    const uint8_t* pm = mask.empty() ? nullptr : mask.ptr<uint8_t>(r);
    for (int c = 0; c < a.cols; ++c) {
      if (pm && !pm[c]) continue;
      for (int ch = 0; ch < 3; ++ch) {
        const double d = (double(pa[c][ch]) - double(pb[c][ch])) / 255.0;
        e.sum += d * d;
      }
      e.count += 3;
    }
  }
  return e;
}

double psnr(const cv::Mat& a, const cv::Mat& b) { return squared_error(a, b).psnr(); }

double ssim(const cv::Mat& a, const cv::Mat& b) {
  check_pair(a, b, "ssim");
  const double c1 = std::pow(0.01 * 255, 2), c2 = std::pow(0.03 * 255, 2);
  cv::Mat x, y;
  a.convertTo(x, CV_32F);
  b.convertTo(y, CV_32F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat o;
    cv::GaussianBlur(m, o, cv::Size(11, 11), 1.5);
    return o;
  };
  const cv::Mat mx = blur(x), my = blur(y);
  const cv::Mat mx2 = mx.mul(mx), my2 = my.mul(my), mxy = mx.mul(my);
  const cv::Mat sx = blur(x.mul(x)) - mx2, sy = blur(y.mul(y)) - my2, sxy = blur(x.mul(y)) - mxy;
  // Scalar::all, explicitly: OpenCV 4.6 adds a plain double to every channel of a multi-channel
  // MatExpr but warns that this may change to the first channel only (opencv issue 16739).
  const cv::Scalar k1 = cv::Scalar::all(c1), k2 = cv::Scalar::all(c2);
  cv::Mat num = (2 * mxy + k1).mul(2 * sxy + k2);
  cv::Mat den = (mx2 + my2 + k1).mul(sx + sy + k2);
  cv::Mat map;
  cv::divide(num, den, map);
  const cv::Scalar m = cv::mean(map);
  return (m[0] + m[1] + m[2]) / 3.0;
}

cv::Mat foreground_mask(const cv::Mat& rgb, const cv::Mat& background, float threshold) {
  check_pair(rgb, background, "foreground_mask");
  cv::Mat diff;
  cv::absdiff(rgb, background, diff);
  std::vector<cv::Mat> ch;
  cv::split(diff, ch);
  cv::Mat mx = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  cv::Mat mask;
  cv::threshold(mx, mask, threshold * 255.0, 255, cv::THRESH_BINARY);
  return mask;
}

cv::Mat estimate_background(const std::vector<cv::Mat>& frames, int max_frames, uint64_t seed) {
  if (frames.empty()) throw std::invalid_argument("estimate_background: no frames");
  const cv::Size size = frames.front().size();
  std::vector<size_t> idx(frames.size());
  std::iota(idx.begin(), idx.end(), size_t{0});
  std::mt19937_64 rng(seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(std::min<size_t>(idx.size(), static_cast<size_t>(std::max(1, max_frames))));
  for (size_t i : idx)
    if (frames[i].type() != CV_8UC3 || frames[i].size() != size)
      throw std::invalid_argument("estimate_background: frame " + std::to_string(i) +
                                  " is not CV_8UC3 of the first frame's size");
  cv::Mat bg(size, CV_8UC3);
  std::vector<uint8_t> v(idx.size());
  const size_t mid = v.size() / 2;
  for (int r = 0; r < size.height; ++r)
    for (int c = 0; c < size.width; ++c)
      for (int ch = 0; ch < 3; ++ch) {
        for (size_t k = 0; k < idx.size(); ++k) v[k] = frames[idx[k]].at<cv::Vec3b>(r, c)[ch];
        std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
        bg.at<cv::Vec3b>(r, c)[ch] = v[mid];
      }
  return bg;
}

}  // namespace stamo
