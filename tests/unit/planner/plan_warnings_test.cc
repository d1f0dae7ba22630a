#include "stamo/models/plan_warnings.h"

#include <gtest/gtest.h>

namespace stamo {
namespace {

PlanResult ok_plan(const Eigen::MatrixXd& actions, double confidence = 1.0) {
  PlanResult r;
  r.status = PlanStatus::kOk;
  r.actions = actions;
  r.chunk = 4;
  r.confidence = confidence;
  return r;
}

const Eigen::VectorXd kLow = Eigen::VectorXd::Constant(2, -0.01), kHigh = Eigen::VectorXd::Constant(2, 0.01);

TEST(PlanWarnings, APlanHoldingAnActionAtItsBoundIsNamed) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(20, 2, 0.002);
  a.col(1).setConstant(-0.01);  // a1 at its lower bound for all 20 steps
  const auto w = plan_warnings(ok_plan(a), kLow, kHigh);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("20 of 20 steps"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("a1"), std::string::npos) << w[0];
}

TEST(PlanWarnings, LowConfidenceIsNamed) {
  const auto w = plan_warnings(ok_plan(Eigen::MatrixXd::Zero(8, 2), 0.08), kLow, kHigh);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("confidence 0.08"), std::string::npos) << w[0];
}

TEST(PlanWarnings, AnUnremarkablePlanOrAFailedOneHasNone) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(20, 2, 0.005);
  a(3, 0) = 0.01;  // one step of 20 at a bound: below the 25% that is worth a word
  EXPECT_TRUE(plan_warnings(ok_plan(a), kLow, kHigh).empty());
  PlanResult failed = ok_plan(a, 0.01);
  failed.status = PlanStatus::kNoPath;
  EXPECT_TRUE(plan_warnings(failed, kLow, kHigh).empty());
  // Unbounded actions never count as held.
  const Eigen::VectorXd inf = Eigen::VectorXd::Constant(2, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(plan_warnings(ok_plan(a), -inf, inf).empty());
}

TEST(PlanWarningOptions, ValidateRefusesThresholdsOutsideZeroToOne) {
  EXPECT_NO_THROW(PlanWarningOptions{}.validate());
  PlanWarningOptions o;
  o.low_confidence = 1.5;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = {};
  o.saturated_fraction = -0.1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
