// The per-episode picture of `stamo compare --pictures`: where the agent went, what each plan would
// have done, and the planner's predicted cost against the actual distance at every call.
#include "stamo/eval/episode_picture.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

namespace stamo {
namespace {

using Vec = Eigen::VectorXd;

// Colours (RGB).
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255), kGrey(150, 150, 150), kStart(44, 160, 44),
    kGoal(214, 39, 40), kPath(255, 140, 0), kPlan(80, 160, 255), kFinal(200, 0, 200), kCost(214, 39, 40),
    kDist(0, 0, 0), kPlanEnd(31, 119, 180), kCallDot(140, 60, 0);

Vec goal_part(const sim::Environment& env, const Vec& s) {
  const auto idx = env.goal_indices();
  Vec p(static_cast<Eigen::Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) p[static_cast<Eigen::Index>(i)] = s[idx[i]];
  return p;
}

Vec with_goal_part(const sim::Environment& env, Vec s, const Vec& p) {
  const auto idx = env.goal_indices();
  for (size_t i = 0; i < idx.size(); ++i) s[idx[i]] = p[static_cast<Eigen::Index>(i)];
  return s;
}

/// An affine map from goal positions to pixels of the top-down view, fitted on renders.
struct PixelMap {
  bool ok = false;
  Eigen::MatrixXd m;  ///< (d + 1) x 2
  double scale = 0;   ///< pixels per goal-space unit (mean over the first two dimensions)
  cv::Point at(const Vec& p) const {
    Vec x(p.size() + 1);
    x << p, 1.0;
    const Eigen::Vector2d uv = m.transpose() * x;
    return {static_cast<int>(std::lround(uv[0])), static_cast<int>(std::lround(uv[1]))};
  }
};

/// Renders the scene with the goal positions set to each of `positions` (the rest of `base` fixed),
/// takes the per-pixel median as the background, locates each position as the centroid of the
/// pixels that differ from it, and fits the affine map by least squares. Not ok when fewer than
/// d + 2 positions are located or the fit is off by more than 3% of the view.
PixelMap fit_pixel_map(sim::Environment& env, const Vec& base, const std::vector<Vec>& positions,
                       const sim::RenderOptions& ro) {
  PixelMap map;
  std::vector<cv::Mat> imgs;
  for (const Vec& p : positions) {
    env.set_state(with_goal_part(env, base, p));
    imgs.push_back(env.render(ro).clone());
  }
  const int n = static_cast<int>(imgs.size());
  if (n < 3) return map;
  cv::Mat bg(imgs[0].size(), CV_8UC3);
  std::vector<uchar> v(static_cast<size_t>(n));
  for (int y = 0; y < bg.rows; ++y)
    for (int x = 0; x < bg.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < n; ++i) v[static_cast<size_t>(i)] = imgs[static_cast<size_t>(i)].at<cv::Vec3b>(y, x)[c];
        std::nth_element(v.begin(), v.begin() + n / 2, v.end());
        bg.at<cv::Vec3b>(y, x)[c] = v[static_cast<size_t>(n / 2)];
      }
  const Eigen::Index d = positions[0].size();
  std::vector<Vec> xs;
  std::vector<Eigen::Vector2d> uvs;
  for (int i = 0; i < n; ++i) {
    double sx = 0, sy = 0;
    int count = 0;
    const cv::Mat& im = imgs[static_cast<size_t>(i)];
    for (int y = 0; y < im.rows; ++y)
      for (int x = 0; x < im.cols; ++x) {
        const cv::Vec3b a = im.at<cv::Vec3b>(y, x), b = bg.at<cv::Vec3b>(y, x);
        int diff = 0;
        for (int c = 0; c < 3; ++c) diff = std::max(diff, std::abs(static_cast<int>(a[c]) - static_cast<int>(b[c])));
        if (diff > 40) sx += x, sy += y, ++count;
      }
    if (count < 4) continue;
    Vec x(d + 1);
    x << positions[static_cast<size_t>(i)], 1.0;
    xs.push_back(x);
    uvs.emplace_back(sx / count, sy / count);
  }
  const Eigen::Index m = static_cast<Eigen::Index>(xs.size());
  if (m < d + 2) return map;
  Eigen::MatrixXd X(m, d + 1), Y(m, 2);
  for (Eigen::Index i = 0; i < m; ++i) X.row(i) = xs[static_cast<size_t>(i)].transpose(), Y.row(i) = uvs[static_cast<size_t>(i)].transpose();
  map.m = X.colPivHouseholderQr().solve(Y);
  const double rms = std::sqrt((X * map.m - Y).squaredNorm() / static_cast<double>(m));
  map.scale = 0;
  for (Eigen::Index k = 0; k < std::min<Eigen::Index>(2, d); ++k) map.scale += map.m.row(k).norm();
  map.scale /= static_cast<double>(std::min<Eigen::Index>(2, d));
  map.ok = map.m.allFinite() && rms < 0.03 * ro.width && map.scale > 0;
  return map;
}

cv::Mat tile(const cv::Mat& rgb, const std::string& label, const cv::Scalar& frame, int side) {
  cv::Mat t;
  cv::resize(rgb, t, cv::Size(side, side), 0, 0, cv::INTER_AREA);
  cv::Mat out(side + 22, side + 4, CV_8UC3, kWhite);
  cv::rectangle(out, cv::Rect(0, 0, side + 4, side + 4), frame, cv::FILLED);
  t.copyTo(out(cv::Rect(2, 2, side, side)));
  cv::putText(out, label, cv::Point(4, side + 17), cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1, cv::LINE_AA);
  return out;
}

void text(cv::Mat& img, const std::string& s, int x, int y, double scale = 0.45, const cv::Scalar& c = kBlack) {
  cv::putText(img, s, cv::Point(x, y), cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void dashed(cv::Mat& img, cv::Point a, cv::Point b, const cv::Scalar& c) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  for (double t = 0; t < len; t += 8) {
    const double t1 = std::min(len, t + 4);
    cv::line(img, a + (b - a) * (t / len), a + (b - a) * (t1 / len), c, 1, cv::LINE_AA);
  }
}

/// Per call: the goal distance at the call and where its plan would end (left axis, linear), the
/// predicted final cost (right axis, log10), each plan's span of steps, the goal's expert steps.
cv::Mat call_plot(const std::vector<int>& call_steps, const std::vector<int>& plan_rows, const std::vector<double>& dist,
                  const std::vector<double>& plan_end, const std::vector<double>& cost,
                  const std::vector<double>& end_cost, double threshold, int steps, int goal_steps, int width) {
  const int h = 250, left = 60, right = 70, top = 30, bottom = 58;
  cv::Mat img(h, width, CV_8UC3, kWhite);
  const int pw = width - left - right, ph = h - top - bottom;
  int tmax = std::max({steps, goal_steps, 1});
  for (size_t i = 0; i < call_steps.size(); ++i) tmax = std::max(tmax, call_steps[i] + plan_rows[i]);
  double dmax = threshold * 1.5;
  for (double v : dist) dmax = std::max(dmax, v);
  for (double v : plan_end) dmax = std::max(dmax, v);
  dmax *= 1.08;
  double lmin = 1e300, lmax = -1e300;
  for (const auto* v : {&cost, &end_cost})
    for (double c : *v)
      if (std::isfinite(c) && c > 0) lmin = std::min(lmin, std::log10(c)), lmax = std::max(lmax, std::log10(c));
  const bool have_cost = lmin <= lmax;
  if (have_cost) lmin = std::floor(lmin), lmax = std::max(lmin + 1, std::ceil(lmax));
  auto X = [&](double t) { return left + static_cast<int>(std::lround(t / tmax * pw)); };
  auto Yd = [&](double v) { return top + static_cast<int>(std::lround((1 - v / dmax) * ph)); };
  auto Yc = [&](double c) { return top + static_cast<int>(std::lround((1 - (std::log10(c) - lmin) / (lmax - lmin)) * ph)); };
  cv::rectangle(img, cv::Rect(left, top, pw, ph), kBlack, 1);
  text(img, "per call: goal distance at the call (black) and at its plan's end in the simulator (blue x); "
            "log: plan-end cost predicted (red), real (purple)", 8, 18, 0.36);
  // Axes labels.
  for (int i = 0; i <= 4; ++i) {
    const double v = dmax * i / 4;
    text(img, fmt("%.3g", v), 4, Yd(v) + 4, 0.38);
  }
  if (have_cost)
    for (int e = static_cast<int>(lmin); e <= static_cast<int>(lmax); ++e)
      text(img, "1e" + std::to_string(e), left + pw + 6, Yc(std::pow(10.0, e)) + 4, 0.38, kCost);
  else
    text(img, "no predicted cost", left + pw - 140, top + 14, 0.38, kCost);
  int tick = 1;  // at most about 12 labelled steps
  for (int t : {1, 2, 5, 10, 20, 25, 50, 100, 200, 500, 1000})
    if (tmax / t <= 12) {
      tick = t;
      break;
    }
  if (tmax / tick > 12) tick = std::max(1, tmax / 12);
  for (int t = 0; t <= tmax; t += tick) text(img, std::to_string(t), X(t) - 6, top + ph + 14, 0.35);
  text(img, "environment step", left + pw / 2 - 50, h - 6, 0.4);
  dashed(img, {left, Yd(threshold)}, {left + pw, Yd(threshold)}, kStart);
  text(img, "success radius", left + 4, Yd(threshold) - 4, 0.35, kStart);
  if (goal_steps > 0) {
    dashed(img, {X(goal_steps), top}, {X(goal_steps), top + ph}, kFinal);
    text(img, "goal: " + std::to_string(goal_steps) + " expert steps", std::min(X(goal_steps) + 4, left + pw - 150), top + 14,
         0.38, kFinal);
  }
  // The steps each plan spans, stacked under the axis.
  for (size_t i = 0; i < call_steps.size(); ++i) {
    const int y = top + ph + 20 + static_cast<int>(i % 4) * 4;
    cv::line(img, {X(call_steps[i]), y}, {X(call_steps[i] + plan_rows[i]), y}, kPlan, 2);
  }
  for (size_t i = 0; i < call_steps.size(); ++i) {
    const cv::Point pd(X(call_steps[i]), Yd(dist[i])), pe(X(call_steps[i] + plan_rows[i]), Yd(plan_end[i]));
    if (i + 1 < call_steps.size()) cv::line(img, pd, {X(call_steps[i + 1]), Yd(dist[i + 1])}, kDist, 1, cv::LINE_AA);
    cv::circle(img, pd, 3, kDist, cv::FILLED, cv::LINE_AA);
    if (plan_rows[i] > 0) {
      dashed(img, pd, pe, kPlanEnd);
      cv::drawMarker(img, pe, kPlanEnd, cv::MARKER_TILTED_CROSS, 8, 1, cv::LINE_AA);
    }
    if (have_cost && std::isfinite(end_cost[i]) && end_cost[i] > 0)
      cv::circle(img, {X(call_steps[i] + plan_rows[i]), Yc(end_cost[i])}, 4, kFinal, 1, cv::LINE_AA);
    if (have_cost && std::isfinite(cost[i]) && cost[i] > 0) {
      // At the plan's end, the step it predicts for: beside the real end's cost (purple).
      const cv::Point pc(X(call_steps[i] + plan_rows[i]), Yc(cost[i]));
      cv::drawMarker(img, pc, kCost, cv::MARKER_DIAMOND, 8, 2, cv::LINE_AA);
      if (i + 1 < call_steps.size() && std::isfinite(cost[i + 1]) && cost[i + 1] > 0)
        cv::line(img, pc, {X(call_steps[i + 1] + plan_rows[i + 1]), Yc(cost[i + 1])}, kCost, 1, cv::LINE_AA);
    }
  }
  return img;
}

}  // namespace

cv::Mat render_episode_picture(sim::Environment& env, const EpisodePictureInput& in) {
  const Eigen::Index n_state = env.state().size();
  auto check = [&](const Vec& s, const char* what) {
    if (s.size() != n_state)
      throw std::invalid_argument(std::string("render_episode_picture: ") + what + " has " + std::to_string(s.size()) +
                                  " entries, the environment's state " + std::to_string(n_state));
  };
  check(in.start_state, "the start state");
  check(in.goal_state, "the goal state");
  for (const auto& c : in.calls) check(c.state, "a call's state");
  const Vec final_state = env.state();
  const Vec goal_p = goal_part(env, in.goal_state);
  auto distance = [&](const Vec& s) { return (goal_part(env, s) - goal_p).norm(); };

  // The path taken: each call's executed actions replayed from its state; each whole plan's end.
  std::vector<Vec> path = {goal_part(env, in.start_state)};
  std::vector<std::vector<Vec>> plans;
  std::vector<int> call_steps, plan_rows;
  std::vector<double> dist, plan_end, cost, end_cost;
  for (size_t i = 0; i < in.calls.size(); ++i) {
    const TracedCall& c = in.calls[i];
    const int rows = static_cast<int>(c.actions.rows());
    const int next = i + 1 < in.calls.size() ? in.calls[i + 1].step : in.steps;
    const int executed = std::clamp(next - c.step, 0, rows);
    env.set_state(c.state);
    if (i == 0 || (path.back() - goal_part(env, c.state)).norm() > 1e-9) path.push_back(goal_part(env, c.state));
    for (int t = 0; t < executed; ++t) {
      (void)env.step(c.actions.row(t).transpose());
      path.push_back(goal_part(env, env.state()));
    }
    std::vector<Vec> plan = {goal_part(env, c.state)};
    env.set_state(c.state);
    for (int t = 0; t < rows; ++t) {
      (void)env.step(c.actions.row(t).transpose());
      plan.push_back(goal_part(env, env.state()));
    }
    end_cost.push_back(in.image_cost && c.ok ? in.image_cost(env.render(in.planner_view))
                                             : std::numeric_limits<double>::quiet_NaN());
    call_steps.push_back(c.step);
    plan_rows.push_back(rows);
    dist.push_back(distance(c.state));
    plan_end.push_back((plan.back() - goal_p).norm());
    cost.push_back(c.predicted_cost);
    plans.push_back(std::move(plan));
  }
  path.push_back(goal_part(env, final_state));

  // The map from goal positions to the view's pixels, fitted at the final state.
  sim::RenderOptions ro;
  ro.width = ro.height = kEpisodePictureView;
  ro.camera = "top";
  std::vector<Vec> positions = {goal_part(env, in.start_state), goal_p, goal_part(env, final_state)};
  std::mt19937_64 rng(12345);
  for (int i = 0; i < 8; ++i) positions.push_back(goal_part(env, env.sample_goal(rng)));
  for (size_t i = 0; i < in.calls.size() && i < 20; i += std::max<size_t>(1, in.calls.size() / 5))
    positions.push_back(goal_part(env, in.calls[i].state));
  const PixelMap map = fit_pixel_map(env, final_state, positions, ro);

  env.set_state(final_state);
  cv::Mat view = env.render(ro).clone();
  sim::RenderOptions small = ro;
  small.width = small.height = 64;
  env.set_state(in.start_state);
  const cv::Mat start_img = env.render(small).clone();
  env.set_state(in.goal_state);
  const cv::Mat goal_img = env.render(small).clone();
  env.set_state(final_state);
  const cv::Mat final_img = env.render(small).clone();

  std::vector<std::string> notes = in.notes;
  if (map.ok) {
    for (const auto& plan : plans)
      for (size_t t = 1; t < plan.size(); ++t) cv::line(view, map.at(plan[t - 1]), map.at(plan[t]), kPlan, 1, cv::LINE_AA);
    for (const auto& plan : plans) cv::drawMarker(view, map.at(plan.back()), kPlan, cv::MARKER_TILTED_CROSS, 9, 2);
    for (size_t t = 1; t < path.size(); ++t) cv::line(view, map.at(path[t - 1]), map.at(path[t]), kPath, 2, cv::LINE_AA);
    for (const auto& c : in.calls) cv::circle(view, map.at(goal_part(env, c.state)), 2, kCallDot, cv::FILLED, cv::LINE_AA);
    const int r = std::max(2, static_cast<int>(std::lround(env.success_threshold() * map.scale)));
    cv::circle(view, map.at(goal_p), r, kGoal, 2, cv::LINE_AA);
    cv::drawMarker(view, map.at(goal_p), kGoal, cv::MARKER_CROSS, 12, 2);
    cv::circle(view, map.at(goal_part(env, in.start_state)), 6, kStart, 2, cv::LINE_AA);
    cv::drawMarker(view, map.at(goal_part(env, final_state)), kFinal, cv::MARKER_SQUARE, 12, 2);
  } else {
    notes.push_back("path not drawn: the goal positions could not be located in the top-down view");
  }

  // Layout: the view on the left; title, notes, legend and the three frames on the right; the plot below.
  const int side_w = 520, W = kEpisodePictureView + 8 + side_w;
  cv::Mat top(kEpisodePictureView + 8 + 400, W, CV_8UC3, kWhite);  // cropped below
  view.copyTo(top(cv::Rect(4, 4, view.cols, view.rows)));
  int y = 22;
  const int x0 = kEpisodePictureView + 16;
  text(top, in.title, x0, y, 0.5);
  y += 22;
  text(top, std::string(in.success ? "reached the goal" : "did not reach the goal") + " after " +
                std::to_string(in.steps) + " steps, " + std::to_string(in.calls.size()) + " plan calls",
       x0, y, 0.45, in.success ? kStart : kGoal);
  y += 20;
  text(top, "final goal distance " + fmt("%.4f", distance(final_state)) + " (success below " +
                fmt("%.3g", env.success_threshold()) + ")",
       x0, y);
  for (const auto& s : notes) text(top, s, x0, y += 18, 0.42);
  y += 24;
  struct Legend {
    cv::Scalar c;
    const char* what;
  };
  for (const Legend& l : {Legend{kPath, "path taken (dots: plan calls)"},
                          Legend{kPlan, "each plan, executed in the simulator (x: its end)"},
                          Legend{kStart, "start"}, Legend{kGoal, "goal and its success radius"},
                          Legend{kFinal, "final position"}}) {
    cv::line(top, {x0, y - 4}, {x0 + 22, y - 4}, l.c, 3);
    text(top, l.what, x0 + 30, y, 0.42);
    y += 17;
  }
  std::vector<cv::Mat> tiles = {tile(start_img, "start", kStart, 120), tile(goal_img, "goal", kGoal, 120),
                                tile(final_img, "final", kFinal, 120)};
  cv::Mat strip;
  cv::hconcat(tiles, strip);
  const int ty = std::max(y, kEpisodePictureView + 4 - strip.rows);
  strip.copyTo(top(cv::Rect(x0, ty, strip.cols, strip.rows)));
  top = top(cv::Rect(0, 0, W, std::max(kEpisodePictureView + 8, ty + strip.rows + 4))).clone();
  const cv::Mat plot =
      call_plot(call_steps, plan_rows, dist, plan_end, cost, end_cost, env.success_threshold(), in.steps, in.goal_steps, W);
  cv::Mat out;
  cv::vconcat(std::vector<cv::Mat>{top, plot}, out);
  env.set_state(final_state);
  return out;
}

}  // namespace stamo
