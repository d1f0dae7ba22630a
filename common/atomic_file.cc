#include "stamo/common/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>

#include "stamo/common/fault.h"

namespace stamo {
namespace fs = std::filesystem;

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

std::string errno_text(int e) { return std::strerror(e); }

/// 64 random bits for a temporary name (not a model seed: uniqueness only).
uint64_t random_token() {
  std::random_device rd;
  return (static_cast<uint64_t>(rd()) << 32) ^ rd();
}

bool exists_no_follow(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() != fs::file_type::not_found && !ec;
}

/// Writes all of `bytes` to `fd`; false on error (errno set).
bool write_all(int fd, std::string_view bytes) {
  const char* p = bytes.data();
  size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  return true;
}

/// rename without replacing: renameat2(RENAME_NOREPLACE), else link + unlink. Returns 0 or an errno.
int rename_noreplace(const fs::path& from, const fs::path& to) {
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return 0;
  const int e = errno;
  if (e != EINVAL && e != ENOSYS && e != ENOTSUP) return e;
  // The file system has no RENAME_NOREPLACE: a hard link fails with EEXIST just as atomically.
  if (::link(from.c_str(), to.c_str()) == 0) {
    ::unlink(from.c_str());
    return 0;
  }
  const int le = errno;
  if (le == EEXIST) return EEXIST;
  // No hard links either (some FUSE/network file systems): check, then rename (a narrow race).
  if (exists_no_follow(to)) return EEXIST;
  if (::rename(from.c_str(), to.c_str()) == 0) return 0;
  return errno;
}

}  // namespace

OutputExistsError::OutputExistsError(const fs::path& p, std::string_view flag)
    : std::invalid_argument(quoted(p) + " exists already (use " + std::string(flag) +
                            " to replace it)"),
      path(p) {}

void check_output(const fs::path& path, bool force, std::string_view flag) {
  if (!force && exists_no_follow(path)) throw OutputExistsError(path, flag);
}

void AtomicWriteOptions::validate() const {
  if (force_flag.empty() || force_flag.size() > 64)
    throw std::invalid_argument("AtomicWriteOptions: force_flag must be 1 to 64 bytes, got " +
                                std::to_string(force_flag.size()));
}

AtomicFile::AtomicFile(fs::path destination, AtomicWriteOptions options)
    : dest_(std::move(destination)), opt_(std::move(options)) {
  opt_.validate();
  if (dest_.empty() || !dest_.has_filename())
    throw std::invalid_argument("output path " + quoted(dest_) + " names no file");
  check_output(dest_, opt_.force, opt_.force_flag);
  const fs::path dir = dest_.has_parent_path() ? dest_.parent_path() : fs::path(".");
  if (opt_.create_parent && dest_.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create folder " + quoted(dir) + ": " + ec.message());
  }
  std::string name = dest_.filename().string();
  if (name.size() > 100) name.resize(100);  // keep the temporary name under NAME_MAX
  std::string ext = dest_.extension().string();
  if (ext.size() > 32) ext.clear();
  for (int attempt = 0; attempt < 16; ++attempt) {
    char token[40];
    std::snprintf(token, sizeof token, "%ld-%016llx", static_cast<long>(::getpid()),
                  static_cast<unsigned long long>(random_token()));
    tmp_ = dir / ("." + name + "." + token + ".tmp" + ext);
    const int fd = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return;
    }
    if (errno != EEXIST)
      throw std::runtime_error("cannot create a temporary file in " + quoted(dir) + " for " +
                               quoted(dest_) + ": " + errno_text(errno));
  }
  throw std::runtime_error("cannot find a free temporary name in " + quoted(dir));
}

AtomicFile::~AtomicFile() {
  if (!committed_ && !tmp_.empty()) {
    std::error_code ec;
    fs::remove(tmp_, ec);
  }
}

void AtomicFile::write(std::string_view bytes) {
  const int fd = ::open(tmp_.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot write " + quoted(tmp_) + ": " + errno_text(errno));
  const bool ok = write_all(fd, bytes);
  const int e = errno;
  ::close(fd);
  if (!ok) throw std::runtime_error("cannot write " + quoted(tmp_) + ": " + errno_text(e));
}

void AtomicFile::commit() {
  if (committed_) throw std::logic_error("AtomicFile::commit called twice for " + quoted(dest_));
  auto fail = [&](const std::string& what) {
    std::error_code ec;
    fs::remove(tmp_, ec);
    tmp_.clear();
    throw std::runtime_error(what);
  };
  std::error_code ec;
  if (!fs::is_regular_file(tmp_, ec))
    fail("the temporary file " + quoted(tmp_) + " for " + quoted(dest_) + " is gone");
  try {
    sync_file(tmp_);
  } catch (const std::runtime_error& e) {
    fail(e.what());
  }
  fault_point("atomic.before_rename");
  if (opt_.force) {
    if (::rename(tmp_.c_str(), dest_.c_str()) != 0)
      fail("cannot rename " + quoted(tmp_) + " to " + quoted(dest_) + ": " + errno_text(errno));
  } else {
    const int e = rename_noreplace(tmp_, dest_);
    if (e == EEXIST) {
      fs::remove(tmp_, ec);
      tmp_.clear();
      throw OutputExistsError(dest_, opt_.force_flag);
    }
    if (e != 0) fail("cannot rename " + quoted(tmp_) + " to " + quoted(dest_) + ": " + errno_text(e));
  }
  committed_ = true;
  sync_directory(dest_.has_parent_path() ? dest_.parent_path() : fs::path("."));
}

void write_file_atomic(const fs::path& path, std::string_view bytes, const AtomicWriteOptions& options) {
  AtomicFile f(path, options);
  f.write(bytes);
  f.commit();
}

void write_file_atomic_with(const fs::path& path, const std::function<void(const fs::path&)>& write,
                            const AtomicWriteOptions& options) {
  AtomicFile f(path, options);
  write(f.temp_path());
  f.commit();
}

bool rename_no_replace(const fs::path& from, const fs::path& to) {
  const int e = rename_noreplace(from, to);
  if (e == EEXIST) return false;
  if (e != 0) throw std::runtime_error("cannot rename " + quoted(from) + " to " + quoted(to) + ": " + errno_text(e));
  return true;
}

bool is_atomic_temp_name(std::string_view name) {
  if (name.empty() || name.front() != '.') return false;
  // ".<name>.<pid>-<16 hex>.tmp<ext>"
  for (size_t at = name.find(".tmp"); at != std::string_view::npos; at = name.find(".tmp", at + 1)) {
    if (at < 17 || name[at - 17] != '-') continue;
    bool hex = true;
    for (size_t i = at - 16; i < at; ++i)
      hex = hex && ((name[i] >= '0' && name[i] <= '9') || (name[i] >= 'a' && name[i] <= 'f'));
    if (hex) return true;
  }
  return false;
}

void sync_file(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + quoted(path) + " to sync it: " + errno_text(errno));
  const int r = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  if (r != 0) throw std::runtime_error("cannot sync " + quoted(path) + ": " + errno_text(e));
}

void sync_directory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open folder " + quoted(dir) + " to sync it: " + errno_text(errno));
  const int r = ::fsync(fd);
  const int e = errno;
  ::close(fd);
  // Some file systems refuse fsync on folders (EINVAL); the rename itself is still atomic there.
  if (r != 0 && e != EINVAL && e != EROFS)
    throw std::runtime_error("cannot sync folder " + quoted(dir) + ": " + errno_text(e));
}

std::string read_file_capped(const fs::path& path, std::uintmax_t max_bytes, std::string_view what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot read " + std::string(what) + " " + quoted(path) + ": " + errno_text(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw std::runtime_error(std::string(what) + " " + quoted(path) + " is not a regular file");
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw std::runtime_error(std::string(what) + " " + quoted(path) + " has " + std::to_string(st.st_size) +
                             " bytes, more than the limit " + std::to_string(max_bytes));
  }
  std::string out;
  out.resize(static_cast<size_t>(st.st_size));
  size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  // The file may have grown since fstat: one more byte means it is now over the limit or changing.
  char extra = 0;
  const ssize_t more = got == out.size() ? ::read(fd, &extra, 1) : 0;
  ::close(fd);
  out.resize(got);
  if (more > 0 && out.size() + 1 > max_bytes)
    throw std::runtime_error(std::string(what) + " " + quoted(path) + " grew past the limit " +
                             std::to_string(max_bytes) + " bytes while being read");
  if (more > 0) throw std::runtime_error(std::string(what) + " " + quoted(path) + " changed while being read");
  return out;
}

}  // namespace stamo
