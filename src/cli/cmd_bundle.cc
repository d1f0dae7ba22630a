// `stamo bundle info DIR`: shows a model bundle's manifest and checks every
// listed file's content hash and every part's encoder.
// `stamo bundle set DIR KEY=VALUE...`: changes the bundle's planner settings, validated by loading
// the changed bundle with the Planner before the change is committed.
// `stamo bundle rehash DIR...`: moves bundles written before SHA-256 to SHA-256 hashes.
// `stamo bundle build --recipe FILE --data FILE --model DIR`: builds a bundle's planning parts
// from its encoder as a recipe (recipes/<env>.json) says: manifest, manifold, heads, predictors,
// planner settings.
#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/common/text.h"
#include "stamo/latent/bundle.h"
#include "stamo/common/json_text.h"
#include "stamo/dinowm/dinowm_defaults.h"
#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/models/head_training.h"
#include "stamo/path/manifold_build.h"
#include "stamo/path/transition_build.h"
#include "stamo/planner/planner.h"
#include "stamo/models/predictor_training.h"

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

/// Changes the planner settings of the bundle in `dir` in one BundleUpdate: `edit` changes the
/// manifest's "planner" object (an empty one removes it), the Planner loads the changed bundle
/// before the commit. Returns the settings committed; throws UsageError if they are refused.
nlohmann::json commit_planner_settings(const fs::path& dir, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json planner_after;
  try {
    BundleUpdate up(dir);
    up.commit([&](Manifest& m) {
      nlohmann::json top = nlohmann::json::parse(m.extra.empty() ? "{}" : m.extra);
      nlohmann::json cfg = top.contains("planner") && top["planner"].is_object() ? top["planner"]
                                                                                 : nlohmann::json::object();
      edit(cfg);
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
  return planner_after;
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
  const nlohmann::json planner_after = commit_planner_settings(dir, [&](nlohmann::json& cfg) {
    if (!patch.is_null()) merge(cfg, patch);
    for (const auto& kv : a.assignments) {
      const size_t eq = kv.find('=');
      set_path(cfg, kv.substr(0, eq), parse_value(kv.substr(eq + 1)));
    }
  });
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


/// Largest recipe file read.
constexpr size_t kMaxRecipeBytes = 256 * 1024;

/// The steps of `stamo bundle build`, in the order they run.
const std::vector<std::string> kBuildSteps = {"init",        "manifold", "heads", "predictors",
                                               "transitions", "planner",  "dinowm"};

/// A recipe (recipes/<env>.json): what `stamo bundle build` does to a bundle folder holding an
/// encoder. Every setting is {"value": V, "why": "reason"}; a section's settings not given keep
/// the command's defaults.
struct Recipe {
  std::string origin;  ///< the file, for messages
  std::string env;
  nlohmann::json init, manifold, heads;  ///< settings by name (values only)
  nlohmann::json transitions;            ///< null: the bundle has no transition graph
  std::vector<nlohmann::json> predictors;
  nlohmann::json planner = nlohmann::json::object();
  nlohmann::json dinowm = nlohmann::json::object();  ///< the DINO-WM baseline's search defaults
};

/// The values of a section of settings {"name": {"value": V, "why": "..."}}, refusing names not in
/// `allowed` (unless empty: any name) and settings without a reason.
nlohmann::json recipe_section(const nlohmann::json& section, const std::string& where,
                              const std::set<std::string>& allowed, const std::string& origin) {
  if (!section.is_object()) throw UsageError(origin + ": " + where + " must be an object of settings");
  nlohmann::json out = nlohmann::json::object();
  for (auto it = section.begin(); it != section.end(); ++it) {
    const std::string at = where + "." + it.key();
    if (!allowed.empty() && !allowed.count(it.key())) {
      std::string names;
      for (const auto& n : allowed) names += (names.empty() ? "" : ", ") + n;
      throw UsageError(origin + ": unknown setting " + escape_for_message(at) + " (valid: " + names + ")");
    }
    const nlohmann::json& v = it.value();
    if (!v.is_object() || !v.contains("value") || !v.contains("why") || !v["why"].is_string() ||
        v["why"].get<std::string>().empty() || v.size() != 2)
      throw UsageError(origin + ": " + escape_for_message(at) +
                       " must be {\"value\": ..., \"why\": \"the reason\"}, got " +
                       escape_for_message(v.dump().substr(0, 200)));
    out[it.key()] = v["value"];
  }
  return out;
}

Recipe read_recipe(const fs::path& path) {
  require_file(path, "recipe");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  const std::string origin = path.string();
  Recipe r;
  r.origin = origin;
  nlohmann::json j;
  try {
    check_json_text(text.str(), {kMaxRecipeBytes, 16}, origin, "recipe");
    j = nlohmann::json::parse(text.str());
  } catch (const std::exception& e) {
    throw UsageError(origin + ": not a recipe: " + e.what());
  }
  if (!j.is_object()) throw UsageError(origin + ": a recipe is a JSON object");
  const std::set<std::string> top = {"env",        "why",         "init",    "manifold", "heads",
                                     "predictors", "transitions", "planner", "dinowm"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!top.count(it.key())) throw UsageError(origin + ": unknown key '" + escape_for_message(it.key()) + "'");
  if (!j.contains("env") || !j["env"].is_string()) throw UsageError(origin + ": \"env\" (a string) is required");
  if (!j.contains("why") || !j["why"].is_string()) throw UsageError(origin + ": \"why\" (a string) is required");
  r.env = j["env"].get<std::string>();
  const nlohmann::json empty = nlohmann::json::object();
  r.init = recipe_section(j.value("init", empty), "init", {"chunk"}, origin);
  r.manifold = recipe_section(j.value("manifold", empty), "manifold", {"max_points", "k", "quantile", "scale", "seed"},
                              origin);
  r.heads = recipe_section(j.value("heads", empty), "heads",
                           {"horizon", "with_state", "seed", "max_epochs", "max_seconds", "threads"}, origin);
  const nlohmann::json preds = j.value("predictors", nlohmann::json::array());
  if (!preds.is_array()) throw UsageError(origin + ": \"predictors\" must be an array");
  for (size_t i = 0; i < preds.size(); ++i)
    r.predictors.push_back(recipe_section(preds[i], "predictors[" + std::to_string(i) + "]",
                                          {"features", "frameskip", "history", "steps", "batch", "lr", "seed", "embed",
                                           "layers", "threads", "viz"},
                                          origin));
  if (j.contains("transitions"))
    r.transitions = recipe_section(j["transitions"], "transitions", {"stride", "link_scale", "max_links"}, origin);
  r.planner = recipe_section(j.value("planner", empty), "planner", {}, origin);
  r.dinowm = recipe_section(j.value("dinowm", empty), "dinowm", {}, origin);
  return r;
}

/// recipe value `name` of `section` as T, else `fallback`; a value of the wrong type is refused.
template <class T>
T recipe_value(const Recipe& r, const nlohmann::json& section, const std::string& where, const std::string& name,
               T fallback) {
  if (!section.contains(name)) return fallback;
  try {
    return section[name].get<T>();
  } catch (const nlohmann::json::exception&) {
    throw UsageError(r.origin + ": " + where + "." + name + " has the wrong type (" +
                     escape_for_message(section[name].dump()) + ")");
  }
}

struct BundleBuildArgs {
  std::string recipe, data, model, only;
  bool force = false;
};

void run_bundle_build(const BundleBuildArgs& a, const GlobalOptions& g) {
  const Recipe r = read_recipe(a.recipe);
  const fs::path dir(a.model);
  std::set<std::string> steps(kBuildSteps.begin(), kBuildSteps.end());
  if (!a.only.empty()) {
    steps.clear();
    std::stringstream ss(a.only);
    for (std::string s; std::getline(ss, s, ',');) {
      if (std::find(kBuildSteps.begin(), kBuildSteps.end(), s) == kBuildSteps.end())
        throw UsageError("--only: unknown step '" + escape_for_message(s) + "' (valid: init, manifold, heads, "
                         "predictors, transitions, planner, dinowm)");
      steps.insert(s);
    }
  }
  const bool training =
      steps.count("manifold") || steps.count("heads") || steps.count("predictors") || steps.count("transitions");
  if (training || steps.count("init")) require_file(a.data, "dataset");
  nlohmann::json report = {{"recipe", a.recipe}, {"model", a.model}, {"env", r.env}};
  auto say = [&](const std::string& line) {
    if (!g.json) std::printf("%s\n", line.c_str());
  };

  if (steps.count("init")) {
    BundleInitOptions o;
    o.chunk = recipe_value(r, r.init, "init", "chunk", o.chunk);
    o.force = a.force;
    const BundleInitResult res = init_bundle(dir, bundle_target_of_env(r.env), o);
    say("init        " + (dir / kManifestFileName).string() + ": env " + res.manifest.env + ", chunk " +
        std::to_string(res.manifest.chunk));
  } else {
    require_file(dir / kManifestFileName, "bundle manifest");
  }
  const Manifest m = read_manifest(dir);
  if (m.env != r.env)
    throw UsageError("the recipe " + a.recipe + " is for env '" + r.env + "', the bundle " + a.model + " for '" +
                     m.env + "'");
  const bool fresh = steps.count("init") > 0;  // a fresh manifest has no parts to replace
  if (steps.count("manifold")) {
    if (!fresh) check_new_part(dir, kLatentsPart, a.force);
    ManifoldBuildOptions o;
    o.manifold.max_points = recipe_value(r, r.manifold, "manifold", "max_points", o.manifold.max_points);
    o.manifold.k = recipe_value(r, r.manifold, "manifold", "k", o.manifold.k);
    o.manifold.quantile = recipe_value(r, r.manifold, "manifold", "quantile", o.manifold.quantile);
    o.manifold.radius_scale = recipe_value(r, r.manifold, "manifold", "scale", o.manifold.radius_scale);
    o.seed = recipe_value(r, r.manifold, "manifold", "seed", o.seed);
    LazyProgress bar("encode");
    const ManifoldBuildReport res = build_bundle_manifold(dir, a.data, o, bar.callback());
    report["manifold"] = nlohmann::json::parse(res.extra);
    char buf[160];
    std::snprintf(buf, sizeof buf, "manifold    %s: %d of %zu latents, radius %.5g (x %.2f)", res.file.c_str(),
                  res.points, res.frames, res.radius, res.scale);
    say(buf);
  }
  if (steps.count("heads")) {
    if (!fresh)
      for (const char* part : {"head_linear", "head_mlp", "forward"}) check_new_part(dir, part, a.force);
    HeadTrainingOptions o;
    o.horizon = recipe_value(r, r.heads, "heads", "horizon", o.horizon);
    o.with_state = recipe_value(r, r.heads, "heads", "with_state", o.with_state);
    o.seed = recipe_value(r, r.heads, "heads", "seed", o.seed);
    o.max_epochs = recipe_value(r, r.heads, "heads", "max_epochs", o.max_epochs);
    o.max_seconds = recipe_value(r, r.heads, "heads", "max_seconds", o.max_seconds);
    o.threads = recipe_value(r, r.heads, "heads", "threads", o.threads);
    LazyProgress bar("encode");
    const HeadTrainingReport res = train_bundle_heads(dir, a.data, o, bar.callback());
    report["heads"] = {{"linear_test_mse", res.linear.test_mse}, {"mlp_test_mse", res.mlp.test_mse},
                       {"forward_test_mse", res.forward_test_mse}, {"default_head", res.default_head}};
    char buf[160];
    std::snprintf(buf, sizeof buf, "heads       linear %.4e, mlp %.4e (%d epochs), forward %.4e; default %s",
                  res.linear.test_mse, res.mlp.test_mse, res.mlp_epochs, res.forward_test_mse,
                  res.default_head.c_str());
    say(buf);
  }
  if (steps.count("predictors")) {
    for (size_t i = 0; i < r.predictors.size(); ++i) {
      const nlohmann::json& s = r.predictors[i];
      const std::string where = "predictors[" + std::to_string(i) + "]";
      PredictorTrainingOptions o;
      o.features = parse_predictor_features(recipe_value<std::string>(r, s, where, "features", "dense"));
      o.frameskip = recipe_value(r, s, where, "frameskip", o.frameskip);
      o.history = recipe_value(r, s, where, "history", o.history);
      o.steps = recipe_value(r, s, where, "steps", o.steps);
      o.batch = recipe_value(r, s, where, "batch", o.batch);
      o.lr = recipe_value(r, s, where, "lr", o.lr);
      o.seed = recipe_value(r, s, where, "seed", o.seed);
      o.embed = recipe_value(r, s, where, "embed", o.embed);
      o.layers = recipe_value(r, s, where, "layers", o.layers);
      o.threads = recipe_value(r, s, where, "threads", o.threads);
      const std::string viz = recipe_value<std::string>(r, s, where, "viz", "");
      if (!viz.empty() && fs::path(viz).filename() != fs::path(viz))
        throw UsageError(r.origin + ": " + where + ".viz is a file name inside the bundle, got '" +
                         escape_for_message(viz) + "'");
      const std::string part = o.features == PredictorFeatures::kLatent ? kLatentPredictorPart : "predictor";
      if (!fresh) check_new_part(dir, part, a.force);
      if (!viz.empty()) check_outputs({dir / viz}, a.force);
      LazyProgress features("features"), train("train-predictor");
      const PredictorTrainingReport res =
          train_bundle_predictor(dir, a.data, o, features.callback(), [&](int step, int total, double l) {
            if (step % 10 == 0 || step == total) {
              char buf[48];
              std::snprintf(buf, sizeof buf, "loss %.4f", l);
              train.update(step, total, buf);
            }
          });
      if (!viz.empty()) write_rgb(dir / viz, res.picture, a.force);
      report[part] = nlohmann::json::parse(res.extra);
      char buf[200];
      std::snprintf(buf, sizeof buf, "%-11s %s: 5-chunk held-out error %.4f (copy last frame %.4f)", part.c_str(),
                    res.file.c_str(), res.eval.multi_step_mse, res.eval.multi_step_copy_mse);
      say(buf);
    }
  }
  if (steps.count("transitions") && !r.transitions.is_null()) {
    if (!fresh) check_new_part(dir, kTransitionsPart, a.force);
    TransitionGraphOptions o;
    o.stride = recipe_value(r, r.transitions, "transitions", "stride", o.stride);
    o.link_scale = recipe_value(r, r.transitions, "transitions", "link_scale", o.link_scale);
    o.max_links = recipe_value(r, r.transitions, "transitions", "max_links", o.max_links);
    LazyProgress bar("encode");
    const TransitionBuildReport res = build_bundle_transitions(dir, a.data, o, bar.callback());
    report["transitions"] = nlohmann::json::parse(res.extra);
    char buf[200];
    std::snprintf(buf, sizeof buf, "transitions %s: %d nodes, %ld transitions, %ld link edges", res.file.c_str(),
                  res.nodes, res.transition_edges, res.edges - res.transition_edges);
    say(buf);
  }
  if (steps.count("planner")) {
    // The recipe's settings replace the manifest's: the bundle's planner section is the recipe's.
    const nlohmann::json cfg = commit_planner_settings(dir, [&](nlohmann::json& c) { c = r.planner; });
    report["planner"] = cfg;
    say("planner     " + cfg.dump());
  }
  if (steps.count("dinowm")) {
    // The recipe's DINO-WM search defaults replace the manifest's "dinowm" section (none: removed).
    try {
      BundleUpdate up(dir);
      up.commit([&](Manifest& m) { m.extra = with_dinowm_search(m.extra, r.dinowm, r.origin); });
    } catch (const std::exception& e) {
      throw UsageError(e.what());
    }
    report["dinowm"] = r.dinowm;
    say("dinowm      " + r.dinowm.dump());
  }
  if (g.json) std::printf("%s\n", report.dump().c_str());
}

/// The subcommand `name` of `parent`, whose callback runs `run(*args, g)` after the parse.
template <class Args>
CLI::App* add_step(CLI::App* parent, const char* name, const std::string& help, const std::shared_ptr<Args>& args,
                   void (*run)(const Args&, const GlobalOptions&), GlobalOptions& g) {
  CLI::App* c = parent->add_subcommand(name, help);
  c->callback([args, run, &g] { run(*args, g); });
  return c;
}

}  // namespace

void add_bundle_command(CLI::App& app, GlobalOptions& g) {
  auto* c = app.add_subcommand("bundle", "Inspect model bundles, change their planner settings, rehash them");
  c->require_subcommand(1);
  auto a = std::make_shared<BundleInfoArgs>();
  auto* info = add_step(c, "info",
                        "Show a bundle's manifest and check every listed file's content hash (exit 2 if any "
                        "file is missing or changed, or a part was trained for another encoder)",
                        a, run_bundle_info, g);
  info->add_option("DIR", a->dir, "Model bundle directory")->required();

  auto sa = std::make_shared<BundleSetArgs>();
  auto* set = add_step(
      c, "set",
      "Change a bundle's planner settings (the manifest's \"planner\" object): KEY is a dotted path inside it "
      "(path_time_limit_s=5, refiner.w_goal=0, search=cem), VALUE is JSON or else a string, null removes the key. "
      "The changed bundle is loaded by the Planner before the change is committed (all or nothing)",
      sa, run_bundle_set, g);
  set->add_option("DIR", sa->dir, "Model bundle directory")->required();
  set->add_option("KEY=VALUE", sa->assignments, "Settings to change");
  set->add_option("--json", sa->json, "A JSON object merged into the planner settings (objects merged one level)");

  auto ra = std::make_shared<BundleRehashArgs>();
  auto* rehash = add_step(
      c, "rehash",
      "Move bundles written before SHA-256 to SHA-256 content hashes: every file is checked against its old "
      "FNV-1a hash first (a changed file is refused); no model file is written",
      ra, run_bundle_rehash, g);
  rehash->add_option("DIR", ra->dirs, "Model bundle directories")->required();

  auto ba = std::make_shared<BundleBuildArgs>();
  auto* build = add_step(
      c, "build",
      "Build a bundle's planning parts from its encoder as a recipe says (recipes/<env>.json): the manifest, "
      "the data manifold, the action heads and forward model, the dynamics predictors, the planner settings "
      "(the recipe's replace the manifest's)",
      ba, run_bundle_build, g);
  build->add_option("--recipe", ba->recipe, "Recipe file (JSON; every setting with its reason)")->required();
  build->add_option("--data", ba->data, "HDF5 dataset of the recipe's environment (not needed for --only planner)");
  build->add_option("--model", ba->model, "Bundle directory holding the encoder")->required();
  build->add_option("--only", ba->only, "Comma-separated steps to run (init, manifold, heads, predictors, transitions, planner, dinowm; "
                                        "default all)");
  build->add_flag("--force", ba->force, "Replace the bundle's manifest, parts and pictures if there");
}

}  // namespace stamo::cli
