#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace stamo {

/// Mean squared error of two RGB CV_8UC3 images of one size, in [0,1] units.
/// With a non-empty `mask` (CV_8UC1, non-zero = counted) only masked pixels
/// count; returns {sum of squared errors, number of values}.
struct SquaredError {
  double sum = 0;
  double count = 0;
  SquaredError& operator+=(const SquaredError& o) {
    sum += o.sum;
    count += o.count;
    return *this;
  }
  double mse() const { return count > 0 ? sum / count : 0; }
  /// PSNR in dB for a peak of 1 (capped at 100 dB for a perfect match).
  double psnr() const;
};
SquaredError squared_error(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask = {});

/// PSNR in dB of two RGB CV_8UC3 images (peak 255).
double psnr(const cv::Mat& a, const cv::Mat& b);
/// Mean SSIM over the three channels (11x11 Gaussian window, sigma 1.5).
double ssim(const cv::Mat& a, const cv::Mat& b);

/// Foreground mask (CV_8UC1, 255 = foreground): pixels whose largest channel
/// difference from `background` exceeds `threshold` (in [0,1] units).
cv::Mat foreground_mask(const cv::Mat& rgb, const cv::Mat& background, float threshold);

/// Per-pixel median of up to `max_frames` frames drawn with `seed` (RGB CV_8UC3).
/// Throws std::invalid_argument if `frames` is empty or images differ in size/type.
cv::Mat estimate_background(const std::vector<cv::Mat>& frames, int max_frames, uint64_t seed);

}  // namespace stamo
