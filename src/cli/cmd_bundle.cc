// `stamo bundle info DIR`: shows a model bundle's manifest and checks every
// listed file's content hash and every part's encoder.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "stamo/latent/bundle.h"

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
    const char* status = !c.exists ? "missing" : c.ok() ? (c.expected.empty() ? "unhashed" : "ok") : "hash mismatch";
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

}  // namespace

void add_bundle_command(CLI::App& app, GlobalOptions& g) {
  auto* c = app.add_subcommand("bundle", "Inspect model bundles");
  c->require_subcommand(1);
  auto a = std::make_shared<BundleInfoArgs>();
  auto* info = c->add_subcommand(
      "info", "Show a bundle's manifest and check every listed file's content hash (exit 2 if any "
              "file is missing or changed, or a part was trained for another encoder)");
  info->add_option("DIR", a->dir, "Model bundle directory")->required();
  info->callback([a, &g] { run_bundle_info(*a, g); });
}

}  // namespace stamo::cli
