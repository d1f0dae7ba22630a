#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace stamo {

/// Bounds on JSON text read from a file or the network, checked before parsing.
struct JsonTextLimits {
  size_t max_bytes = 1 << 20;  ///< text length
  size_t max_depth = 64;       ///< nesting of arrays and objects
};

/// Throws std::runtime_error "<origin>: <what> ..." if `text` is longer than
/// limits.max_bytes or nests arrays/objects deeper than limits.max_depth (counted
/// outside strings, without parsing: a deep or huge text costs one linear scan, never
/// the recursion of a parser or serializer).
void check_json_text(std::string_view text, const JsonTextLimits& limits, const std::string& origin,
                     const std::string& what = "JSON text");

}  // namespace stamo
