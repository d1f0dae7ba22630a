#include "cli_util.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.h"

namespace stamo::cli {

ProgressBar::ProgressBar(std::string label, long total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), tty_(isatty(fileno(stderr)) != 0),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::update(long done, const std::string& suffix) {
  const double frac = static_cast<double>(done) / static_cast<double>(total_);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = done > 0 ? secs * (1.0 - frac) / frac : 0.0;
  if (tty_) {
    const int width = 30;
    const int filled = static_cast<int>(frac * width);
    std::string bar(filled, '#');
    bar += std::string(width - filled, '.');
    std::fprintf(stderr, "\r%s [%s] %ld/%ld %.0fs eta %.0fs %s\033[K", label_.c_str(), bar.c_str(),
                 done, total_, secs, eta, suffix.c_str());
    std::fflush(stderr);
  } else {
    const long decile = static_cast<long>(frac * 10);
    if (decile != last_decile_) {
      last_decile_ = decile;
      std::fprintf(stderr, "%s %3.0f%% %ld/%ld %.0fs eta %.0fs %s\n", label_.c_str(), frac * 100,
                   done, total_, secs, eta, suffix.c_str());
    }
  }
}

void ProgressBar::finish(const std::string& suffix) {
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "%s%s done %ld in %.1fs %s\n", tty_ ? "\r" : "", label_.c_str(), total_,
               secs, suffix.c_str());
}

cv::Mat read_rgb(const std::filesystem::path& path) {
  require_file(path, "image");
  cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw UsageError("cannot decode image '" + path.string() + "'");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void write_rgb(const std::filesystem::path& path, const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3) throw std::runtime_error("write_rgb: not an RGB image");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = path.string() + ".partial" + path.extension().string();
  if (!cv::imwrite(tmp.string(), bgr))
    throw UsageError("cannot write image '" + path.string() + "'");
  std::filesystem::rename(tmp, path);
}

void require_file(const std::filesystem::path& path, const std::string& what) {
  if (!std::filesystem::exists(path))
    throw UsageError(what + " '" + path.string() + "' does not exist");
}

void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path tmp = path.string() + ".partial";
  {
    std::ofstream out(tmp);
    if (!out) throw UsageError("cannot write '" + path.string() + "'");
    out << text;
    if (!out) throw UsageError("cannot write '" + path.string() + "'");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace stamo::cli
