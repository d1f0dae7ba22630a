#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stamo/models/plan.h"

namespace stamo {

/// When a successful plan deserves a word to its user.
struct PlanWarningOptions {
  /// Confidence below this: an end lies far from the model's data (e.g. an image of another scene).
  double low_confidence = 0.5;
  /// Warn when at least this fraction of the plan's steps hold some action coordinate at a bound:
  /// the head asked for more than the bounds allow, so the plan moves less than the motion needs.
  double saturated_fraction = 0.25;
  /// Throws std::invalid_argument naming the value: low_confidence and saturated_fraction in [0, 1].
  void validate() const;
};

/// One-line warnings about an OK plan (none for a failed one): low confidence; actions held at their
/// bounds `low` / `high` (a each; a coordinate counts as held if within 1e-9 of its bound x (1 +
/// |bound|)). Each line names the figures it judged.
std::vector<std::string> plan_warnings(const PlanResult& plan, const Eigen::VectorXd& low,
                                       const Eigen::VectorXd& high, const PlanWarningOptions& options = {});

}  // namespace stamo
