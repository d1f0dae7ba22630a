#include "stamo/common/text.h"

#include <cstdio>

namespace stamo {

std::string escape_for_message(std::string_view s, size_t max_bytes) {
  const bool cut = s.size() > max_bytes;
  const std::string_view keep = cut ? s.substr(0, max_bytes) : s;
  std::string out;
  out.reserve(keep.size() + 16);
  for (const char ch : keep) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  if (cut) out += "...(" + std::to_string(s.size()) + " bytes)";
  return out;
}

bool has_control_char(std::string_view s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) return true;
  }
  return false;
}

std::string plain_file_name_problem(std::string_view name) {
  if (name.empty()) return "is empty";
  if (name.size() > 255) return "is longer than 255 bytes";
  if (name == "." || name == "..") return "is not a file name";
  if (name.find('/') != std::string_view::npos) return "contains '/' (only plain names inside the folder)";
  if (name.find('\\') != std::string_view::npos) return "contains '\\' (only plain names inside the folder)";
  if (has_control_char(name)) return "contains a control character";
  return "";
}

}  // namespace stamo
