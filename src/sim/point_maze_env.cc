#include <mujoco/mujoco.h>

#include <vector>

#include "mujoco_env.h"
#include "tasks.h"

namespace stamo::sim::tasks {
namespace {

using namespace maze;

TaskSpec point_maze_spec() {
  TaskSpec t;
  t.name = "point_maze";
  t.state_names = {"agent_x", "agent_y", "agent_vx", "agent_vy"};
  t.goal_indices = {0, 1};
  t.success_threshold = kThreshold;
  t.max_episode_steps = kMaxSteps;
  t.action.dim = 2;
  t.action.low = Eigen::VectorXd::Constant(2, -kStep);
  t.action.high = Eigen::VectorXd::Constant(2, kStep);
  t.action.meaning = {"dx [m]", "dy [m]"};
  t.action.control_hz = 10.0;
  t.target_low = Eigen::Vector2d::Constant(-0.25);
  t.target_high = Eigen::Vector2d::Constant(0.25);
  t.distractor_center = Eigen::Vector2d(0.0, 0.0);
  t.distractor_radius = 0.2;
  t.distractor_z = 0.0;
  t.distractor_size = 0.035;
  return t;
}

std::vector<std::array<int, 2>> open_cells() {
  std::vector<std::array<int, 2>> cells;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c)
      if (kLayout[r][c] == 0) cells.push_back({r, c});
  return cells;
}

// A random open cell.
std::array<int, 2> sample_cell(std::mt19937_64& rng, const std::vector<std::array<int, 2>>& cells) {
  return cells[rng() % cells.size()];
}

/// Point mass in the D4RL U-maze; start and goal in different open cells.
class PointMazeEnv final : public MujocoEnv {
 public:
  explicit PointMazeEnv(const EnvOptions& options) : MujocoEnv(point_maze_spec(), options) {}

  Eigen::VectorXd sample_goal(std::mt19937_64& rng) const override {
    const auto cells = open_cells();
    const double x = data()->qpos[0], y = data()->qpos[1];
    std::array<int, 2> cell = sample_cell(rng, cells);
    for (int i = 0; i < 1000; ++i) {
      const auto c = cell_center(cell[0], cell[1]);
      if (std::abs(c[0] - x) > kCell / 2 || std::abs(c[1] - y) > kCell / 2) break;  // another cell
      cell = sample_cell(rng, cells);
    }
    const auto c = cell_center(cell[0], cell[1]);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(4);
    g[0] = c[0] + uniform(rng, -0.03, 0.03);
    g[1] = c[1] + uniform(rng, -0.03, 0.03);
    return g;
  }

 protected:
  void sample_initial(std::mt19937_64& rng) override {
    const auto cell = sample_cell(rng, open_cells());
    const auto c = cell_center(cell[0], cell[1]);
    data()->qpos[0] = c[0] + uniform(rng, -0.03, 0.03);
    data()->qpos[1] = c[1] + uniform(rng, -0.03, 0.03);
  }
};

}  // namespace

std::unique_ptr<Environment> make_point_maze(const EnvOptions& options) {
  return std::make_unique<PointMazeEnv>(options);
}

}  // namespace stamo::sim::tasks
