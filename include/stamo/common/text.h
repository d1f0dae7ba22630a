#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace stamo {

/// `s` made safe to echo in a one-line message or a log: control characters and DEL
/// become \xNN (\n, \t, \r as such), a backslash becomes \\, and input longer than
/// `max_bytes` is cut there with "...(<N> bytes)" appended. Other bytes (UTF-8
/// included) are kept.
std::string escape_for_message(std::string_view s, size_t max_bytes = 200);

/// Whether `s` holds a control character (bytes 0x00-0x1f or 0x7f).
bool has_control_char(std::string_view s);

/// Why `name` is not a plain file name inside a folder, or "" if it is one: a plain
/// name is non-empty, at most 255 bytes, not "." or "..", and holds no '/', no '\\' and
/// no control character (so it cannot leave the folder, be absolute, or hide in a
/// terminal).
std::string plain_file_name_problem(std::string_view name);

}  // namespace stamo
