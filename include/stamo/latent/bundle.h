#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "stamo/common/hash.h"
#include "stamo/latent/encoder.h"

namespace stamo {

/// A model bundle is a directory with `manifest.json` and the files it lists
/// (paths relative to the directory). Example manifest:
///
///     {
///       "schema_version": 1,
///       "env": "push",
///       "image": {"width": 64, "height": 64, "camera": "top"},
///       "encoder": {"kind": "stamo-builtin", "tokens": 2, "dim": 32,
///                   "file": "encoder.pt", "hash": "0123456789abcdef",
///                   "sidecar": "", "sidecar_hash": ""},
///       "action": {"dim": 2, "low": [-0.05, -0.05], "high": [0.05, 0.05],
///                  "meaning": "end-effector xy displacement per step (m)"},
///       "chunk": 4,
///       "parts": {
///         "head": {"file": "head.json", "hash": "...", "encoder_hash": "0123456789abcdef",
///                  "kind": "ridge"}
///       }
///     }
///
/// Hashes are file_hash() (SHA-256, 64 hex digits) of the file's content; a
/// 16-digit hash is the FNV-1a of bundles written before SHA-256, refused by
/// verify() until `stamo bundle rehash` (rehash_bundle) rewrites it. Every file
/// name is a plain name inside the bundle folder (plain_file_name_problem).
/// Unknown keys are kept: at the top level in Manifest::extra, inside a part
/// in PartSpec::extra. docs/bundle-format.md describes the format and how
/// commands change a bundle all or nothing (bundle_update.h).

/// Manifest schema written by this version; newer ones are refused.
inline constexpr int kManifestSchemaVersion = 1;
/// File name of the manifest inside a bundle directory.
inline constexpr const char* kManifestFileName = "manifest.json";
/// Largest manifest read (bytes), checked before reading or parsing.
inline constexpr size_t kMaxManifestBytes = 1 << 20;
/// Deepest nesting of arrays/objects in a manifest, checked before parsing.
inline constexpr size_t kMaxManifestDepth = 32;
/// Digits of the FNV-1a 64 hashes of manifests written before SHA-256.
inline constexpr size_t kLegacyHashDigits = 16;

/// Size and camera of the images the bundle was trained on.
struct ImageSpec {
  int width = 64;
  int height = 64;
  std::string camera;  ///< camera name in the environment ("" if not applicable)
};

/// The encoder of a bundle.
struct EncoderSpec {
  std::string kind;         ///< "stamo-builtin" or "torchscript"
  int tokens = 2;           ///< T
  int dim = 0;              ///< D
  std::string file;         ///< plain file name inside the bundle directory
  std::string hash;         ///< file_hash of `file`
  std::string sidecar;      ///< torchscript: JSON sidecar ("" = `file` + ".json" if it exists)
  std::string sidecar_hash; ///< file_hash of the sidecar ("" = not checked)
  /// The identity parts name in their encoder_hash (and predictor files record): the
  /// hash the encoder had when they were trained. Equal to `hash` unless the bundle
  /// was rehashed from FNV-1a (then the old hash, kept so that parts and model files
  /// stay valid unchanged). JSON key "id", written only when it differs from "hash".
  std::string id;
};

/// The robot's action space.
struct ActionSpec {
  int dim = 0;
  std::vector<double> low, high;  ///< per-dimension bounds, size dim each
  std::string meaning;            ///< human-readable ("end-effector xy displacement (m)")
};

/// A trained part of the bundle (head, forward, latents, predictor, ...).
struct PartSpec {
  std::string file;          ///< plain file name inside the bundle directory ("" = no file)
  std::string hash;          ///< file_hash of `file`
  /// EncoderSpec::id (the encoder *file* identity in the manifest, not
  /// EncoderInfo::hash) of the encoder the part was trained for ("" = none).
  std::string encoder_hash;
  std::string extra = "{}";  ///< every other key of the part, as a JSON object text
};

/// The content of manifest.json.
struct Manifest {
  int schema_version = kManifestSchemaVersion;
  std::string env;
  ImageSpec image;
  EncoderSpec encoder;
  ActionSpec action;
  int chunk = 1;  ///< k: actions per latent motion
  std::map<std::string, PartSpec> parts;
  std::string extra = "{}";  ///< unknown top-level keys, as a JSON object text

  /// Pretty-printed JSON text.
  std::string to_json() const;
  /// Parses and validates manifest JSON; `origin` (a file name) goes into
  /// error messages. Throws std::runtime_error (one line, offending values
  /// escaped) on text over kMaxManifestBytes or nested deeper than
  /// kMaxManifestDepth (both before parsing), malformed JSON, a missing or
  /// ill-typed key, a schema_version newer than kManifestSchemaVersion,
  /// inconsistent values (action bounds of the wrong size or low > high,
  /// non-positive image size, tokens, dim or chunk), a file name that is not a
  /// plain name inside the bundle folder (encoder.file, encoder.sidecar,
  /// parts.<name>.file: empty where required, '/', '..', absolute, control
  /// characters), a part name with a control character, or a hash that is
  /// neither "" nor 64 (SHA-256) or 16 (legacy FNV-1a) lowercase hex digits.
  /// Safe on any input (the fuzzing entry point for manifests).
  static Manifest from_json(const std::string& text, const std::string& origin = "manifest");

  bool has_part(const std::string& name) const { return parts.count(name) != 0; }
  /// Throws std::runtime_error naming the part and the parts present.
  const PartSpec& part(const std::string& name) const;
};

/// Reads `dir`/manifest.json (refused above kMaxManifestBytes before reading);
/// throws std::runtime_error naming the file.
Manifest read_manifest(const std::filesystem::path& dir);
/// Writes `dir`/manifest.json atomically (unique temporary file, fsync, rename),
/// creating `dir` if needed. Replaces an existing manifest: commands that change
/// a bundle go through BundleUpdate (bundle_update.h), which calls this as its
/// commit point.
void write_manifest(const std::filesystem::path& dir, const Manifest& m);

/// One file listed by a manifest and the outcome of its hash check.
struct FileCheck {
  std::string role;      ///< "encoder", "encoder.sidecar", "parts.head", ...
  std::string file;      ///< as listed (relative)
  std::string expected;  ///< hash in the manifest
  std::string actual;    ///< hash of the file on disk ("" if missing)
  bool exists = false;
  bool ok() const { return exists && (expected.empty() || expected == actual); }
  /// The manifest's hash is a legacy FNV-1a one (the bundle needs `stamo bundle rehash`).
  bool legacy() const { return expected.size() == kLegacyHashDigits; }
};

/// Checks every file the manifest lists (encoder, sidecar if hashed, parts
/// with a file); never throws for a missing or changed file.
std::vector<FileCheck> check_files(const std::filesystem::path& dir, const Manifest& m);

/// Throws std::runtime_error for the first listed file that is missing or
/// whose content hash differs, naming the file, the expected and actual hash
/// (a legacy FNV-1a hash: naming `stamo bundle rehash`).
void verify(const std::filesystem::path& dir, const Manifest& m);

/// Throws std::runtime_error unless part `name` exists and was trained for
/// the bundle's encoder (its encoder_hash equals m.encoder.id), naming both
/// hashes. A part without an encoder_hash is accepted.
void check_part(const Manifest& m, const std::string& name);

/// Throws std::runtime_error unless a loaded encoder fits the manifest: same
/// kind, tokens, dim, and input width/height as the image spec; names both sides.
void check_encoder(const Manifest& m, const EncoderInfo& info);

/// Loads the bundle's encoder: reads the manifest, checks the encoder file's
/// hash, dispatches on encoder.kind ("torchscript" -> load_torchscript_encoder,
/// "stamo-builtin" -> load_stamo_encoder), then check_encoder. Throws
/// std::runtime_error naming the file or both sides of a mismatch.
std::unique_ptr<Encoder> load_encoder(const std::filesystem::path& dir);
/// Same, with a manifest already read from `dir`.
std::unique_ptr<Encoder> load_encoder(const std::filesystem::path& dir, const Manifest& m);

/// Fills m.encoder (and m.image width/height) from an encoder's info and the
/// hash of `dir`/`file` (and of the sidecar if given); the encoder's id becomes
/// its new hash. For writing bundles.
void set_encoder(const std::filesystem::path& dir, Manifest& m, const EncoderInfo& info,
                 const std::string& file, const std::string& sidecar = "");

/// Records `dir`/`file` as part `name`: its hash now, trained for
/// m.encoder.id, with free-form `extra_json` (a JSON object text). For
/// writing bundles; commit with BundleUpdate (or write_manifest) afterwards.
void add_part(const std::filesystem::path& dir, Manifest& m, const std::string& name,
              const std::string& file, const std::string& extra_json = "{}");

}  // namespace stamo
