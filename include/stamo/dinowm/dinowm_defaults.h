#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "stamo/optimize/dynamics_search.h"

namespace stamo {

struct Manifest;

/// Top-level manifest key of the DINO-WM baseline's settings: an object
/// {"search": {DynamicsSearchOptions keys}} (docs/bundle-format.md). The StaMo
/// planner ignores it; `stamo compare` takes DINO-WM's defaults from it.
inline constexpr const char* kDinoWmManifestKey = "dinowm";

/// The baseline's search defaults as a bundle records them.
struct DinoWmBundleDefaults {
  /// DynamicsSearchOptions{} with the bundle's keys applied (validated).
  DynamicsSearchOptions search;
  /// The keys the bundle sets ("iterations", "samples", ...), in the order of the section; empty
  /// when the bundle has no section (then `search` is DynamicsSearchOptions{}).
  std::vector<std::string> keys;
};

/// Parses a "dinowm" section: a JSON object whose only key is "search", an object read by
/// from_json(DynamicsSearchOptions) and validated. Throws std::invalid_argument "<origin>: dinowm...:
/// reason" (a non-object, an unknown key, a wrong type or a value out of range, named).
DinoWmBundleDefaults parse_dinowm_section(const nlohmann::json& section, const std::string& origin);

/// The "dinowm" section of `m` (empty defaults when it has none). Throws std::runtime_error naming
/// `origin` (the manifest file) when the section is malformed.
DinoWmBundleDefaults dinowm_bundle_defaults(const Manifest& m, const std::string& origin);

/// `manifest_extra` (a manifest's unknown top-level keys, Manifest::extra) with its "dinowm" section
/// replaced by {"search": search}, or removed when `search` is an empty object; every other key
/// kept. Validates as parse_dinowm_section (std::invalid_argument naming `origin`).
std::string with_dinowm_search(const std::string& manifest_extra, const nlohmann::json& search,
                               const std::string& origin);

}  // namespace stamo
