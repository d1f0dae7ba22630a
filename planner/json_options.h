// Private to planner/: the shared checks of the from_json option readers
// (refiner options, DINO-WM / search options).
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace stamo {

/// Throws std::invalid_argument "<what>: expected a JSON object" for a
/// non-object and "<what>: unknown key 'k' (known, keys)" for a key not in
/// `keys`; then runs `read` (the per-field j.value calls) and turns a JSON type
/// error into std::invalid_argument "<what>: ...".
template <class Read>
void read_json_options(const nlohmann::json& j, const std::string& what, std::initializer_list<const char*> keys,
                       Read&& read) {
  if (!j.is_object()) throw std::invalid_argument(what + ": expected a JSON object");
  for (const auto& [k, v] : j.items()) {
    bool known = false;
    std::string list;
    for (const char* key : keys) {
      known = known || k == key;
      list += (list.empty() ? "" : ", ") + std::string(key);
    }
    if (!known) throw std::invalid_argument(what + ": unknown key '" + k + "' (" + list + ")");
  }
  try {
    read();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(what + ": " + e.what());
  }
}

}  // namespace stamo
