#include "stamo/latent/bundle_update.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/common/fault.h"
#include "stamo/common/hash.h"
#include "stamo/common/text.h"

namespace stamo {
namespace fs = std::filesystem;

namespace {

/// An exclusive flock on a folder, held for the object's lifetime.
class FolderLock {
 public:
  explicit FolderLock(const fs::path& dir) {
    fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd_ < 0)
      throw std::runtime_error("cannot open bundle folder '" + dir.string() + "': " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd_);
      throw std::runtime_error("cannot lock bundle folder '" + dir.string() + "': " + std::strerror(e));
    }
  }
  ~FolderLock() { ::close(fd_); }  // closing releases the lock
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

/// Every file name a manifest lists.
std::set<std::string> listed_files(const Manifest& m) {
  std::set<std::string> out;
  if (!m.encoder.file.empty()) out.insert(m.encoder.file);
  if (!m.encoder.sidecar.empty()) out.insert(m.encoder.sidecar);
  else if (!m.encoder.file.empty()) out.insert(m.encoder.file + ".json");  // the default sidecar, if any
  for (const auto& [name, p] : m.parts)
    if (!p.file.empty()) out.insert(p.file);
  return out;
}

bool exists_no_follow(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() != fs::file_type::not_found && !ec;
}

}  // namespace

BundleUpdate::BundleUpdate(fs::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  if (!fs::is_regular_file(dir_ / kManifestFileName, ec))
    throw std::runtime_error("'" + dir_.string() + "' is not a model bundle (no " + kManifestFileName + ")");
}

BundleUpdate::~BundleUpdate() {
  if (committed_) return;
  std::error_code ec;
  for (const auto& name : staged_) fs::remove(dir_ / name, ec);
}

StagedFile BundleUpdate::stage(const std::string& name, const std::function<void(const fs::path&)>& write) {
  const std::string problem = plain_file_name_problem(name);
  if (!problem.empty())
    throw std::invalid_argument("bundle file name '" + escape_for_message(name) + "' " + problem);
  if (name == kManifestFileName) throw std::invalid_argument("a bundle part cannot be named manifest.json");
  AtomicWriteOptions o;
  o.force = true;          // never committed onto `name`: renamed below to a free name
  o.create_parent = false;
  AtomicFile tmp(dir_ / name, o);
  write(tmp.temp_path());
  sync_file(tmp.temp_path());
  StagedFile out;
  out.hash = file_hash(tmp.temp_path());
  const fs::path n(name);
  const std::string stem = n.stem().string(), ext = n.extension().string();
  for (const std::string& cand : {name, stem + "." + out.hash.substr(0, 12) + ext, stem + "." + out.hash + ext}) {
    const fs::path target = dir_ / cand;
    if (exists_no_follow(target)) {
      std::error_code ec;
      if (fs::is_regular_file(target, ec) && !fs::is_symlink(target, ec) && file_hash(target) == out.hash) {
        out.name = cand;  // the same content is there already (listed or left by an earlier run)
        break;
      }
      continue;
    }
    if (rename_no_replace(tmp.temp_path(), target)) {
      out.name = cand;
      staged_.push_back(cand);
      break;
    }
  }
  if (out.name.empty())
    throw std::runtime_error("no free name for bundle file '" + name + "' in '" + dir_.string() + "'");
  sync_directory(dir_);
  fault_point("bundle.staged");
  return out;
}

StagedFile BundleUpdate::stage_bytes(const std::string& name, std::string_view bytes) {
  return stage(name, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw std::runtime_error("cannot write '" + tmp.string() + "'");
  });
}

BundleCommit BundleUpdate::commit(const std::function<void(Manifest&)>& edit) {
  if (committed_) throw std::logic_error("BundleUpdate::commit called twice for '" + dir_.string() + "'");
  BundleCommit out;
  {
    FolderLock lock(dir_);
    const Manifest old = read_manifest(dir_);
    Manifest next = old;
    edit(next);
    verify(dir_, next);
    fault_point("bundle.before_manifest");
    AtomicWriteOptions o;
    o.force = true;
    o.create_parent = false;
    {
      // write_manifest, with the fault point between the synced temporary file and the rename.
      const std::string text = next.to_json();
      (void)Manifest::from_json(text, (dir_ / kManifestFileName).string());  // what readers will parse
      AtomicFile f(dir_ / kManifestFileName, o);
      f.write(text);
      sync_file(f.temp_path());
      fault_point("bundle.manifest_written");
      f.commit();
    }
    committed_ = true;
    fault_point("bundle.committed");
    const std::set<std::string> keep = listed_files(next);
    std::error_code ec;
    for (const std::string& f : listed_files(old))
      if (!keep.count(f) && fs::remove(dir_ / f, ec)) out.removed.push_back(f);
    if (!out.removed.empty()) sync_directory(dir_);
    out.manifest = std::move(next);
  }
  return out;
}

RehashResult rehash_bundle(const fs::path& dir) {
  RehashResult r;
  const Manifest before = read_manifest(dir);
  bool legacy = false;
  for (const FileCheck& c : check_files(dir, before)) legacy = legacy || c.legacy();
  if (!legacy) {
    verify(dir, before);
    r.manifest = before;
    return r;
  }
  BundleUpdate up(dir);
  auto upgrade = [&](const std::string& role, const std::string& file, std::string& hash) {
    if (hash.size() != kLegacyHashDigits) return;
    const fs::path p = dir / file;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      throw std::runtime_error("bundle file '" + p.string() + "' (" + role + ") is missing; not rehashed");
    const std::string fnv = file_fnv1a64(p);
    if (fnv != hash)
      throw std::runtime_error("bundle file '" + p.string() + "' (" + role + ") has FNV-1a hash " + fnv +
                               " but the manifest says " + hash +
                               ": it changed after the manifest was written; not rehashed");
    hash = file_hash(p);
    r.rehashed.push_back(role);
  };
  BundleCommit c = up.commit([&](Manifest& m) {
    r.rehashed.clear();
    if (m.encoder.id.empty()) m.encoder.id = m.encoder.hash;  // parts and predictor files name the old hash
    upgrade("encoder", m.encoder.file, m.encoder.hash);
    upgrade("encoder.sidecar", m.encoder.sidecar.empty() ? m.encoder.file + ".json" : m.encoder.sidecar,
            m.encoder.sidecar_hash);
    for (auto& [name, part] : m.parts)
      if (!part.file.empty()) upgrade("parts." + name, part.file, part.hash);
  });
  r.changed = true;
  r.manifest = std::move(c.manifest);
  return r;
}

}  // namespace stamo
