#include "plan_viz.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "stamo/latent/stamo_encoder.h"

namespace stamo::cli {

namespace {

constexpr int kTile = 128;

cv::Mat tile(const cv::Mat& rgb, const std::string& label, const cv::Scalar& frame) {
  cv::Mat t;
  cv::resize(rgb, t, cv::Size(kTile, kTile), 0, 0, cv::INTER_NEAREST);
  cv::Mat out(kTile + 22, kTile + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(out, cv::Rect(0, 0, kTile + 4, kTile + 4), frame, cv::FILLED);
  t.copyTo(out(cv::Rect(2, 2, kTile, kTile)));
  cv::putText(out, label, cv::Point(4, kTile + 18), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return out;
}

const cv::Scalar kColors[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},
                              {214, 39, 40},  {148, 103, 189}, {140, 86, 75}};

cv::Mat action_plot(const Planner& planner, const PlanResult& plan, int width) {
  const int h = 220, left = 60, right = 16, top = 24, bottom = 30;
  cv::Mat img(h, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const long T = plan.actions.rows(), A = plan.actions.cols();
  double lo = plan.actions.size() ? plan.actions.minCoeff() : -1, hi = plan.actions.size() ? plan.actions.maxCoeff() : 1;
  const auto& bl = planner.action_low();
  const auto& bh = planner.action_high();
  if (bl.size() && bl.allFinite() && bh.allFinite()) lo = std::min(lo, bl.minCoeff()), hi = std::max(hi, bh.maxCoeff());
  if (hi - lo < 1e-12) hi = lo + 1;
  const double pad = 0.05 * (hi - lo);
  lo -= pad, hi += pad;
  const int pw = width - left - right, ph = h - top - bottom;
  auto X = [&](double t) { return left + static_cast<int>(std::lround(t / std::max<double>(1, T) * pw)); };
  auto Y = [&](double v) { return top + static_cast<int>(std::lround((hi - v) / (hi - lo) * ph)); };
  cv::rectangle(img, cv::Rect(left, top, pw, ph), cv::Scalar(0, 0, 0), 1);
  // Chunk boundaries.
  for (long t = plan.chunk; plan.chunk > 0 && t < T; t += plan.chunk)
    cv::line(img, cv::Point(X(t), top), cv::Point(X(t), top + ph), cv::Scalar(225, 225, 225), 1);
  // Zero and bounds.
  if (lo < 0 && hi > 0) cv::line(img, cv::Point(left, Y(0)), cv::Point(left + pw, Y(0)), cv::Scalar(160, 160, 160), 1);
  if (bl.size() && bl.allFinite() && bh.allFinite())
    for (double b : {bl.minCoeff(), bh.maxCoeff()})
      for (int x = left; x < left + pw; x += 8)
        cv::line(img, cv::Point(x, Y(b)), cv::Point(std::min(x + 4, left + pw), Y(b)), cv::Scalar(200, 60, 60), 1);
  // Each action element as a step plot.
  for (long j = 0; j < A; ++j) {
    const cv::Scalar col = kColors[j % 6];
    for (long t = 0; t < T; ++t) {
      cv::line(img, cv::Point(X(t), Y(plan.actions(t, j))), cv::Point(X(t + 1), Y(plan.actions(t, j))), col, 2);
      if (t + 1 < T)
        cv::line(img, cv::Point(X(t + 1), Y(plan.actions(t, j))), cv::Point(X(t + 1), Y(plan.actions(t + 1, j))),
                 col, 1);
    }
    cv::putText(img, "a" + std::to_string(j), cv::Point(left + 8 + 40 * static_cast<int>(j), 16),
                cv::FONT_HERSHEY_SIMPLEX, 0.45, col, 1, cv::LINE_AA);
  }
  char buf[64];
  for (double v : {lo + pad, hi - pad}) {
    std::snprintf(buf, sizeof(buf), "%+.3g", v);
    cv::putText(img, buf, cv::Point(2, Y(v) + 4), cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  std::snprintf(buf, sizeof(buf), "step (0..%ld), chunk %d", T, plan.chunk);
  cv::putText(img, buf, cv::Point(left, h - 8), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::snprintf(buf, sizeof(buf), "mode %s, confidence %.2f", to_string(plan.mode), plan.confidence);
  cv::putText(img, buf, cv::Point(std::max(left, width - 260), 16), cv::FONT_HERSHEY_SIMPLEX, 0.42,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

}  // namespace

cv::Mat render_plan_picture(const Planner& planner, const cv::Mat& start, const cv::Mat& goal,
                            const PlanResult& plan, int max_tiles) {
  std::vector<cv::Mat> tiles;
  tiles.push_back(tile(start, "start", cv::Scalar(44, 160, 44)));
  const auto* dec = dynamic_cast<const StamoEncoder*>(planner.encoder());
  const int K = static_cast<int>(plan.waypoints.size()) - 1;
  std::vector<int> idx;
  const int inner = std::max(0, std::min(max_tiles, K + 1));
  for (int i = 0; i < inner; ++i) {
    const int w = inner == 1 ? 0 : static_cast<int>(std::lround(static_cast<double>(i) * K / (inner - 1)));
    if (idx.empty() || idx.back() != w) idx.push_back(w);
  }
  for (int w : idx) {
    cv::Mat img;
    if (dec) {
      img = dec->decode(plan.waypoints[static_cast<size_t>(w)]);
    } else {
      img = cv::Mat(64, 64, CV_8UC3, cv::Scalar(200, 200, 200));
      cv::putText(img, "no", cv::Point(20, 28), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
      cv::putText(img, "decoder", cv::Point(6, 44), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
    }
    tiles.push_back(tile(img, "z" + std::to_string(w) + (dec ? " (dec)" : ""), cv::Scalar(120, 120, 120)));
  }
  tiles.push_back(tile(goal, "goal", cv::Scalar(214, 39, 40)));
  cv::Mat strip;
  cv::hconcat(tiles, strip);
  const cv::Mat plot = action_plot(planner, plan, strip.cols);
  cv::Mat out;
  cv::vconcat(std::vector<cv::Mat>{strip, plot}, out);
  return out;
}

}  // namespace stamo::cli
