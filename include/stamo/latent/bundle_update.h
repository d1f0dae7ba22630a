#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "stamo/latent/bundle.h"

namespace stamo {

/// A file written into a bundle folder by BundleUpdate::stage and not yet listed by
/// its manifest.
struct StagedFile {
  std::string name;  ///< plain file name inside the bundle folder
  std::string hash;  ///< file_hash (SHA-256) of its content
};

/// What BundleUpdate::commit did.
struct BundleCommit {
  Manifest manifest;                 ///< the manifest now in place
  std::vector<std::string> removed;  ///< files the old manifest listed and the new one does not (deleted)
};

/// One all-or-nothing change of a model bundle (the protocol of docs/bundle-format.md):
///
///  1. stage(): each new file is written under a unique temporary name, synced, and
///     renamed to a name no file in the folder has (the given name if free, else
///     "<stem>.<12 hex of its SHA-256><ext>"). Files the manifest lists are never
///     written.
///  2. commit(edit): under an exclusive lock on the folder (flock; concurrent commits
///     wait for each other), the manifest is read again (what others committed
///     meanwhile is kept), edit() changes it (naming the staged files, e.g. with
///     add_part / set_encoder), every file it lists is verified (present, SHA-256
///     equal), and the new manifest replaces the old one by an atomic rename: the
///     commit point.
///  3. the files the old manifest listed and the new one does not are deleted.
///
/// A crash before the commit point leaves the old bundle as it was (plus unlisted
/// staged or temporary files); after it, the new bundle is complete. A reader that
/// read the old manifest just before a commit may find an old file deleted under it:
/// it reports a missing file and can read again.
///
/// Fault points (fault.h): "bundle.staged" (after each staged file is in place),
/// "bundle.before_manifest" (edit applied and verified, manifest not yet written),
/// "bundle.manifest_written" (new manifest synced under its temporary name, not yet
/// renamed), "bundle.committed" (new manifest in place, old files not yet deleted).
class BundleUpdate {
 public:
  /// Starts a change of the bundle in `dir`; throws std::runtime_error unless
  /// `dir`/manifest.json exists.
  explicit BundleUpdate(std::filesystem::path dir);
  /// Deletes the staged files if commit() was not reached (an exception unwound it).
  ~BundleUpdate();
  BundleUpdate(const BundleUpdate&) = delete;
  BundleUpdate& operator=(const BundleUpdate&) = delete;

  const std::filesystem::path& dir() const { return dir_; }

  /// Stages a new file for the plain file name `name` ("head_linear.json"):
  /// `write(temp_path)` writes the whole content at `temp_path` (which keeps the
  /// extension of `name`). Returns the name it got and its hash. Throws
  /// std::invalid_argument for a name that is not plain, std::runtime_error on I/O.
  StagedFile stage(const std::string& name,
                   const std::function<void(const std::filesystem::path& temp)>& write);
  /// stage() with the content given as bytes.
  StagedFile stage_bytes(const std::string& name, std::string_view bytes);

  /// Commits (steps 2 and 3 above). `edit` may throw to abandon the change (nothing
  /// is written then; the staged files are deleted by the destructor). Call once.
  BundleCommit commit(const std::function<void(Manifest&)>& edit);

 private:
  std::filesystem::path dir_;
  std::vector<std::string> staged_;
  bool committed_ = false;
};

/// What rehash_bundle did.
struct RehashResult {
  std::vector<std::string> rehashed;  ///< roles ("encoder", "parts.head_linear", ...) moved to SHA-256
  bool changed = false;               ///< a new manifest was committed
  Manifest manifest;                  ///< the manifest now in place
};

/// Moves a bundle written before SHA-256 to SHA-256 (`stamo bundle rehash`): every
/// listed file with a legacy 16-digit FNV-1a hash is checked against it (a file whose
/// FNV-1a differs is refused, std::runtime_error naming the file and both hashes: it
/// changed after its manifest was written, and rehashing would hide that), then gets
/// its SHA-256. The encoder keeps its old hash as its id, so parts and model files
/// that name it stay valid unchanged; no model file is written. Commits through
/// BundleUpdate; a bundle already on SHA-256 is verified and left as it is.
RehashResult rehash_bundle(const std::filesystem::path& dir);

}  // namespace stamo
