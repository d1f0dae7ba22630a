#include <mujoco/mujoco.h>

#include "mujoco_env.h"
#include "tasks.h"

namespace stamo::sim::tasks {
namespace {

using namespace wall;

TaskSpec wall_spec() {
  TaskSpec t;
  t.name = "wall";
  t.state_names = {"agent_x", "agent_y", "agent_vx", "agent_vy"};
  t.goal_indices = {0, 1};
  t.success_threshold = kThreshold;
  t.max_episode_steps = kMaxSteps;
  t.action.dim = 2;
  t.action.low = Eigen::VectorXd::Constant(2, -kStep);
  t.action.high = Eigen::VectorXd::Constant(2, kStep);
  t.action.meaning = {"dx [m]", "dy [m]"};
  t.action.control_hz = 10.0;
  t.target_low = Eigen::Vector2d::Constant(-(kHalfArena - kRadius));
  t.target_high = Eigen::Vector2d::Constant(kHalfArena - kRadius);
  t.distractor_center = Eigen::Vector2d(0.0, 0.0);
  t.distractor_radius = 0.3;
  t.distractor_z = 0.0;
  t.distractor_size = 0.04;
  return t;
}

// A position on the side `side` (+1: x > 0, -1: x < 0), clear of the walls.
Eigen::Vector2d sample_on_side(std::mt19937_64& rng, double side) {
  const double lim = kHalfArena - kRadius - 0.025;
  return {side * uniform(rng, kDividerHalf + kRadius + 0.02, lim), uniform(rng, -lim, lim)};
}

/// Point agent in a square arena split by a wall with one door; the goal is always on
/// the other side of the wall from the start.
class WallEnv final : public MujocoEnv {
 public:
  explicit WallEnv(const EnvOptions& options) : MujocoEnv(wall_spec(), options) {}

  Eigen::VectorXd sample_goal(std::mt19937_64& rng) const override {
    const double side = data()->qpos[0] >= 0 ? -1.0 : 1.0;
    Eigen::VectorXd g = Eigen::VectorXd::Zero(4);
    g.head<2>() = sample_on_side(rng, side);
    return g;
  }

 protected:
  void sample_initial(std::mt19937_64& rng) override {
    const double side = rng() % 2 ? 1.0 : -1.0;
    const Eigen::Vector2d p = sample_on_side(rng, side);
    data()->qpos[0] = p.x();
    data()->qpos[1] = p.y();
  }
};

}  // namespace

std::unique_ptr<Environment> make_wall(const EnvOptions& options) { return std::make_unique<WallEnv>(options); }

}  // namespace stamo::sim::tasks
