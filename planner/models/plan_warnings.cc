#include "stamo/models/plan_warnings.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace stamo {

void PlanWarningOptions::validate() const {
  if (!(low_confidence >= 0 && low_confidence <= 1))
    throw std::invalid_argument("PlanWarningOptions: low_confidence must be in [0, 1], got " + std::to_string(low_confidence));
  if (!(saturated_fraction >= 0 && saturated_fraction <= 1))
    throw std::invalid_argument("PlanWarningOptions: saturated_fraction must be in [0, 1], got " +
                                std::to_string(saturated_fraction));
}

std::vector<std::string> plan_warnings(const PlanResult& plan, const Eigen::VectorXd& low,
                                       const Eigen::VectorXd& high, const PlanWarningOptions& options) {
  options.validate();
  std::vector<std::string> out;
  if (!plan) return out;
  char buf[256];
  if (plan.confidence < options.low_confidence) {
    std::snprintf(buf, sizeof(buf),
                  "confidence %.2f is below %.2f: the start or goal lies far from the model's data "
                  "(an image of another scene or camera?)",
                  plan.confidence, options.low_confidence);
    out.emplace_back(buf);
  }
  const long steps = plan.actions.rows(), dims = plan.actions.cols();
  if (steps == 0 || low.size() != dims || high.size() != dims) return out;
  auto at = [](double v, double bound) {
    return std::isfinite(bound) && std::abs(v - bound) <= 1e-9 * (1 + std::abs(bound));
  };
  long held = 0, worst_dim = -1, worst = 0;
  std::vector<long> per_dim(static_cast<size_t>(dims), 0);
  for (long t = 0; t < steps; ++t) {
    bool any = false;
    for (long j = 0; j < dims; ++j)
      if (at(plan.actions(t, j), low[j]) || at(plan.actions(t, j), high[j])) {
        any = true;
        ++per_dim[static_cast<size_t>(j)];
      }
    held += any;
  }
  for (long j = 0; j < dims; ++j)
    if (per_dim[static_cast<size_t>(j)] > worst) {
      worst = per_dim[static_cast<size_t>(j)];
      worst_dim = j;
    }
  if (held > 0 && static_cast<double>(held) >= options.saturated_fraction * static_cast<double>(steps)) {
    std::snprintf(buf, sizeof(buf),
                  "%ld of %ld steps hold an action at its bound (a%ld in %ld): the motion asks for more than "
                  "the bounds allow, so the plan may stop short (try more segments: --max-waypoints)",
                  held, steps, worst_dim, worst);
    out.emplace_back(buf);
  }
  return out;
}

}  // namespace stamo
