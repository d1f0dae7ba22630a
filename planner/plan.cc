#include "stamo/planner/plan.h"

namespace stamo {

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

}  // namespace stamo
