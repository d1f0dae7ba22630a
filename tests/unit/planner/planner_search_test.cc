// The planner's "cem" search: CEM over the first chunks through learned latent dynamics,
// warm-started from the head's actions (the push_cube bundle's default).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dinowm_fixtures.h"
#include "planner_world.h"
#include "stamo/models/latent_dynamics.h"
#include "stamo/planner/planner.h"

namespace stamo {
namespace {

using namespace stamo::testing;

/// A head that decodes only half of each segment's motion: the straight plan stops halfway.
class HalfHead : public PlaneHead {
 public:
  using PlaneHead::PlaneHead;
  Eigen::MatrixXd predict_rows(const Eigen::MatrixXd& in) const override { return 0.5 * PlaneHead::predict_rows(in); }
};

constexpr int kChunk = 2;
constexpr double kBound = 0.03;

/// Latent dynamics of the open point world (no walls): random piecewise-constant actions,
/// latents from the embedding, trained for a few hundred steps.
std::shared_ptr<const LatentDynamics> point_dynamics(const Embedding& e) {
  keep_freed_memory();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(0.05, 0.95), act(-kBound, kBound);
  std::vector<FeatureEpisode> eps;
  for (int n = 0; n < 120; ++n) {
    FeatureEpisode ep;
    const int T = 24;
    ep.actions.resize(T, 2);
    Eigen::Vector2d p(pos(rng), pos(rng)), dir(act(rng), act(rng));
    for (int t = 0; t < T; ++t) {
      if (t % 4 == 0) dir = Eigen::Vector2d(act(rng), act(rng));
      ep.features.push_back(e(p.x(), p.y()).matrix());
      ep.actions.row(t) = dir.cast<float>().transpose();
      p += dir;
    }
    eps.push_back(std::move(ep));
  }
  LatentDynamicsOptions o;
  o.tokens = 2;
  o.feature_dim = 4;
  o.action_dim = 2;
  o.frameskip = kChunk;
  o.embed_dim = 32;
  o.layers = 2;
  o.heads = 4;
  o.mlp_dim = 64;
  auto p = std::make_shared<LatentDynamics>(o, 5);
  p->set_action_bounds(Eigen::Vector2f::Constant(-kBound), Eigen::Vector2f::Constant(kBound));
  PredictorTrainOptions to;
  to.steps = 1500;
  to.batch = 64;
  to.seed = 5;
  train_predictor(*p, eps, to);
  return p;
}

PlannerParts parts(const Embedding& e, std::shared_ptr<const LatentDynamics> dynamics) {
  PlannerParts p;
  p.encoder = std::make_shared<DotEncoder>(e);
  p.linear_head = std::make_shared<HalfHead>(e, kChunk);
  p.latent_predictor = std::move(dynamics);
  p.action_low = Eigen::Vector2d::Constant(-kBound);
  p.action_high = Eigen::Vector2d::Constant(kBound);
  p.chunk = kChunk;
  p.motion_length = 0.05;
  p.name = "search-test";
  return p;
}

Eigen::Vector2d execute(Eigen::Vector2d s, const Eigen::MatrixXd& actions) {
  for (long t = 0; t < actions.rows(); ++t) s += actions.row(t).transpose();
  return s;
}

class PlannerSearch : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { dynamics_ = point_dynamics(Embedding()); }
  static void TearDownTestSuite() { dynamics_.reset(); }
  static std::shared_ptr<const LatentDynamics> dynamics_;
  const Embedding e_;
};
std::shared_ptr<const LatentDynamics> PlannerSearch::dynamics_;

TEST_F(PlannerSearch, CemThroughLearnedDynamicsFixesAWeakHead) {
  const Planner planner(parts(e_, dynamics_));
  const Eigen::Vector2d start(0.2, 0.2), goal(0.2, 0.4);
  PlanOptions o;
  o.refine = false;
  o.path_planner = PathPlanner::kNone;
  o.search = PlanSearch::kNone;
  const PlanResult head_only = planner.plan_latent(e_(start.x(), start.y()), e_(goal.x(), goal.y()), o);
  ASSERT_TRUE(head_only) << head_only.message;
  const double head_err = (execute(start, head_only.actions) - goal).norm();
  EXPECT_NEAR(head_err, 0.1, 0.01);  // the half head stops halfway

  o.search = PlanSearch::kCem;
  const PlanResult searched = planner.plan_latent(e_(start.x(), start.y()), e_(goal.x(), goal.y()), o);
  ASSERT_TRUE(searched) << searched.message;
  const int K = static_cast<int>(head_only.waypoints.size()) - 1;  // 4 segments of 0.05
  ASSERT_EQ(K, 4);
  ASSERT_EQ(searched.actions.rows(), K * kChunk);  // the horizon is capped at K
  ASSERT_EQ(searched.waypoints.size(), head_only.waypoints.size());
  EXPECT_GE(searched.actions.minCoeff(), -kBound);
  EXPECT_LE(searched.actions.maxCoeff(), kBound);
  const double cem_err = (execute(start, searched.actions) - goal).norm();
  EXPECT_LT(cem_err, 0.4 * head_err) << "head " << head_err << ", cem " << cem_err;
  // The waypoints are the dynamics' predictions: the last one lies near where the actions lead.
  const Eigen::Vector2d predicted_end = e_.inverse(searched.waypoints.back());
  EXPECT_LT((predicted_end - execute(start, searched.actions)).norm(), 0.05);
  EXPECT_GT(searched.timings.search_ms, 0.0);

  // Same seed, same plan.
  const PlanResult again = planner.plan_latent(e_(start.x(), start.y()), e_(goal.x(), goal.y()), o);
  EXPECT_TRUE(again.actions.isApprox(searched.actions));
}

TEST_F(PlannerSearch, BundleDefaultSearchApplies) {
  PlannerParts p = parts(e_, dynamics_);
  p.search = PlanSearch::kCem;
  const Planner planner(std::move(p));
  EXPECT_EQ(planner.default_search(), PlanSearch::kCem);
  PlanOptions o;
  o.refine = false;
  o.path_planner = PathPlanner::kNone;
  const PlanResult r = planner.plan_latent(e_(0.2, 0.2), e_(0.2, 0.4), o);
  ASSERT_TRUE(r) << r.message;
  EXPECT_GT(r.timings.search_ms, 0.0);
  o.search = PlanSearch::kNone;
  EXPECT_EQ(planner.plan_latent(e_(0.2, 0.2), e_(0.2, 0.4), o).timings.search_ms, 0.0);
}

TEST_F(PlannerSearch, BadSearchRequestsAreInvalidInput) {
  const Planner without(parts(e_, nullptr));
  PlanOptions o;
  o.search = PlanSearch::kCem;
  const PlanResult r = without.plan_latent(e_(0.2, 0.2), e_(0.2, 0.4), o);
  EXPECT_EQ(r.status, PlanStatus::kInvalidInput);
  EXPECT_NE(r.message.find("latent_predictor"), std::string::npos) << r.message;

  const Planner with(parts(e_, dynamics_));
  try {  // an unknown search is refused where its name is read (flags, manifests, the wire)
    (void)parse_plan_search("mppi");
    ADD_FAILURE() << "search 'mppi' parsed";
  } catch (const std::invalid_argument& x) {
    EXPECT_NE(std::string(x.what()).find("unknown search 'mppi'"), std::string::npos) << x.what();
  }
  o.search = PlanSearch::kCem;
  EXPECT_TRUE(with.plan_latent(e_(0.2, 0.2), e_(0.2, 0.4), o)) << "the planner with dynamics searches";
}

TEST_F(PlannerSearch, MismatchedDynamicsAreRefusedNamingBothShapes) {
  LatentDynamicsOptions o = disc_predictor_options(kChunk);  // 64 x 3 features
  auto wrong = std::make_shared<const LatentDynamics>(o, 1);
  try {
    Planner planner(parts(e_, wrong));
    FAIL() << "a 64x3 predictor was accepted for 2x4 latents";
  } catch (const std::invalid_argument& ex) {
    const std::string m = ex.what();
    EXPECT_NE(m.find("64x3"), std::string::npos) << m;
    EXPECT_NE(m.find("2x4"), std::string::npos) << m;
  }
  PlannerParts p = parts(e_, nullptr);
  p.search = PlanSearch::kCem;
  EXPECT_THROW(Planner{std::move(p)}, std::invalid_argument);
}

}  // namespace
}  // namespace stamo
