#include "stamo/data/contact_sheet.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace stamo::data {

namespace {

/// Evenly spaced integers from 0 to n-1 (count of them, at most n, distinct).
std::vector<int> spread(int n, int count) {
  std::vector<int> out;
  if (n <= 0) return out;
  count = std::min(count, n);
  for (int j = 0; j < count; ++j) {
    const int v = count == 1 ? 0
                             : static_cast<int>(std::lround(static_cast<double>(j) * (n - 1) /
                                                            (count - 1)));
    if (out.empty() || v != out.back()) out.push_back(v);
  }
  return out;
}

void put_text(cv::Mat& img, const std::string& text, cv::Point origin, double scale) {
  cv::putText(img, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(235, 235, 235), 1,
              cv::LINE_AA);
}

}  // namespace

void ContactSheetOptions::validate() const {
  if (episodes <= 0 || frames <= 0 || cell <= 0 || cell > 1024 || separator < 0 || separator > 64)
    throw std::invalid_argument("contact_sheet: episodes " + std::to_string(episodes) + ", frames " +
                                std::to_string(frames) + ", cell " + std::to_string(cell) +
                                " must be positive (cell <= 1024, separator " + std::to_string(separator) +
                                " in [0, 64])");
}

cv::Mat contact_sheet(const Dataset& dataset, const ContactSheetOptions& o) {
  o.validate();
  const std::vector<int> rows = spread(dataset.num_episodes(), o.episodes);
  const int ncols = o.frames;
  const int label_w = o.labels ? 64 : 0;
  const int sep = o.separator;
  const int width = label_w + sep + ncols * (o.cell + sep);
  const int height = sep + static_cast<int>(rows.size()) * (o.cell + sep);
  cv::Mat sheet(height, width, CV_8UC3, cv::Scalar(40, 40, 40));
  const double aspect = static_cast<double>(dataset.meta().width) / std::max(1, dataset.meta().height);
  const int cw = aspect >= 1 ? o.cell : static_cast<int>(o.cell * aspect);
  const int ch = aspect >= 1 ? static_cast<int>(o.cell / aspect) : o.cell;
  for (size_t r = 0; r < rows.size(); ++r) {
    const Episode ep = dataset.episode(rows[r]);
    const int y = sep + static_cast<int>(r) * (o.cell + sep);
    if (o.labels) {
      std::string ep_label = "ep ", len_label = "T ";
      ep_label += std::to_string(rows[r]);
      len_label += std::to_string(ep.length());
      put_text(sheet, ep_label, {6, y + o.cell / 2 - 4}, 0.45);
      put_text(sheet, len_label, {6, y + o.cell / 2 + 14}, 0.4);
    }
    const std::vector<int> steps = spread(ep.length(), ncols);
    for (size_t c = 0; c < steps.size(); ++c) {
      const int x = label_w + sep + static_cast<int>(c) * (o.cell + sep);
      cv::Mat cell = sheet(cv::Rect(x, y, cw, ch));
      cv::resize(ep.images[static_cast<size_t>(steps[c])], cell, cell.size(), 0, 0,
                 cv::INTER_NEAREST);
      if (o.labels && o.cell >= 48) {
        std::string t = "t";
        t += std::to_string(steps[c]);
        int base = 0;
        const cv::Size ts = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.33, 1, &base);
        cv::rectangle(sheet, cv::Rect(x, y + ch - ts.height - 5, ts.width + 4, ts.height + 5),
                      cv::Scalar(0, 0, 0), cv::FILLED);
        put_text(sheet, t, {x + 2, y + ch - 3}, 0.33);
      }
    }
  }
  return sheet;
}

}  // namespace stamo::data
