// Test fixture: a tiny synthetic "scene" of two coloured discs moving on a
// grey table, rendered with OpenCV (RGB CV_8UC3).
#pragma once

#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace stamo::testing {

/// One frame with a red disc at (x0,y0) and a blue disc at (x1,y1) (pixels).
inline cv::Mat disc_frame(int size, double x0, double y0, double x1, double y1) {
  cv::Mat m(size, size, CV_8UC3, cv::Scalar(150, 150, 140));
  const int r = std::max(3, size / 10);
  cv::circle(m, cv::Point(int(x0), int(y0)), r, cv::Scalar(220, 40, 40), cv::FILLED, cv::LINE_AA);
  cv::circle(m, cv::Point(int(x1), int(y1)), r - 1, cv::Scalar(40, 60, 230), cv::FILLED, cv::LINE_AA);
  return m;
}

/// `n` frames with disc positions uniform in the image (seeded).
inline std::vector<cv::Mat> disc_frames(int n, int size, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(size * 0.15, size * 0.85);
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) out.push_back(disc_frame(size, u(rng), u(rng), u(rng), u(rng)));
  return out;
}

}  // namespace stamo::testing
