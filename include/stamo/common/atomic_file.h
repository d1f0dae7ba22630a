#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace stamo {

/// Thrown when an output file exists and replacing it was not allowed. It is the
/// answer to bad input (the user named an existing file without `--force`), hence
/// a std::invalid_argument: the CLI reports it as a one-line usage error (exit 2).
struct OutputExistsError : std::invalid_argument {
  OutputExistsError(const std::filesystem::path& path, std::string_view flag);
  std::filesystem::path path;  ///< the existing output
};

/// How an atomic write treats an existing destination.
struct AtomicWriteOptions {
  /// Replace an existing destination. When false an existing destination is an
  /// OutputExistsError, checked again at the rename itself (no window for a race).
  bool force = false;
  /// The flag named in the refusal ("'out.h5' exists already (use --force to replace it)").
  std::string force_flag = "--force";
  /// Create the destination's folder (and its parents) if missing.
  bool create_parent = true;
  /// Throws std::invalid_argument when force_flag is empty or longer than 64 bytes (it is echoed
  /// in refusals).
  void validate() const;
};

/// Throws OutputExistsError naming `path` and `flag` if anything (a file, a folder, a
/// dangling symlink) exists at `path` and `force` is false. Commands call it before their
/// work so that a refusal costs nothing; AtomicFile::commit checks again.
void check_output(const std::filesystem::path& path, bool force, std::string_view flag = "--force");

/// A file written under a unique temporary name in its destination's folder and
/// renamed onto the destination by commit(): readers see the old file or the whole
/// new one, never a part. The temporary name is
/// "<folder>/.<name>.<pid>-<16 hex>.tmp<ext>" (it keeps the destination's extension, so
/// writers that pick a format by extension, such as cv::imwrite, work on it); it is
/// created empty (O_EXCL, mode 0666 & ~umask) by the constructor. Destroying an
/// AtomicFile that was not committed removes the temporary file. Not thread-safe; one
/// object per file being written.
class AtomicFile {
 public:
  /// Throws OutputExistsError (destination exists, !options.force) or
  /// std::runtime_error naming the folder if the temporary file cannot be created.
  explicit AtomicFile(std::filesystem::path destination, AtomicWriteOptions options = {});
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// The destination.
  const std::filesystem::path& path() const { return dest_; }
  /// Where to write the content (by path: any writer that truncates or replaces it).
  const std::filesystem::path& temp_path() const { return tmp_; }
  /// Replaces the temporary file's content with `bytes` (write + check).
  void write(std::string_view bytes);
  /// Flushes the temporary file to disk (fsync), renames it onto the destination
  /// (refusing an existing one unless force: renameat2 RENAME_NOREPLACE, or link +
  /// unlink where the file system lacks it) and fsyncs the folder. Throws
  /// OutputExistsError or std::runtime_error naming both paths; on failure the
  /// temporary file is removed. Fault point "atomic.before_rename" (see fault.h).
  void commit();
  bool committed() const { return committed_; }

 private:
  std::filesystem::path dest_, tmp_;
  AtomicWriteOptions opt_;
  bool committed_ = false;
};

/// Writes `bytes` to `path` through an AtomicFile.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes,
                       const AtomicWriteOptions& options = {});

/// Calls `write(temp_path)` (which must leave the whole content at that path, e.g. an
/// HDF5 or torch writer) and commits; an exception from `write` removes the temporary
/// file and propagates.
void write_file_atomic_with(const std::filesystem::path& path,
                            const std::function<void(const std::filesystem::path& temp)>& write,
                            const AtomicWriteOptions& options = {});

/// Renames `from` to `to` unless something exists at `to` (renameat2 RENAME_NOREPLACE, or
/// link + unlink where the file system lacks it): true if renamed, false if `to` exists.
/// Throws std::runtime_error naming both paths on any other failure.
bool rename_no_replace(const std::filesystem::path& from, const std::filesystem::path& to);

/// Whether `name` (a file name, not a path) looks like a temporary file of AtomicFile.
bool is_atomic_temp_name(std::string_view name);

/// fsync of a file's content, by path; throws std::runtime_error naming it.
void sync_file(const std::filesystem::path& path);
/// fsync of a folder (makes a rename or unlink in it durable); throws std::runtime_error.
void sync_directory(const std::filesystem::path& dir);

/// Reads a whole regular file, refusing (std::runtime_error naming the file, `what`, its
/// size and the cap) one larger than `max_bytes` before reading anything.
std::string read_file_capped(const std::filesystem::path& path, std::uintmax_t max_bytes,
                             std::string_view what = "file");

}  // namespace stamo
