#pragma once

#include <string_view>

namespace stamo {

/// Name of the environment variable that selects fault points (crash tests).
inline constexpr const char* kFaultEnvVar = "STAMO_FAULT_AT";

/// A named point where a crash test may stop the process: when the environment
/// variable STAMO_FAULT_AT holds `name` (or a comma-separated list containing it;
/// `name#N` stops at the N-th time the process reaches that point, default the first),
/// the process prints "stamo: fault injected at <name>" on stderr and calls std::abort()
/// (no destructors, no cleanup: what a kill -9 or a power cut leaves). Without the
/// variable it costs one getenv. Thread-safe. The points are listed in
/// docs/bundle-format.md.
void fault_point(std::string_view name);

}  // namespace stamo
