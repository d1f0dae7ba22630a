#include "stamo/eval/probe.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "stamo/models/action_head.h"

namespace stamo {

double ProbeReport::mse(const std::string& features, const std::string& head, int horizon) const {
  for (const auto& e : entries)
    if (e.features == features && e.head == head && e.horizon == horizon) return e.test_mse;
  return std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::pair<std::string, std::string>> ProbeReport::rows() const {
  std::vector<std::pair<std::string, std::string>> r;
  for (const auto& e : entries) {
    const std::pair<std::string, std::string> key{e.features, e.head};
    if (std::find(r.begin(), r.end(), key) == r.end()) r.push_back(key);
  }
  return r;
}

double ProbeReport::display_scale() const {
  double floor = std::numeric_limits<double>::quiet_NaN();
  for (const auto& e : entries)
    if (e.features == "mean action") {
      floor = e.test_mse;
      break;
    }
  if (!(floor > 0) || !std::isfinite(floor)) return 1.0;
  return std::pow(10.0, -std::floor(std::log10(floor)));
}

namespace {
std::string scale_text(double scale) {
  const int e = static_cast<int>(std::lround(std::log10(scale)));
  if (e == 0) return "";
  return "1e" + std::to_string(-e) + " ";
}
}  // namespace

std::string ProbeReport::markdown(const std::string& units) const {
  const double s = display_scale();
  std::ostringstream md;
  md << "Held-out MSE per action element, in " << scaled_units(units) << " (lower is better)\n\n";
  md << "| features | head |";
  for (int k : horizons) md << " k=" << k << " |";
  md << "\n|---|---|";
  for (size_t i = 0; i < horizons.size(); ++i) md << "---|";
  md << "\n";
  for (const auto& [f, h] : rows()) {
    md << "| " << f << " | " << h << " |";
    for (int k : horizons) {
      const double v = mse(f, h, k);
      char buf[32];
      if (std::isfinite(v))
        std::snprintf(buf, sizeof buf, " %.3f |", v * s);
      else
        std::snprintf(buf, sizeof buf, " - |");
      md << buf;
    }
    md << "\n";
  }
  return md.str();
}

std::string ProbeReport::scaled_units(const std::string& units) const { return scale_text(display_scale()) + units; }

ProbeReport ProbeReport::from_json(const nlohmann::json& j) {
  const auto bad = [](const std::string& why) { return std::invalid_argument("not a probe output (" + why + ")"); };
  if (!j.is_object() || !j.contains("entries") || !j["entries"].is_array() || !j.contains("horizons") ||
      !j["horizons"].is_array())
    throw bad("needs entries and horizons");
  ProbeReport r;
  for (const auto& h : j["horizons"]) {
    if (!h.is_number_integer()) throw bad("a horizon is not an integer");
    r.horizons.push_back(h.get<int>());
  }
  for (const auto& c : j["entries"]) {
    if (!c.is_object() || !c.contains("features") || !c["features"].is_string() || !c.contains("head") ||
        !c["head"].is_string() || !c.contains("horizon") || !c["horizon"].is_number_integer() ||
        !c.contains("test_mse") || !c["test_mse"].is_number())
      throw bad("an entry needs features, head, horizon and test_mse");
    ProbeEntry e;
    e.features = c["features"].get<std::string>();
    e.head = c["head"].get<std::string>();
    e.horizon = c["horizon"].get<int>();
    e.test_mse = c["test_mse"].get<double>();
    r.entries.push_back(std::move(e));
  }
  return r;
}

nlohmann::json ProbeReport::to_json() const {
  nlohmann::json j;
  j["horizons"] = horizons;
  j["units"] = "MSE per action element, raw action units squared";
  j["display_scale"] = display_scale();
  nlohmann::json cells = nlohmann::json::array();
  for (const auto& e : entries)
    cells.push_back({{"features", e.features}, {"head", e.head}, {"horizon", e.horizon},
                     {"test_mse", e.test_mse}, {"val_mse", e.val_mse},
                     {"train_tuples", e.train_tuples}, {"test_tuples", e.test_tuples},
                     {"seconds", e.seconds}});
  j["entries"] = cells;
  return j;
}

void ProbeOptions::validate() const {
  const auto fail = [](const std::string& m) { return std::invalid_argument("ProbeOptions: " + m); };
  if (horizons.empty()) throw fail("horizons must not be empty");
  for (int k : horizons)
    if (k < 1) throw fail("every horizon must be >= 1, got " + std::to_string(k));
  if (!ridge && !mlp) throw fail("fit at least one head (ridge or mlp)");
  if (val_every < 2) throw fail("val_every must be >= 2, got " + std::to_string(val_every));
  if (max_train_tuples < 0) throw fail("max_train_tuples must be >= 0, got " + std::to_string(max_train_tuples));
  if (ridge) ridge_options.validate();
  if (mlp) mlp_options.validate();
}

ProbeReport run_probe(const std::vector<FeatureSet>& sets, const ProbeOptions& o,
                      const std::function<void(const std::string&)>& progress) {
  if (sets.empty()) throw std::invalid_argument("probe: no feature sets");
  o.validate();
  ProbeReport report;
  report.horizons = o.horizons;
  using clock = std::chrono::steady_clock;
  for (int k : o.horizons) {
    bool floor_done = false;
    for (const FeatureSet& set : sets) {
      std::vector<int> fit_idx, val_idx;
      split_every(static_cast<int>(set.train.size()), o.val_every, &fit_idx, &val_idx);
      TupleOptions to;
      to.horizon = k;
      to.with_state = o.with_state;
      to.max_tuples = o.max_train_tuples;
      to.seed = o.seed;
      const Tuples fit = make_tuples(select(set.train, fit_idx), to);
      to.max_tuples = 0;
      const Tuples val = make_tuples(select(set.train, val_idx), to);
      const Tuples test = make_tuples(set.test, to);
      if (fit.rows() == 0 || val.rows() == 0 || test.rows() == 0)
        throw std::invalid_argument("probe: '" + set.name + "' has no tuples at horizon " +
                                    std::to_string(k) + " (fit " + std::to_string(fit.rows()) + ", val " +
                                    std::to_string(val.rows()) + ", test " + std::to_string(test.rows()) +
                                    "); episodes too short or too few");
      if (!floor_done) {
        const Eigen::RowVectorXd mean = fit.targets.colwise().mean();
        ProbeEntry e;
        e.features = "mean action";
        e.head = std::string(1, '-');  // (gcc 12 -Wrestrict false positive on = "-")
        e.horizon = k;
        e.test_mse = (test.targets.rowwise() - mean).squaredNorm() / static_cast<double>(test.targets.size());
        e.val_mse = (val.targets.rowwise() - mean).squaredNorm() / static_cast<double>(val.targets.size());
        e.train_tuples = fit.rows();
        e.test_tuples = test.rows();
        report.entries.push_back(e);
        floor_done = true;
      }
      HeadSpec spec;
      spec.input_dim = static_cast<int>(fit.inputs.cols());
      spec.chunk = k;
      spec.action_dim = static_cast<int>(fit.targets.cols()) / k;
      spec.with_state = o.with_state;
      auto record = [&](const std::string& head, const ActionHead& h, double val_mse, clock::time_point t0) {
        ProbeEntry e;
        e.features = set.name;
        e.head = head;
        e.horizon = k;
        e.test_mse = mean_squared_error(h.predict_rows(test.inputs), test.targets);
        e.val_mse = val_mse;
        e.train_tuples = fit.rows();
        e.test_tuples = test.rows();
        e.seconds = std::chrono::duration<double>(clock::now() - t0).count();
        report.entries.push_back(e);
        if (progress) {
          char buf[160];
          std::snprintf(buf, sizeof buf, "k=%d %s/%s: test MSE %.4g (%.1f s)", k, set.name.c_str(),
                        head.c_str(), e.test_mse, e.seconds);
          progress(buf);
        }
      };
      if (o.ridge) {
        const auto t0 = clock::now();
        auto lin = LinearHead::fit(fit, val, spec, o.ridge_options);
        record("linear", *lin, lin->ridge().validation_mse(), t0);
      }
      if (o.mlp) {
        const auto t0 = clock::now();
        MlpOptions mo = o.mlp_options;
        mo.seed = o.seed;
        auto mlp = MlpHead::fit(fit, val, spec, mo);
        record("mlp", *mlp, mlp->validation_mse(), t0);
      }
    }
  }
  return report;
}

namespace {

void dashed_line(cv::Mat& img, cv::Point a, cv::Point b, const cv::Scalar& c, int thick) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int dashes = std::max(1, static_cast<int>(len / 8));
  for (int i = 0; i < dashes; i += 2) {
    const double t0 = static_cast<double>(i) / dashes, t1 = std::min(1.0, static_cast<double>(i + 1) / dashes);
    cv::line(img, a + (b - a) * t0, a + (b - a) * t1, c, thick, cv::LINE_AA);
  }
}

cv::Scalar color_for(const std::string& features, int index) {
  // RGB order (images are RGB in memory).
  if (features == "stamo") return {214, 39, 40};
  if (features == "dense") return {31, 119, 180};
  if (features == "pixels") return {44, 160, 44};
  if (features == "state") return {148, 103, 189};
  if (features == "mean action") return {110, 110, 110};
  static const cv::Scalar extra[] = {{255, 127, 14}, {140, 86, 75}, {227, 119, 194}, {23, 190, 207}};
  return extra[index % 4];
}

}  // namespace

cv::Mat plot_probe(const ProbeReport& report, const std::string& title, const std::string& units) {
  const int w = 960, h = 600, left = 90, right = 260, top = 60, bottom = 70;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double s = report.display_scale();
  double ymax = 0;
  for (const auto& e : report.entries)
    if (std::isfinite(e.test_mse)) ymax = std::max(ymax, e.test_mse * s);
  if (!(ymax > 0)) ymax = 1;
  ymax *= 1.1;
  const int pw = w - left - right, ph = h - top - bottom;
  const auto& hz = report.horizons;
  auto xpos = [&](size_t i) {
    return left + (hz.size() <= 1 ? pw / 2 : static_cast<int>(pw * static_cast<double>(i) / (hz.size() - 1)));
  };
  auto ypos = [&](double v) { return top + ph - static_cast<int>(ph * v / ymax); };
  const cv::Scalar black(0, 0, 0), grid(225, 225, 225);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  // Grid and y ticks.
  const double raw_step = ymax / 5;
  const double mag = std::pow(10.0, std::floor(std::log10(raw_step)));
  const double step = raw_step / mag < 2 ? 2 * mag : raw_step / mag < 5 ? 5 * mag : 10 * mag;
  for (double v = 0; v <= ymax + 1e-12; v += step) {
    const int y = ypos(v);
    cv::line(img, {left, y}, {left + pw, y}, grid, 1);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", v);
    cv::putText(img, buf, {left - 50, y + 5}, font, 0.45, black, 1, cv::LINE_AA);
  }
  for (size_t i = 0; i < hz.size(); ++i) {
    const int x = xpos(i);
    cv::line(img, {x, top}, {x, top + ph}, grid, 1);
    cv::putText(img, std::to_string(hz[i]), {x - 5, top + ph + 20}, font, 0.5, black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {left + pw, top + ph}, black, 1);
  cv::putText(img, "horizon k (steps between the two frames)", {left + pw / 2 - 170, h - 22}, font, 0.55,
              black, 1, cv::LINE_AA);
  // Vertical y label, drawn on a rotated strip.
  {
    const std::string yl = "held-out MSE per action element [" + scale_text(s) + units + "]";
    cv::Mat strip(30, ph, CV_8UC3, cv::Scalar(255, 255, 255));
    // Centred from the measured text width (a per-character guess cut the end off).
    double scale = 0.5;
    int baseline = 0;
    cv::Size ts = cv::getTextSize(yl, font, scale, 1, &baseline);
    if (ts.width > ph - 4) {
      scale *= static_cast<double>(ph - 4) / ts.width;
      ts = cv::getTextSize(yl, font, scale, 1, &baseline);
    }
    cv::putText(strip, yl, {std::max(0, (ph - ts.width) / 2), 20}, font, scale, black, 1, cv::LINE_AA);
    cv::Mat rot;
    cv::rotate(strip, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
    rot.copyTo(img(cv::Rect(5, top, 30, ph)));
  }
  cv::putText(img, title, {left, 35}, font, 0.65, black, 2, cv::LINE_AA);
  // Lines and legend.
  const auto rows = report.rows();
  int ly = top + 10;
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto& [f, hd] = rows[r];
    const cv::Scalar c = color_for(f, static_cast<int>(r));
    const bool dashed = hd == "linear" || f == "mean action";
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < hz.size(); ++i) {
      const double v = report.mse(f, hd, hz[i]);
      if (std::isfinite(v)) pts.emplace_back(xpos(i), ypos(v * s));
    }
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      if (dashed)
        dashed_line(img, pts[i], pts[i + 1], c, 2);
      else
        cv::line(img, pts[i], pts[i + 1], c, 2, cv::LINE_AA);
    }
    for (const auto& p : pts) {
      if (hd == "mlp")
        cv::circle(img, p, 4, c, cv::FILLED, cv::LINE_AA);
      else
        cv::rectangle(img, p - cv::Point(3, 3), p + cv::Point(3, 3), c, cv::FILLED);
    }
    const int lx = left + pw + 15;
    if (dashed)
      dashed_line(img, {lx, ly}, {lx + 30, ly}, c, 2);
    else
      cv::line(img, {lx, ly}, {lx + 30, ly}, c, 2, cv::LINE_AA);
    const std::string label = hd == "-" ? f : f + " / " + hd;
    cv::putText(img, label, {lx + 38, ly + 5}, font, 0.48, black, 1, cv::LINE_AA);
    ly += 24;
  }
  return img;
}

}  // namespace stamo
