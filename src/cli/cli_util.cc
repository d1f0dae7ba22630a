#include "cli_util.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/latent/bundle.h"
#include "stamo/common/timing.h"

namespace stamo::cli {

ProgressBar::ProgressBar(std::string label, long total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), tty_(isatty(fileno(stderr)) != 0),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::update(long done, const std::string& suffix) {
  const double frac = static_cast<double>(done) / static_cast<double>(total_);
  const double secs =
      seconds_since(start_);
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
      seconds_since(start_);
  std::fprintf(stderr, "%s%s done %ld in %.1fs %s\n", tty_ ? "\r" : "", label_.c_str(), total_,
               secs, suffix.c_str());
}

void LazyProgress::update(int done, int total, const std::string& suffix) {
  if (!bar_) bar_.emplace(label_, total);
  bar_->update(done, suffix);
  if (done >= total) finish();
}

std::function<void(int, int)> LazyProgress::callback() {
  return [this](int done, int total) { update(done, total); };
}

void LazyProgress::finish() {
  if (bar_) bar_->finish();
  bar_.reset();
}

cv::Mat read_rgb(const std::filesystem::path& path) {
  require_file(path, "image");
  cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (bgr.empty()) throw UsageError("cannot decode image '" + path.string() + "'");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void write_rgb(const std::filesystem::path& path, const cv::Mat& rgb, bool force) {
  if (rgb.empty() || rgb.type() != CV_8UC3) throw std::runtime_error("write_rgb: not an RGB image");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  AtomicWriteOptions o;
  o.force = force;
  AtomicFile f(path, o);  // the temporary name keeps the extension: imwrite picks the format by it
  bool ok = false;
  try {
    ok = cv::imwrite(f.temp_path().string(), bgr);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw UsageError("cannot write image '" + path.string() + "' (a .png or .jpg name in a writable folder?)");
  f.commit();
}

void require_file(const std::filesystem::path& path, const std::string& what) {
  if (!std::filesystem::exists(path))
    throw UsageError(what + " '" + path.string() + "' does not exist");
}

void write_text_atomic(const std::filesystem::path& path, const std::string& text, bool force) {
  AtomicWriteOptions o;
  o.force = force;
  write_file_atomic(path, text, o);
}

void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  write_text_atomic(path, text, true);
}

void add_force_flag(CLI::App* cmd, bool& force) {
  cmd->add_flag("--force", force, "Replace existing output files (without it an existing output is an error)");
}

void check_outputs(std::initializer_list<std::filesystem::path> outputs, bool force) {
  for (const auto& p : outputs)
    if (!p.empty()) check_output(p, force);
}

void check_new_part(const std::filesystem::path& dir, const std::string& part, bool force) {
  if (force) return;
  Manifest m;
  try {
    m = read_manifest(dir);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  if (m.has_part(part))
    throw UsageError("bundle '" + dir.string() + "' has a part '" + part + "' (" + m.part(part).file +
                     ") already (use --force to replace it)");
}

}  // namespace stamo::cli
