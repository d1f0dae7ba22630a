#include "stamo/latent/bundle.h"

#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "stamo/common/atomic_file.h"
#include "stamo/common/json_integer.h"
#include "stamo/common/json_text.h"
#include "stamo/common/text.h"

#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"

namespace stamo {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw std::runtime_error(origin + ": " + what);
}

const json& key(const json& j, const char* k, const std::string& origin, const std::string& where) {
  auto it = j.find(k);
  if (it == j.end()) fail(origin, "missing key '" + where + k + "'");
  return *it;
}

template <class T>
T get(const json& j, const char* k, const std::string& origin, const std::string& where) {
  const json& v = key(j, k, origin, where);
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (const auto x = json_integer<T>(v)) return *x;
    fail(origin, "key '" + where + k + "' must be an integer within [" + std::to_string(std::numeric_limits<T>::min()) +
                     ", " + std::to_string(std::numeric_limits<T>::max()) + "] (" + v.dump() + ")");
  }
  try {
    return v.get<T>();
  } catch (const json::exception&) {
    fail(origin, "key '" + where + k + "' has the wrong type (" + v.dump() + ")");
  }
}

template <class T>
T get_or(const json& j, const char* k, T fallback, const std::string& origin,
         const std::string& where) {
  if (!j.contains(k) || j.at(k).is_null()) return fallback;
  return get<T>(j, k, origin, where);
}

json parse_object(const std::string& text, const std::string& origin, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number too large for a double
    fail(origin, what + " is not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) fail(origin, what + " is not a JSON object");
  return j;
}

/// Throws unless `value` (the manifest key `key`) is a plain file name inside the bundle.
void check_name(const std::string& origin, const std::string& key, const std::string& value,
                bool allow_empty) {
  if (value.empty() && allow_empty) return;
  const std::string problem = plain_file_name_problem(value);
  if (!problem.empty())
    fail(origin, "key '" + key + "' = '" + escape_for_message(value, 300) + "' " + problem +
                     ": a bundle lists plain file names inside its folder");
}

/// Throws unless `value` (the manifest key `key`) is "", a SHA-256 or a legacy FNV-1a hex digest.
void check_hash(const std::string& origin, const std::string& key, const std::string& value) {
  if (value.empty() || is_hex_digest(value, kSha256HexDigits) || is_hex_digest(value, kLegacyHashDigits))
    return;
  fail(origin, "key '" + key + "' = '" + escape_for_message(value, 120) +
                   "' is not a content hash (64 lowercase hex digits of SHA-256)");
}

/// Every file name and hash of a manifest, checked (from_json, write_manifest, check_files).
void check_names_and_hashes(const Manifest& m, const std::string& origin) {
  check_name(origin, "encoder.file", m.encoder.file, false);
  check_name(origin, "encoder.sidecar", m.encoder.sidecar, true);
  check_hash(origin, "encoder.hash", m.encoder.hash);
  check_hash(origin, "encoder.sidecar_hash", m.encoder.sidecar_hash);
  check_hash(origin, "encoder.id", m.encoder.id);
  for (const auto& [name, part] : m.parts) {
    if (name.empty() || has_control_char(name) || name.size() > 128)
      fail(origin, "part name '" + escape_for_message(name, 120) +
                       "' is empty, longer than 128 bytes or holds a control character");
    check_name(origin, "parts." + name + ".file", part.file, true);
    check_hash(origin, "parts." + name + ".hash", part.hash);
    check_hash(origin, "parts." + name + ".encoder_hash", part.encoder_hash);
  }
}

std::string join_vec(const std::vector<double>& v) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

}  // namespace

std::string Manifest::to_json() const {
  json j = parse_object(extra.empty() ? "{}" : extra, "Manifest::extra", "extra");
  j["schema_version"] = schema_version;
  j["env"] = env;
  j["image"] = {{"width", image.width}, {"height", image.height}, {"camera", image.camera}};
  j["encoder"] = {{"kind", encoder.kind},       {"tokens", encoder.tokens},
                  {"dim", encoder.dim},         {"file", encoder.file},
                  {"hash", encoder.hash},       {"sidecar", encoder.sidecar},
                  {"sidecar_hash", encoder.sidecar_hash}};
  if (!encoder.id.empty() && encoder.id != encoder.hash) j["encoder"]["id"] = encoder.id;
  j["action"] = {{"dim", action.dim},
                 {"low", action.low},
                 {"high", action.high},
                 {"meaning", action.meaning}};
  j["chunk"] = chunk;
  json p = json::object();
  for (const auto& [name, part] : parts) {
    json e = parse_object(part.extra.empty() ? "{}" : part.extra, "part '" + name + "'", "extra");
    e["file"] = part.file;
    e["hash"] = part.hash;
    e["encoder_hash"] = part.encoder_hash;
    p[name] = std::move(e);
  }
  j["parts"] = std::move(p);
  return j.dump(2) + "\n";
}

Manifest Manifest::from_json(const std::string& text, const std::string& origin) {
  check_json_text(text, {kMaxManifestBytes, kMaxManifestDepth}, origin, "manifest");
  json j = parse_object(text, origin, "manifest");
  Manifest m;
  m.schema_version = get<int>(j, "schema_version", origin, "");
  if (m.schema_version < 1 || m.schema_version > kManifestSchemaVersion)
    fail(origin, "schema_version " + std::to_string(m.schema_version) +
                     " is not supported (this build reads 1.." +
                     std::to_string(kManifestSchemaVersion) + ")");
  m.env = get<std::string>(j, "env", origin, "");

  const json& im = key(j, "image", origin, "");
  m.image.width = get<int>(im, "width", origin, "image.");
  m.image.height = get<int>(im, "height", origin, "image.");
  m.image.camera = get_or<std::string>(im, "camera", "", origin, "image.");
  if (m.image.width <= 0 || m.image.height <= 0)
    fail(origin, "image size " + std::to_string(m.image.width) + "x" +
                     std::to_string(m.image.height) + " is not positive");

  const json& en = key(j, "encoder", origin, "");
  m.encoder.kind = get<std::string>(en, "kind", origin, "encoder.");
  m.encoder.tokens = get<int>(en, "tokens", origin, "encoder.");
  m.encoder.dim = get<int>(en, "dim", origin, "encoder.");
  m.encoder.file = get<std::string>(en, "file", origin, "encoder.");
  m.encoder.hash = get_or<std::string>(en, "hash", "", origin, "encoder.");
  m.encoder.sidecar = get_or<std::string>(en, "sidecar", "", origin, "encoder.");
  m.encoder.sidecar_hash = get_or<std::string>(en, "sidecar_hash", "", origin, "encoder.");
  m.encoder.id = get_or<std::string>(en, "id", "", origin, "encoder.");
  if (m.encoder.id.empty()) m.encoder.id = m.encoder.hash;
  if (m.encoder.tokens <= 0 || m.encoder.dim <= 0)
    fail(origin, "encoder shape " + std::to_string(m.encoder.tokens) + "x" +
                     std::to_string(m.encoder.dim) + " is not positive");

  const json& ac = key(j, "action", origin, "");
  m.action.dim = get<int>(ac, "dim", origin, "action.");
  m.action.low = get<std::vector<double>>(ac, "low", origin, "action.");
  m.action.high = get<std::vector<double>>(ac, "high", origin, "action.");
  m.action.meaning = get_or<std::string>(ac, "meaning", "", origin, "action.");
  if (m.action.dim < 0 || m.action.low.size() != static_cast<size_t>(m.action.dim) ||
      m.action.high.size() != static_cast<size_t>(m.action.dim))
    fail(origin, "action bounds low " + join_vec(m.action.low) + " / high " +
                     join_vec(m.action.high) + " do not have action.dim = " +
                     std::to_string(m.action.dim) + " entries");
  for (int i = 0; i < m.action.dim; ++i)
    if (!(m.action.low[i] <= m.action.high[i]))
      fail(origin, "action bound " + std::to_string(i) + ": low " +
                       std::to_string(m.action.low[i]) + " > high " +
                       std::to_string(m.action.high[i]));

  m.chunk = get<int>(j, "chunk", origin, "");
  if (m.chunk < 1) fail(origin, "chunk " + std::to_string(m.chunk) + " must be >= 1");

  if (j.contains("parts")) {
    const json& ps = j.at("parts");
    if (!ps.is_object()) fail(origin, "key 'parts' is not an object");
    for (const auto& [name, pj] : ps.items()) {
      if (!pj.is_object()) fail(origin, "part '" + name + "' is not an object");
      const std::string where = "parts." + name + ".";
      PartSpec part;
      part.file = get_or<std::string>(pj, "file", "", origin, where);
      part.hash = get_or<std::string>(pj, "hash", "", origin, where);
      part.encoder_hash = get_or<std::string>(pj, "encoder_hash", "", origin, where);
      json rest = pj;
      rest.erase("file");
      rest.erase("hash");
      rest.erase("encoder_hash");
      part.extra = rest.dump();
      m.parts.emplace(name, std::move(part));
    }
  }
  json rest = j;
  for (const char* k : {"schema_version", "env", "image", "encoder", "action", "chunk", "parts"})
    rest.erase(k);
  m.extra = rest.dump();
  check_names_and_hashes(m, origin);
  return m;
}

const PartSpec& Manifest::part(const std::string& name) const {
  auto it = parts.find(name);
  if (it == parts.end()) {
    std::string have;
    for (const auto& [n, p] : parts) have += (have.empty() ? "" : ", ") + n;
    throw std::runtime_error("bundle has no part '" + name + "' (parts: " +
                             (have.empty() ? "none" : have) + ")");
  }
  return it->second;
}

Manifest read_manifest(const fs::path& dir) {
  const fs::path file = dir / kManifestFileName;
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    if (!fs::exists(dir, ec)) throw std::runtime_error("bundle directory '" + dir.string() + "' does not exist");
    throw std::runtime_error("cannot read '" + file.string() + "': it does not exist");
  }
  return Manifest::from_json(read_file_capped(file, kMaxManifestBytes, "manifest"), file.string());
}

void write_manifest(const fs::path& dir, const Manifest& m) {
  check_names_and_hashes(m, (dir / kManifestFileName).string());
  AtomicWriteOptions o;
  o.force = true;  // replacing the manifest is the commit point of a bundle change
  write_file_atomic(dir / kManifestFileName, m.to_json(), o);
}

std::vector<FileCheck> check_files(const fs::path& dir, const Manifest& m) {
  check_names_and_hashes(m, (dir / kManifestFileName).string());
  std::vector<FileCheck> out;
  auto add = [&](const std::string& role, const std::string& file, const std::string& expected) {
    FileCheck c;
    c.role = role;
    c.file = file;
    c.expected = expected;
    const fs::path p = dir / file;
    c.exists = fs::is_regular_file(p);
    if (c.exists) c.actual = file_hash(p);
    out.push_back(std::move(c));
  };
  add("encoder", m.encoder.file, m.encoder.hash);
  if (!m.encoder.sidecar.empty() || !m.encoder.sidecar_hash.empty())
    add("encoder.sidecar",
        m.encoder.sidecar.empty() ? m.encoder.file + ".json" : m.encoder.sidecar,
        m.encoder.sidecar_hash);
  for (const auto& [name, part] : m.parts)
    if (!part.file.empty()) add("parts." + name, part.file, part.hash);
  return out;
}

namespace {
void throw_if_bad(const fs::path& dir, const FileCheck& c) {
  if (c.ok()) return;
  const fs::path p = dir / c.file;
  if (!c.exists)
    throw std::runtime_error("bundle file '" + p.string() + "' (" + c.role + ") is missing");
  if (c.legacy())
    throw std::runtime_error("bundle file '" + p.string() + "' (" + c.role + ") has the legacy FNV-1a hash " +
                             c.expected + " in the manifest (its SHA-256 is " + c.actual +
                             "); run `stamo bundle rehash " + dir.string() + "` once to move the bundle to SHA-256");
  throw std::runtime_error("bundle file '" + p.string() + "' (" + c.role +
                           ") has content hash " + c.actual + " but the manifest expects " +
                           c.expected);
}
}  // namespace

void verify(const fs::path& dir, const Manifest& m) {
  for (const FileCheck& c : check_files(dir, m)) throw_if_bad(dir, c);
}

void check_part(const Manifest& m, const std::string& name) {
  const PartSpec& p = m.part(name);
  const std::string& id = m.encoder.id.empty() ? m.encoder.hash : m.encoder.id;
  if (!p.encoder_hash.empty() && p.encoder_hash != id)
    throw std::runtime_error("part '" + name + "' (" + p.file + ") was trained for encoder " +
                             p.encoder_hash + " but the bundle's encoder (" + m.encoder.file +
                             ") is " + id);
}

void check_encoder(const Manifest& m, const EncoderInfo& info) {
  auto shape = [](int a, int b) { return std::to_string(a) + "x" + std::to_string(b); };
  if (info.kind != m.encoder.kind)
    throw std::runtime_error("encoder '" + m.encoder.file + "' is of kind '" + info.kind +
                             "' but the manifest says '" + m.encoder.kind + "'");
  if (info.tokens != m.encoder.tokens || info.dim != m.encoder.dim)
    throw std::runtime_error("encoder '" + m.encoder.file + "' produces " +
                             shape(info.tokens, info.dim) + " latents but the manifest says " +
                             shape(m.encoder.tokens, m.encoder.dim));
  if (info.width != m.image.width || info.height != m.image.height)
    throw std::runtime_error("encoder '" + m.encoder.file + "' takes " +
                             shape(info.width, info.height) +
                             " images but the manifest's image size is " +
                             shape(m.image.width, m.image.height));
}

std::unique_ptr<Encoder> load_encoder(const fs::path& dir) {
  return load_encoder(dir, read_manifest(dir));
}

std::unique_ptr<Encoder> load_encoder(const fs::path& dir, const Manifest& m) {
  for (const FileCheck& c : check_files(dir, m))
    if (c.role == "encoder" || c.role == "encoder.sidecar") throw_if_bad(dir, c);
  const fs::path file = dir / m.encoder.file;
  std::unique_ptr<Encoder> enc;
  if (m.encoder.kind == "torchscript") {
    enc = load_torchscript_encoder(
        file, m.encoder.sidecar.empty() ? fs::path() : dir / m.encoder.sidecar);
  } else if (m.encoder.kind == "stamo-builtin") {
    enc = load_stamo_encoder(file);
  } else {
    throw std::runtime_error((dir / kManifestFileName).string() + ": unknown encoder kind '" +
                             m.encoder.kind + "' (expected torchscript or stamo-builtin)");
  }
  check_encoder(m, enc->info());
  return enc;
}

void set_encoder(const fs::path& dir, Manifest& m, const EncoderInfo& info,
                 const std::string& file, const std::string& sidecar) {
  check_name("set_encoder", "encoder.file", file, false);
  check_name("set_encoder", "encoder.sidecar", sidecar, true);
  m.encoder.kind = info.kind;
  m.encoder.tokens = info.tokens;
  m.encoder.dim = info.dim;
  m.encoder.file = file;
  m.encoder.hash = file_hash(dir / file);
  m.encoder.sidecar = sidecar;
  m.encoder.sidecar_hash = sidecar.empty() ? "" : file_hash(dir / sidecar);
  m.encoder.id = m.encoder.hash;
  m.image.width = info.width;
  m.image.height = info.height;
}

void add_part(const fs::path& dir, Manifest& m, const std::string& name, const std::string& file,
              const std::string& extra_json) {
  check_name("add_part", "parts." + name + ".file", file, true);
  PartSpec p;
  p.file = file;
  p.hash = file.empty() ? "" : file_hash(dir / file);
  p.encoder_hash = m.encoder.id.empty() ? m.encoder.hash : m.encoder.id;
  p.extra = parse_object(extra_json.empty() ? "{}" : extra_json, "part '" + name + "'", "extra")
                .dump();
  m.parts[name] = std::move(p);
}

}  // namespace stamo
