#pragma once

#include <chrono>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

namespace stamo::cli {

/// A one-line progress bar on stderr (only redrawn when stderr is a terminal,
/// otherwise one line every 10%).
class ProgressBar {
 public:
  ProgressBar(std::string label, long total);
  /// Sets progress to `done` with an optional suffix ("loss 0.012").
  void update(long done, const std::string& suffix = "");
  void finish(const std::string& suffix = "");

 private:
  std::string label_;
  long total_;
  long last_decile_ = -1;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

/// Reads an image file as RGB CV_8UC3; throws UsageError naming the file.
cv::Mat read_rgb(const std::filesystem::path& path);
/// Writes an RGB CV_8UC3 image (PNG/JPEG by extension) atomically (tmp + rename);
/// throws UsageError naming the file.
void write_rgb(const std::filesystem::path& path, const cv::Mat& rgb);
/// Throws UsageError if `path` does not exist, naming `what` and the path.
void require_file(const std::filesystem::path& path, const std::string& what);
/// Writes text to `path` atomically.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

}  // namespace stamo::cli
