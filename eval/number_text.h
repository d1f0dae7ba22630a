// Number formatting shared by the report writers of stamo_eval (internal to eval/).
#pragma once

#include <cstdio>
#include <string>

namespace stamo::eval_text {

/// `v` printed with the printf format `f` (one double conversion; at most 63 characters).
inline std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/// A duration in ms: "12.3 ms", or "4.5 s" from 1000 ms on.
inline std::string ms(double v) { return v >= 1000 ? fmt("%.1f s", v / 1000) : fmt("%.1f ms", v); }

}  // namespace stamo::eval_text
