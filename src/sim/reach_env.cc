#include <mujoco/mujoco.h>

#include "mujoco_env.h"
#include "tasks.h"

namespace stamo::sim::tasks {
namespace {

using namespace reach;

TaskSpec reach_spec() {
  TaskSpec t;
  t.name = "reach";
  t.state_names = {"ee_x", "ee_y", "ee_z", "ee_vx", "ee_vy", "ee_vz"};
  t.goal_indices = {0, 1, 2};
  t.success_threshold = kThreshold;
  t.max_episode_steps = kMaxSteps;
  t.action.dim = 3;
  t.action.low = Eigen::VectorXd::Constant(3, -kStep);
  t.action.high = Eigen::VectorXd::Constant(3, kStep);
  t.action.meaning = {"dx [m]", "dy [m]", "dz [m]"};
  t.action.control_hz = 10.0;
  t.target_low = Eigen::Vector3d(-0.2, -0.2, 0.04);
  t.target_high = Eigen::Vector3d(0.2, 0.2, 0.25);
  t.distractor_center = Eigen::Vector2d(0.0, 0.0);
  t.distractor_radius = 0.18;
  t.distractor_z = 0.0;
  return t;
}

Eigen::Vector3d sample_point(std::mt19937_64& rng) {
  return {uniform(rng, -0.16, 0.16), uniform(rng, -0.16, 0.16), uniform(rng, 0.06, 0.22)};
}

/// Point effector above a table; goal = a point above the table at least 10 cm away.
class ReachEnv final : public MujocoEnv {
 public:
  explicit ReachEnv(const EnvOptions& options) : MujocoEnv(reach_spec(), options) {}

  Eigen::VectorXd sample_goal(std::mt19937_64& rng) const override {
    const Eigen::Vector3d ee = state().head<3>();
    Eigen::Vector3d p = sample_point(rng);
    for (int i = 0; i < 100 && (p - ee).norm() < 0.1; ++i) p = sample_point(rng);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(6);
    g.head<3>() = p;
    return g;
  }

 protected:
  void sample_initial(std::mt19937_64& rng) override {
    const Eigen::Vector3d p = sample_point(rng);
    for (int i = 0; i < 3; ++i) data()->qpos[i] = p[i];
  }

  // A dark "drop shadow" disk on the table under the effector (visual only), so the
  // effector's height is visible as its offset from the shadow in the oblique camera.
  void decorate(mjvScene& scene) const override {
    if (scene.ngeom >= scene.maxgeom) return;
    const mjtNum size[3] = {kRadius, kRadius, 0.0015};
    const mjtNum pos[3] = {data()->qpos[0], data()->qpos[1], 0.0015};
    const float rgba[4] = {0.30f, 0.30f, 0.32f, 1.0f};
    mjvGeom* g = scene.geoms + scene.ngeom++;
    mjv_initGeom(g, mjGEOM_CYLINDER, size, pos, nullptr, rgba);
    g->category = mjCAT_DECOR;
  }
};

}  // namespace

std::unique_ptr<Environment> make_reach(const EnvOptions& options) { return std::make_unique<ReachEnv>(options); }

}  // namespace stamo::sim::tasks
