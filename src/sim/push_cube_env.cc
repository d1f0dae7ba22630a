#include <mujoco/mujoco.h>

#include <cmath>

#include "mujoco_env.h"
#include "tasks.h"

namespace stamo::sim::tasks {
namespace {

using namespace push_cube;

TaskSpec push_cube_spec() {
  TaskSpec t;
  t.name = "push_cube";
  t.state_names = {"ee_x",    "ee_y",    "cube_x",  "cube_y",  "cube_z",  "cube_qw", "cube_qx", "cube_qy", "cube_qz",
                   "ee_vx",   "ee_vy",   "cube_vx", "cube_vy", "cube_vz", "cube_wx", "cube_wy", "cube_wz"};
  t.goal_indices = {2, 3};
  t.success_threshold = kThreshold;
  t.max_episode_steps = kMaxSteps;
  t.action.dim = 2;
  t.action.low = Eigen::VectorXd::Constant(2, -kStep);
  t.action.high = Eigen::VectorXd::Constant(2, kStep);
  t.action.meaning = {"dx [m]", "dy [m]"};
  t.action.control_hz = 10.0;
  t.target_low = Eigen::Vector2d::Constant(-kWorkspace);
  t.target_high = Eigen::Vector2d::Constant(kWorkspace);
  t.distractor_center = Eigen::Vector2d(0.0, 0.0);
  t.distractor_radius = 0.26;
  t.distractor_z = 0.0;
  return t;
}

/// Point effector pushing a cube; goal = cube (x, y) 8-20 cm from its start.
class PushCubeEnv final : public MujocoEnv {
 public:
  explicit PushCubeEnv(const EnvOptions& options) : MujocoEnv(push_cube_spec(), options) {}

  Eigen::VectorXd sample_goal(std::mt19937_64& rng) const override {
    const Eigen::VectorXd s = state();
    const Eigen::Vector2d cube(s[2], s[3]);
    Eigen::Vector2d g(uniform(rng, -0.15, 0.15), uniform(rng, -0.15, 0.15));
    for (int i = 0; i < 1000 && ((g - cube).norm() < 0.08 || (g - cube).norm() > 0.2); ++i)
      g = Eigen::Vector2d(uniform(rng, -0.15, 0.15), uniform(rng, -0.15, 0.15));
    // Goal state: cube at the goal, upright; effector just behind it along the push.
    Eigen::Vector2d dir = g - cube;
    dir = dir.norm() > 1e-9 ? Eigen::Vector2d(dir.normalized()) : Eigen::Vector2d(1.0, 0.0);
    const Eigen::Vector2d ee = g - dir * (kCubeHalf + kEeRadius + 0.01);
    Eigen::VectorXd goal = Eigen::VectorXd::Zero(17);
    goal << ee.x(), ee.y(), g.x(), g.y(), kCubeHalf, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0;
    return goal;
  }

 protected:
  void sample_initial(std::mt19937_64& rng) override {
    mjData* d = data();
    const Eigen::Vector2d cube(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1));
    Eigen::Vector2d ee(uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2));
    for (int i = 0; i < 1000 && (ee - cube).norm() < 0.12; ++i)
      ee = Eigen::Vector2d(uniform(rng, -0.2, 0.2), uniform(rng, -0.2, 0.2));
    const double qpos[9] = {ee.x(), ee.y(), cube.x(), cube.y(), kCubeHalf, 1, 0, 0, 0};
    for (int i = 0; i < 9; ++i) d->qpos[i] = qpos[i];
  }
};

}  // namespace

std::unique_ptr<Environment> make_push_cube(const EnvOptions& options) {
  return std::make_unique<PushCubeEnv>(options);
}

}  // namespace stamo::sim::tasks
