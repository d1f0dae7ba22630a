#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "stamo/latent/encoder.h"
#include "stamo/latent/hash.h"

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
/// Hashes are file_hash() (FNV-1a 64, 16 hex digits) of the file's content.
/// Unknown keys are kept: at the top level in Manifest::extra, inside a part
/// in PartSpec::extra.

/// Manifest schema written by this version; newer ones are refused.
inline constexpr int kManifestSchemaVersion = 1;
/// File name of the manifest inside a bundle directory.
inline constexpr const char* kManifestFileName = "manifest.json";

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
  std::string file;         ///< relative to the bundle directory
  std::string hash;         ///< file_hash of `file`
  std::string sidecar;      ///< torchscript: JSON sidecar ("" = `file` + ".json" if it exists)
  std::string sidecar_hash; ///< file_hash of the sidecar ("" = not checked)
};

/// The robot's action space.
struct ActionSpec {
  int dim = 0;
  std::vector<double> low, high;  ///< per-dimension bounds, size dim each
  std::string meaning;            ///< human-readable ("end-effector xy displacement (m)")
};

/// A trained part of the bundle (head, forward, latents, predictor, ...).
struct PartSpec {
  std::string file;          ///< relative to the bundle directory ("" = no file)
  std::string hash;          ///< file_hash of `file`
  /// EncoderSpec::hash (the encoder *file* hash in the manifest, not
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
  /// error messages. Throws std::runtime_error on malformed JSON, a missing
  /// or ill-typed key, a schema_version newer than kManifestSchemaVersion, or
  /// inconsistent values (action bounds of the wrong size or low > high,
  /// non-positive image size, tokens, dim or chunk).
  static Manifest from_json(const std::string& text, const std::string& origin = "manifest");

  bool has_part(const std::string& name) const { return parts.count(name) != 0; }
  /// Throws std::runtime_error naming the part and the parts present.
  const PartSpec& part(const std::string& name) const;
};

/// Reads `dir`/manifest.json; throws std::runtime_error naming the file.
Manifest read_manifest(const std::filesystem::path& dir);
/// Writes `dir`/manifest.json atomically (temporary file + rename), creating
/// `dir` if needed.
void write_manifest(const std::filesystem::path& dir, const Manifest& m);

/// One file listed by a manifest and the outcome of its hash check.
struct FileCheck {
  std::string role;      ///< "encoder", "encoder.sidecar", "parts.head", ...
  std::string file;      ///< as listed (relative)
  std::string expected;  ///< hash in the manifest
  std::string actual;    ///< hash of the file on disk ("" if missing)
  bool exists = false;
  bool ok() const { return exists && (expected.empty() || expected == actual); }
};

/// Checks every file the manifest lists (encoder, sidecar if hashed, parts
/// with a file); never throws for a missing or changed file.
std::vector<FileCheck> check_files(const std::filesystem::path& dir, const Manifest& m);

/// Throws std::runtime_error for the first listed file that is missing or
/// whose content hash differs, naming the file, the expected and actual hash.
void verify(const std::filesystem::path& dir, const Manifest& m);

/// Throws std::runtime_error unless part `name` exists and was trained for
/// the bundle's encoder (its encoder_hash equals m.encoder.hash), naming both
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
/// hash of `dir`/`file` (and of the sidecar if given). For writing bundles.
void set_encoder(const std::filesystem::path& dir, Manifest& m, const EncoderInfo& info,
                 const std::string& file, const std::string& sidecar = "");

/// Records `dir`/`file` as part `name`: its hash now, trained for
/// m.encoder.hash, with free-form `extra_json` (a JSON object text). For
/// writing bundles; call write_manifest afterwards.
void add_part(const std::filesystem::path& dir, Manifest& m, const std::string& name,
              const std::string& file, const std::string& extra_json = "{}");

}  // namespace stamo
