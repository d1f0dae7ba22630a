// The shared reader of JSON option objects (refiner options, dynamics search options, a bundle
// manifest's "planner" object). Header only; its user links nlohmann_json.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace stamo {

/// `v` for a message: its JSON text, cut to 40 characters ("..." at the end) so that a hostile
/// value cannot make the message long.
inline std::string json_shown(const nlohmann::json& v) {
  std::string s = v.dump();
  return s.size() > 40 ? s.substr(0, 37) + "..." : s;
}

/// The name a JSON value holds, for an enum's from_json (which passes it to the enum's parse_*
/// function): `j` itself if it is a string; any other JSON type throws std::invalid_argument
/// "<what> must be a name (a JSON string), not <j>" (`what` names the field, e.g. "path planner").
inline std::string json_name(const nlohmann::json& j, std::string_view what) {
  if (!j.is_string())
    throw std::invalid_argument(std::string(what) + " must be a name (a JSON string), not " + json_shown(j));
  return j.get<std::string>();
}

/// The fields of one JSON option object, read by name. Each read marks its key
/// as known; a field of the wrong type throws std::invalid_argument
/// "<what>: 'key' must be a number, not \"x\"" (naming the key, which
/// nlohmann's own type error does not); check_unknown() then refuses any key no
/// read asked for, listing the known ones. A missing key keeps the default.
/// An enum field is read from its name by the enum's from_json (a parse_* function), whose
/// std::invalid_argument comes out as "<what>: <its message>".
class JsonFields {
 public:
  JsonFields(const nlohmann::json& j, std::string what) : j_(j), what_(std::move(what)) {}

  template <class T>
  JsonFields& operator()(const char* key, T& dst) {
    known_.emplace_back(key);
    const auto it = j_.find(key);
    if (it == j_.end()) return *this;
    if (!holds<T>(*it))
      throw std::invalid_argument(what_ + ": '" + key + "' must be " + type_name<T>() + ", not " + json_shown(*it));
    if constexpr (std::is_enum_v<T>) {
      try {
        dst = it->template get<T>();
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(what_ + ": " + e.what());
      }
    } else {
      dst = it->template get<T>();
    }
    return *this;
  }

  /// A nested object (or null when the key is absent), for its own reader.
  const nlohmann::json* object(const char* key) {
    known_.emplace_back(key);
    const auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }

  void check_unknown() const {
    for (const auto& [k, v] : j_.items()) {
      bool found = false;
      for (const auto& key : known_) found = found || k == key;
      if (found) continue;
      std::string list;
      for (const auto& key : known_) list += (list.empty() ? "" : ", ") + key;
      throw std::invalid_argument(what_ + ": unknown key '" + k + "' (" + list + ")");
    }
  }

 private:
  template <class T>
  static bool holds(const nlohmann::json& v) {
    if constexpr (std::is_same_v<T, bool>) return v.is_boolean();
    else if constexpr (std::is_enum_v<T>) return v.is_string();
    else if constexpr (std::is_integral_v<T>) return v.is_number_integer();
    else if constexpr (std::is_arithmetic_v<T>) return v.is_number();
    else if constexpr (std::is_same_v<T, std::string>) return v.is_string();
    else return true;  // other types: nlohmann's conversion decides (and names no key)
  }
  template <class T>
  static std::string type_name() {
    if constexpr (std::is_same_v<T, bool>) return "true or false";
    else if constexpr (std::is_enum_v<T>) return "a string";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_arithmetic_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::string>) return "a string";
    else return "a valid value";
  }

  const nlohmann::json& j_;
  std::string what_;
  std::vector<std::string> known_;
};

/// Throws std::invalid_argument "<what>: expected a JSON object" for a
/// non-object; then runs `read(fields)` (one fields("key", dst) per option) and
/// refuses keys it did not read. Any other JSON error becomes
/// std::invalid_argument "<what>: ...".
template <class Read>
void read_json_options(const nlohmann::json& j, const std::string& what, Read&& read) {
  if (!j.is_object()) throw std::invalid_argument(what + ": expected a JSON object");
  JsonFields fields(j, what);
  try {
    read(fields);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(what + ": " + e.what());
  }
  fields.check_unknown();
}

}  // namespace stamo
