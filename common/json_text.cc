#include "stamo/common/json_text.h"

#include <stdexcept>

namespace stamo {

void check_json_text(std::string_view text, const JsonTextLimits& limits, const std::string& origin,
                     const std::string& what) {
  if (text.size() > limits.max_bytes)
    throw std::runtime_error(origin + ": " + what + " has " + std::to_string(text.size()) +
                             " bytes, more than the limit " + std::to_string(limits.max_bytes));
  size_t depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limits.max_depth)
        throw std::runtime_error(origin + ": " + what + " nests arrays/objects deeper than the limit " +
                                 std::to_string(limits.max_depth));
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

}  // namespace stamo
