// The DINO-WM baseline's search defaults in a bundle manifest (the "dinowm" section).
#include "stamo/dinowm/dinowm_defaults.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "stamo/latent/bundle.h"

namespace stamo {

DinoWmBundleDefaults parse_dinowm_section(const nlohmann::json& section, const std::string& origin) {
  const std::string at = origin + ": " + kDinoWmManifestKey;
  if (!section.is_object()) throw std::invalid_argument(at + " must be an object {\"search\": {...}}");
  for (const auto& [k, v] : section.items())
    if (k != "search") throw std::invalid_argument(at + ": unknown key '" + k + "' (search)");
  DinoWmBundleDefaults d;
  const auto it = section.find("search");
  if (it == section.end()) return d;
  try {
    from_json(*it, d.search);
    d.search.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(at + ".search: " + e.what());
  }
  for (const auto& [k, v] : it->items()) d.keys.push_back(k);
  return d;
}

DinoWmBundleDefaults dinowm_bundle_defaults(const Manifest& m, const std::string& origin) {
  const nlohmann::json top = nlohmann::json::parse(m.extra.empty() ? "{}" : m.extra, nullptr, false);
  if (top.is_discarded() || !top.is_object()) throw std::runtime_error(origin + ": the manifest's extra keys are not a JSON object");
  const auto it = top.find(kDinoWmManifestKey);
  if (it == top.end()) return {};
  try {
    return parse_dinowm_section(*it, origin);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
}

std::string with_dinowm_search(const std::string& manifest_extra, const nlohmann::json& search,
                               const std::string& origin) {
  nlohmann::json top = nlohmann::json::parse(manifest_extra.empty() ? "{}" : manifest_extra, nullptr, false);
  if (top.is_discarded() || !top.is_object()) throw std::invalid_argument(origin + ": the manifest's extra keys are not a JSON object");
  if (search.is_object() && search.empty()) {
    top.erase(kDinoWmManifestKey);
  } else {
    const nlohmann::json section = {{"search", search}};
    (void)parse_dinowm_section(section, origin);
    top[kDinoWmManifestKey] = section;
  }
  return top.dump();
}

}  // namespace stamo
