// `stamo bundle info DIR`: shows a model bundle's manifest and checks every
// listed file's content hash and every part's encoder.
// `stamo bundle set DIR KEY=VALUE...`: changes the bundle's planner settings, validated by loading
// the changed bundle with the Planner before the change is committed.
// `stamo bundle rehash DIR...`: moves bundles written before SHA-256 to SHA-256 hashes.
#include <stdlib.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/common/text.h"
#include "stamo/latent/bundle.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/planner/planner.h"

namespace stamo::cli {
namespace {
namespace fs = std::filesystem;

struct BundleInfoArgs {
  std::string dir;
};

void run_bundle_info(const BundleInfoArgs& a, const GlobalOptions& g) {
  require_file(fs::path(a.dir) / kManifestFileName, "bundle manifest");
  Manifest m;
  try {
    m = read_manifest(a.dir);
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  const auto checks = check_files(a.dir, m);
  std::vector<std::string> problems;
  nlohmann::json files = nlohmann::json::array();
  for (const auto& c : checks) {
    const char* status = !c.exists                ? "missing"
                         : c.ok()                 ? (c.expected.empty() ? "unhashed" : "ok")
                         : c.legacy()             ? "legacy FNV-1a hash (run `stamo bundle rehash`)"
                                                  : "hash mismatch";
    files.push_back({{"role", c.role},
                     {"file", c.file},
                     {"expected", c.expected},
                     {"actual", c.actual},
                     {"status", status},
                     {"bytes", c.exists ? static_cast<long long>(fs::file_size(fs::path(a.dir) / c.file)) : 0LL}});
    if (!c.ok())
      problems.push_back(c.file + " (" + c.role + "): " + status +
                         (c.exists ? " (manifest " + c.expected + ", file " + c.actual + ")" : ""));
  }
  nlohmann::json parts = nlohmann::json::object();
  for (const auto& [name, p] : m.parts) {
    std::string fit = "ok";
    try {
      check_part(m, name);
    } catch (const std::runtime_error& e) {
      fit = e.what();
      problems.push_back(fit);
    }
    parts[name] = {{"file", p.file},
                   {"hash", p.hash},
                   {"encoder_hash", p.encoder_hash},
                   {"encoder_fits", fit == "ok"},
                   {"extra", nlohmann::json::parse(p.extra, nullptr, false)}};
  }
  if (g.json) {
    nlohmann::json j = {{"dir", a.dir},
                        {"ok", problems.empty()},
                        {"problems", problems},
                        {"manifest", nlohmann::json::parse(m.to_json())},
                        {"files", files},
                        {"parts", parts}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("bundle %s (schema %d)\n", a.dir.c_str(), m.schema_version);
    std::printf("  env      %s\n", m.env.c_str());
    std::printf("  image    %dx%d camera '%s'\n", m.image.width, m.image.height, m.image.camera.c_str());
    std::printf("  encoder  %s %d x %d  %s  hash %s%s%s\n", m.encoder.kind.c_str(), m.encoder.tokens,
                m.encoder.dim, m.encoder.file.c_str(), m.encoder.hash.c_str(),
                m.encoder.sidecar.empty() ? "" : "  sidecar ", m.encoder.sidecar.c_str());
    std::printf("  action   dim %d  low [", m.action.dim);
    for (size_t i = 0; i < m.action.low.size(); ++i) std::printf("%s%g", i ? ", " : "", m.action.low[i]);
    std::printf("]  high [");
    for (size_t i = 0; i < m.action.high.size(); ++i) std::printf("%s%g", i ? ", " : "", m.action.high[i]);
    std::printf("]  %s\n", m.action.meaning.c_str());
    std::printf("  chunk    k = %d\n", m.chunk);
    for (const auto& [name, p] : m.parts)
      std::printf("  part     %-10s %s  hash %s  encoder %s%s\n", name.c_str(),
                  p.file.empty() ? "(no file)" : p.file.c_str(), p.hash.c_str(),
                  p.encoder_hash.empty() ? "-" : p.encoder_hash.c_str(),
                  parts[name]["encoder_fits"].get<bool>() ? "" : "  (TRAINED FOR ANOTHER ENCODER)");
    std::printf("files:\n");
    for (const auto& f : files)
      std::printf("  %-14s %-20s %s\n", f["status"].get<std::string>().c_str(),
                  f["file"].get<std::string>().c_str(), f["role"].get<std::string>().c_str());
  }
  if (!problems.empty())
    throw UsageError("bundle '" + a.dir + "' does not check out: " + problems.front() +
                     (problems.size() > 1 ? " (and " + std::to_string(problems.size() - 1) + " more)" : ""));
}

struct BundleSetArgs {
  std::string dir;
  std::vector<std::string> assignments;
  std::string json;
};

/// VALUE of KEY=VALUE: JSON when it parses as JSON (numbers, true/false, null, "quoted", objects), else
/// the text itself as a string (search=cem).
nlohmann::json parse_value(const std::string& text) {
  nlohmann::json v = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return v.is_discarded() ? nlohmann::json(text) : v;
}

/// Sets `path` (keys joined by '.') in `obj` to `value`; null removes the key.
void set_path(nlohmann::json& obj, const std::string& path, const nlohmann::json& value) {
  std::vector<std::string> keys;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    keys.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  nlohmann::json* cur = &obj;
  std::string at = "planner";
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    if (keys[i].empty()) throw UsageError("bundle set: empty key in '" + escape_for_message(path) + "'");
    at += "." + keys[i];
    nlohmann::json& next = (*cur)[keys[i]];
    if (next.is_null()) next = nlohmann::json::object();
    if (!next.is_object())
      throw UsageError("bundle set: " + escape_for_message(at) + " is not an object (" +
                       escape_for_message(next.dump()) + ")");
    cur = &next;
  }
  if (keys.back().empty()) throw UsageError("bundle set: empty key in '" + escape_for_message(path) + "'");
  if (value.is_null())
    cur->erase(keys.back());
  else
    (*cur)[keys.back()] = value;
}

/// Merges `patch` into `cfg` as scripts did: objects one level deep are merged, other values replaced.
void merge(nlohmann::json& cfg, const nlohmann::json& patch) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    if (it.value().is_object() && cfg.contains(it.key()) && cfg[it.key()].is_object())
      cfg[it.key()].update(it.value());
    else if (it.value().is_null())
      cfg.erase(it.key());
    else
      cfg[it.key()] = it.value();
  }
}

/// Loads the bundle `dir` as it would be with manifest `next` (a temporary folder of links to its
/// files and the new manifest), so that the Planner's own checks validate the change before it is
/// committed. Throws UsageError with the Planner's message.
void validate_with_planner(const fs::path& dir, const Manifest& next) {
  std::string tmpl = (fs::temp_directory_path() / "stamo-bundle-set.XXXXXX").string();
  if (!::mkdtemp(tmpl.data())) throw std::runtime_error("bundle set: cannot create a temporary folder");
  const fs::path stage(tmpl);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{stage};
  const fs::path abs = fs::absolute(dir);
  for (const auto& e : fs::directory_iterator(dir)) {  // every file, so that implied ones (a sidecar) are there too
    const std::string name = e.path().filename().string();
    if (name != kManifestFileName && !is_atomic_temp_name(name) && e.is_regular_file())
      fs::create_symlink(abs / name, stage / name);
  }
  write_text_atomic(stage / kManifestFileName, next.to_json(), true);
  try {
    (void)Planner::load(stage);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    const std::string prefix = (stage / kManifestFileName).string();
    if (msg.rfind(prefix, 0) == 0) msg = (dir / kManifestFileName).string() + msg.substr(prefix.size());
    throw UsageError("bundle set: the change is refused, the bundle would not load: " + msg);
  }
}

void run_bundle_set(const BundleSetArgs& a, const GlobalOptions& g) {
  const fs::path dir(a.dir);
  require_file(dir / kManifestFileName, "bundle manifest");
  if (a.assignments.empty() && a.json.empty())
    throw UsageError("bundle set: nothing to set (give KEY=VALUE arguments or --json OBJECT)");
  nlohmann::json patch;
  if (!a.json.empty()) {
    patch = nlohmann::json::parse(a.json, nullptr, false);
    if (patch.is_discarded() || !patch.is_object())
      throw UsageError("bundle set: --json must be a JSON object, got '" + escape_for_message(a.json) + "'");
  }
  for (const auto& kv : a.assignments) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("bundle set: expected KEY=VALUE, got '" + escape_for_message(kv) + "'");
  }
  nlohmann::json planner_after;
  try {
    BundleUpdate up(dir);
    up.commit([&](Manifest& m) {
      nlohmann::json top = nlohmann::json::parse(m.extra.empty() ? "{}" : m.extra);
      nlohmann::json cfg = top.contains("planner") && top["planner"].is_object() ? top["planner"]
                                                                                 : nlohmann::json::object();
      if (!patch.is_null()) merge(cfg, patch);
      for (const auto& kv : a.assignments) {
        const size_t eq = kv.find('=');
        set_path(cfg, kv.substr(0, eq), parse_value(kv.substr(eq + 1)));
      }
      if (cfg.empty())
        top.erase("planner");
      else
        top["planner"] = cfg;
      m.extra = top.dump();
      planner_after = cfg;
      validate_with_planner(dir, m);
    });
  } catch (const UsageError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw UsageError(e.what());
  }
  if (g.json)
    std::printf("%s\n", nlohmann::json{{"dir", a.dir}, {"planner", planner_after}}.dump().c_str());
  else
    std::printf("%s: planner = %s\n", (dir / kManifestFileName).string().c_str(), planner_after.dump().c_str());
}

struct BundleRehashArgs {
  std::vector<std::string> dirs;
};

void run_bundle_rehash(const BundleRehashArgs& a, const GlobalOptions& g) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& d : a.dirs) {
    require_file(fs::path(d) / kManifestFileName, "bundle manifest");
    RehashResult r;
    try {
      r = rehash_bundle(d);
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());
    }
    out.push_back({{"dir", d}, {"changed", r.changed}, {"rehashed", r.rehashed}});
    if (!g.json) {
      if (r.changed)
        std::printf("%s: %zu file hashes moved to SHA-256 (the encoder keeps its old hash as its id)\n", d.c_str(),
                    r.rehashed.size());
      else
        std::printf("%s: already SHA-256, every file verified\n", d.c_str());
    }
  }
  if (g.json) std::printf("%s\n", out.dump().c_str());
}

}  // namespace

void add_bundle_command(CLI::App& app, GlobalOptions& g) {
  auto* c = app.add_subcommand("bundle", "Inspect model bundles, change their planner settings, rehash them");
  c->require_subcommand(1);
  auto a = std::make_shared<BundleInfoArgs>();
  auto* info = c->add_subcommand(
      "info", "Show a bundle's manifest and check every listed file's content hash (exit 2 if any "
              "file is missing or changed, or a part was trained for another encoder)");
  info->add_option("DIR", a->dir, "Model bundle directory")->required();
  info->callback([a, &g] { run_bundle_info(*a, g); });

  auto sa = std::make_shared<BundleSetArgs>();
  auto* set = c->add_subcommand(
      "set",
      "Change a bundle's planner settings (the manifest's \"planner\" object): KEY is a dotted path inside it "
      "(path_time_limit_s=5, refiner.w_goal=0, search=cem), VALUE is JSON or else a string, null removes the key. "
      "The changed bundle is loaded by the Planner before the change is committed (all or nothing)");
  set->add_option("DIR", sa->dir, "Model bundle directory")->required();
  set->add_option("KEY=VALUE", sa->assignments, "Settings to change");
  set->add_option("--json", sa->json, "A JSON object merged into the planner settings (objects merged one level)");
  set->callback([sa, &g] { run_bundle_set(*sa, g); });

  auto ra = std::make_shared<BundleRehashArgs>();
  auto* rehash = c->add_subcommand(
      "rehash",
      "Move bundles written before SHA-256 to SHA-256 content hashes: every file is checked against its old "
      "FNV-1a hash first (a changed file is refused); no model file is written");
  rehash->add_option("DIR", ra->dirs, "Model bundle directories")->required();
  rehash->callback([ra, &g] { run_bundle_rehash(*ra, g); });
}

}  // namespace stamo::cli
