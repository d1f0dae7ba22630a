#include "stamo/models/plan.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "stamo/common/json_options.h"
#include "stamo/path/latent_path.h"

namespace stamo {

// Defined here (not in latent_path.cc) so that the torch- and OMPL-free client library, which
// validates PlanOptions, links without the path planners.
namespace {
// The order of names in messages and flags' help.
constexpr PathPlanner kPathPlanners[] = {PathPlanner::kRrtConnect, PathPlanner::kRoadmap, PathPlanner::kPrm,
                                         PathPlanner::kBitStar, PathPlanner::kNone};

std::string joined_path_planner_names() {
  std::string out;
  for (const PathPlanner p : kPathPlanners) out += (out.empty() ? "" : ", ") + std::string(to_string(p));
  return out;
}
}  // namespace

std::string_view to_string(PathPlanner planner) {
  switch (planner) {
    case PathPlanner::kRoadmap: return "roadmap";
    case PathPlanner::kRrtConnect: return "rrtconnect";
    case PathPlanner::kPrm: return "prm";
    case PathPlanner::kBitStar: return "bitstar";
    case PathPlanner::kNone: return "none";
  }
  return "unknown";
}

PathPlanner parse_path_planner(std::string_view name) {
  for (const PathPlanner p : kPathPlanners)
    if (to_string(p) == name) return p;
  throw std::invalid_argument("unknown path planner '" + printable(std::string(name)) + "' (" +
                              joined_path_planner_names() + ")");
}

std::vector<std::string> path_planner_names() {
  std::vector<std::string> out;
  for (const PathPlanner p : kPathPlanners) out.emplace_back(to_string(p));
  return out;
}

std::string_view to_string(PlanSearch search) { return search == PlanSearch::kCem ? "cem" : "none"; }

PlanSearch parse_plan_search(std::string_view name) {
  if (name == "none") return PlanSearch::kNone;
  if (name == "cem") return PlanSearch::kCem;
  throw std::invalid_argument("unknown search '" + printable(std::string(name)) + "' (none, cem)");
}

std::string_view to_string(SearchSeed seed) { return seed == SearchSeed::kGraph ? "graph" : "line"; }

SearchSeed parse_search_seed(std::string_view name) {
  if (name == "line") return SearchSeed::kLine;
  if (name == "graph") return SearchSeed::kGraph;
  throw std::invalid_argument("unknown search seed '" + printable(std::string(name)) + "' (line, graph)");
}

void to_json(nlohmann::json& j, PathPlanner v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, PathPlanner& v) { v = parse_path_planner(json_name(j, "path planner")); }
void to_json(nlohmann::json& j, PlanSearch v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, PlanSearch& v) { v = parse_plan_search(json_name(j, "search")); }
void to_json(nlohmann::json& j, SearchSeed v) { j = std::string(to_string(v)); }
void from_json(const nlohmann::json& j, SearchSeed& v) { v = parse_search_seed(json_name(j, "search seed")); }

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

void PlanOptions::validate() const {
  if (const std::string why = validate_plan_options(*this); !why.empty()) throw std::invalid_argument("PlanOptions: " + why);
}

std::string validate_plan_options(const PlanOptions& o) {
  if (o.min_waypoints < 1 || o.max_waypoints < o.min_waypoints || o.max_waypoints > kMaxSegments)
    return "bad waypoint bounds min " + std::to_string(o.min_waypoints) + " max " +
           std::to_string(o.max_waypoints) + " (need 1 <= min <= max <= " + std::to_string(kMaxSegments) + ")";
  if (!std::isfinite(o.deadline_ms) || o.deadline_ms < 0)
    return "deadline_ms must be finite and >= 0 (0: none), got " + std::to_string(o.deadline_ms);
  if (!o.head.empty() && o.head != "linear" && o.head != "mlp")
    return "unknown head '" + printable(o.head) + "' (linear, mlp, or empty for the model's default)";
  if (o.max_path_checks < 0)
    return "max_path_checks must be >= 0 (0: no cap), got " + std::to_string(o.max_path_checks);
  return "";
}

}  // namespace stamo
