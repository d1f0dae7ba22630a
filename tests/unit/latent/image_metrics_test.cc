// Tests of the image metrics of encoder reports (PSNR, SSIM, foreground mask).
#include "stamo/latent/image_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

namespace stamo {
namespace {

cv::Mat noise_image(uint64_t seed, int size = 32) {
  cv::Mat m(size, size, CV_8UC3);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> u(0, 255);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) m.at<cv::Vec3b>(y, x) = cv::Vec3b(u(rng), u(rng) / 2, 255 - u(rng) / 3);
  return m;
}

/// An RGB image whose three channels all hold channel `c` of `m`.
cv::Mat replicate_channel(const cv::Mat& m, int c) {
  cv::Mat ch[3];
  cv::split(m, ch);
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{ch[c], ch[c], ch[c]}, out);
  return out;
}

TEST(ImageMetrics, SsimOfIdenticalImagesIsOneEvenWhereTheyAreFlat) {
  const cv::Mat a = noise_image(1);
  EXPECT_NEAR(ssim(a, a), 1.0, 1e-6);
  // Flat black images: SSIM's constants must keep 0 / 0 away in every channel, not only the first.
  const cv::Mat black(32, 32, CV_8UC3, cv::Scalar::all(0));
  EXPECT_NEAR(ssim(black, black), 1.0, 1e-6);
}

TEST(ImageMetrics, SsimIsTheMeanOfThePerChannelSsims) {
  const cv::Mat a = noise_image(2);
  cv::Mat b;
  cv::GaussianBlur(a, b, cv::Size(5, 5), 1.0);
  double per_channel = 0;
  for (int c = 0; c < 3; ++c) per_channel += ssim(replicate_channel(a, c), replicate_channel(b, c)) / 3;
  const double s = ssim(a, b);
  EXPECT_GT(s, 0.0);
  EXPECT_LT(s, 0.99);
  EXPECT_NEAR(s, per_channel, 1e-6);
}

TEST(ImageMetrics, PsnrAndForegroundMask) {
  const cv::Mat a(16, 16, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat b = a.clone();
  EXPECT_NEAR(psnr(a, b), 100.0, 1e-9);  // capped for a perfect match
  b.at<cv::Vec3b>(3, 4) = cv::Vec3b(100, 200, 100);
  // One value off by 100/255 among 16 * 16 * 3: MSE = (100/255)^2 / 768.
  EXPECT_NEAR(psnr(a, b), -10 * std::log10(std::pow(100.0 / 255, 2) / 768), 1e-6);
  const cv::Mat mask = foreground_mask(b, a, 0.1f);
  EXPECT_EQ(cv::countNonZero(mask), 1);
  EXPECT_EQ(mask.at<uint8_t>(3, 4), 255);
}

}  // namespace
}  // namespace stamo
