#include "stamo/planner/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "stamo/planner/latent_path.h"

namespace stamo {

// Defined here (not in latent_path.cc) so that the torch- and OMPL-free client library, which
// validates PlanOptions, links without the path planners.
std::vector<std::string> path_planner_names() { return {"rrtconnect", "roadmap", "prm", "bitstar", "none"}; }

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kInvalidInput: return "invalid_input";
    case PlanStatus::kNoPath: return "no_path";
    case PlanStatus::kDeadlineExceeded: return "deadline_exceeded";
  }
  return "unknown";
}

const char* to_string(PathMode mode) {
  switch (mode) {
    case PathMode::kStraight: return "straight";
    case PathMode::kOmpl: return "ompl";
    case PathMode::kRoadmap: return "roadmap";
  }
  return "unknown";
}

std::string printable(const std::string& s, int max_chars) {
  std::string out;
  const size_t n = std::min(s.size(), static_cast<size_t>(std::max(0, max_chars)));
  for (size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char buf[5];
      std::snprintf(buf, sizeof(buf), "\\x%02x", c);
      out += buf;
    }
  }
  if (n < s.size()) out += "... (" + std::to_string(s.size()) + " bytes)";
  return out;
}

std::string validate_plan_options(const PlanOptions& o) {
  if (o.min_waypoints < 1 || o.max_waypoints < o.min_waypoints || o.max_waypoints > kMaxSegments)
    return "bad waypoint bounds min " + std::to_string(o.min_waypoints) + " max " +
           std::to_string(o.max_waypoints) + " (need 1 <= min <= max <= " + std::to_string(kMaxSegments) + ")";
  if (!std::isfinite(o.deadline_ms) || o.deadline_ms < 0)
    return "deadline_ms must be finite and >= 0 (0: none), got " + std::to_string(o.deadline_ms);
  if (!o.head.empty() && o.head != "linear" && o.head != "mlp")
    return "unknown head '" + printable(o.head) + "' (linear, mlp, or empty for the model's default)";
  if (!o.search.empty() && o.search != "none" && o.search != "cem")
    return "unknown search '" + printable(o.search) + "' (none, cem)";
  if (!o.search_seed.empty() && o.search_seed != "line" && o.search_seed != "graph")
    return "unknown search seed '" + printable(o.search_seed) + "' (line, graph)";
  if (o.max_path_checks < 0)
    return "max_path_checks must be >= 0 (0: no cap), got " + std::to_string(o.max_path_checks);
  const auto names = path_planner_names();
  if (std::find(names.begin(), names.end(), o.path_planner) == names.end())
    return "unknown path planner '" + printable(o.path_planner) + "' (rrtconnect, roadmap, prm, bitstar, none)";
  return "";
}

}  // namespace stamo
