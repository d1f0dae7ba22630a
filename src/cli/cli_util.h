#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <filesystem>
#include <functional>
#include <optional>
#include <initializer_list>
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

/// ProgressBars for a library call that reports `progress(done, total)`: a bar starts at the
/// first report of a pass (when the total is known) and finishes when done reaches total, so a
/// call that makes several passes shows one bar each.
class LazyProgress {
 public:
  explicit LazyProgress(std::string label) : label_(std::move(label)) {}
  /// Reports progress, with an optional suffix ("loss 0.012").
  void update(int done, int total, const std::string& suffix = "");
  /// update() as a callback for a library function; valid while this object lives.
  std::function<void(int, int)> callback();
  /// Finishes a bar left open (a pass that stopped early).
  void finish();

 private:
  std::string label_;
  std::optional<ProgressBar> bar_;
};

/// Reads an image file as RGB CV_8UC3; throws UsageError naming the file.
cv::Mat read_rgb(const std::filesystem::path& path);
/// Writes an RGB CV_8UC3 image (PNG/JPEG by extension) atomically (AtomicFile: unique
/// temporary name, fsync, rename); an existing file is replaced only with `force`
/// (else OutputExistsError naming the file and --force). Throws UsageError naming the
/// file if it cannot be encoded.
void write_rgb(const std::filesystem::path& path, const cv::Mat& rgb, bool force);
/// Throws UsageError if `path` does not exist, naming `what` and the path.
void require_file(const std::filesystem::path& path, const std::string& what);
/// Writes text to `path` atomically; an existing file is replaced only with `force`.
void write_text_atomic(const std::filesystem::path& path, const std::string& text, bool force);
/// Writes text to `path` atomically, replacing an existing file (kept for `stamo request --out`
/// until it takes --force; new callers pass `force`).
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

/// Adds the `--force` flag ("Replace existing output files") to a command.
void add_force_flag(CLI::App* cmd, bool& force);
/// Refuses (OutputExistsError: one line naming the file and --force, exit 2) every
/// non-empty path in `outputs` that exists, unless `force`. Commands call it before
/// their work, so a refusal costs nothing; the atomic writes check again.
void check_outputs(std::initializer_list<std::filesystem::path> outputs, bool force);
/// Refuses (UsageError naming the bundle, the part and --force) to replace a part the
/// bundle in `dir` lists already, unless `force`.
void check_new_part(const std::filesystem::path& dir, const std::string& part, bool force);

}  // namespace stamo::cli
