#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <type_traits>

namespace stamo {

/// `v` as the integer type T if it is a JSON number holding an integer value within T's range
/// (3, 3.0 and 1e3 count; 2.5, 1e30, NaN and 2^40 for an int do not), else nullopt. Use it
/// before nlohmann's get<T> on hostile input: that converts a floating-point number out of T's
/// range with a static_cast, which is undefined behaviour (found by fuzz_manifest).
template <class T>
std::optional<T> json_integer(const nlohmann::json& v) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  using L = std::numeric_limits<T>;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(L::max())) return std::nullopt;
    return static_cast<T>(u);
  }
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if constexpr (std::is_unsigned_v<T>) {
      if (i < 0 || static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(L::max())) return std::nullopt;
    } else {
      if (i < static_cast<std::int64_t>(L::min()) || i > static_cast<std::int64_t>(L::max())) return std::nullopt;
    }
    return static_cast<T>(i);
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    // [min, 2^digits) is exactly representable as bounds in a double for every integer type.
    const double hi = std::ldexp(1.0, L::digits), lo = std::is_signed_v<T> ? -hi : 0.0;
    if (!std::isfinite(d) || d != std::floor(d) || d < lo || d >= hi) return std::nullopt;
    return static_cast<T>(d);
  }
  return std::nullopt;
}

}  // namespace stamo
