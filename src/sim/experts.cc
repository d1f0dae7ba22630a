#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>

#include "tasks.h"

namespace stamo::sim::tasks {
namespace {

Eigen::Vector2d perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

/// reach: straight to the goal (each axis clipped by the environment).
class ReachExpert final : public Policy {
 public:
  Eigen::VectorXd act(const Environment& env) override {
    return env.goal().head<3>() - env.state().head<3>();
  }
};

/// push_cube: get behind the cube relative to the goal (walking around it on a circle
/// that clears the cube), then push along the cube-goal line while correcting the
/// lateral offset; re-approach when the effector drifts off the line.
class PushCubeExpert final : public Policy {
 public:
  void reset() override { pushing_ = false; }

  Eigen::VectorXd act(const Environment& env) override {
    using namespace push_cube;
    const Eigen::VectorXd s = env.state();
    const Eigen::VectorXd goal = env.goal();
    const Eigen::Vector2d e(s[0], s[1]), c(s[2], s[3]), g(goal[2], goal[3]);
    const Eigen::Vector2d v = g - c;
    const double dist = v.norm();
    if (dist < 0.005) {
      pushing_ = false;
      return Eigen::Vector2d::Zero();
    }
    const Eigen::Vector2d d = v / dist, n = perp(d);
    const double contact = kCubeHalf + kEeRadius;                        // face contact distance
    const double clear = kCubeHalf * std::sqrt(2.0) + kEeRadius + 0.015;  // clears the corners
    const Eigen::Vector2d rel = e - c;
    const double along = rel.dot(d), lateral = rel.dot(n);
    if (pushing_) pushing_ = along < -0.8 * contact && std::abs(lateral) < 0.03;
    else pushing_ = along < -0.9 * contact && std::abs(lateral) < 0.012;
    if (pushing_) {
      // Hold the effector on the line behind the cube and advance by the remaining distance.
      const Eigen::Vector2d target = c - d * contact + d * std::min(dist, kStep * 1.2);
      return target - e;
    }
    if (along < -0.9 * contact) {
      // Behind the cube but off the line: go to the pre-push point.
      return (c - d * (contact + 0.02)) - e;
    }
    // In front of or beside the cube: walk around it towards the back.
    const double theta = std::atan2(lateral, along);  // 0: in front, +-pi: behind
    const double side = theta >= 0 ? 1.0 : -1.0;
    const double next = theta + side * std::min(50.0 * M_PI / 180.0, M_PI - std::abs(theta));
    const double radius = std::max(clear, std::min(rel.norm(), 1.3 * clear));
    const Eigen::Vector2d waypoint = c + radius * (std::cos(next) * d + std::sin(next) * n);
    return waypoint - e;
  }

 private:
  bool pushing_ = false;
};

/// wall: through the door (approach point in front of it, then out the other side), then
/// straight to the goal.
class WallExpert final : public Policy {
 public:
  Eigen::VectorXd act(const Environment& env) override {
    using namespace wall;
    const Eigen::VectorXd s = env.state();
    const Eigen::VectorXd goal = env.goal();
    const Eigen::Vector2d p(s[0], s[1]), g(goal[0], goal[1]);
    const double door_y = 0.5 * (kDoorLow + kDoorHigh);
    const double goal_side = g.x() >= 0 ? 1.0 : -1.0;
    const double clear_x = kDividerHalf + kRadius + 0.01;
    const bool in_doorway = std::abs(p.x()) < clear_x && p.y() > kDoorLow && p.y() < kDoorHigh;
    Eigen::Vector2d target = g;
    if (in_doorway) {
      target = Eigen::Vector2d(goal_side * (clear_x + 0.05), door_y);
    } else if ((p.x() >= 0 ? 1.0 : -1.0) != goal_side) {
      const double half_gap = 0.5 * (kDoorHigh - kDoorLow) - kRadius;  // lateral slack in the door
      if (std::abs(p.y() - door_y) > 0.6 * half_gap)
        target = Eigen::Vector2d(-goal_side * (clear_x + 0.04), door_y);  // in front of the door
      else
        target = Eigen::Vector2d(goal_side * (clear_x + 0.05), door_y);  // through it
    }
    return target - p;
  }
};

/// point_maze: breadth-first search over open cells, then cell centre to cell centre;
/// in the goal's cell (or the one before it) straight to the goal.
class MazeExpert final : public Policy {
 public:
  Eigen::VectorXd act(const Environment& env) override {
    using namespace maze;
    const Eigen::VectorXd s = env.state();
    const Eigen::VectorXd goal = env.goal();
    const Eigen::Vector2d p(s[0], s[1]), g(goal[0], goal[1]);
    const auto here = cell_of(p), there = cell_of(g);
    const auto path = bfs(here, there);
    Eigen::Vector2d target = g;
    if (path.size() > 2) {
      // Follow the line from this cell's centre to the next one; when off that line
      // (e.g. just after a turn) first get back onto it, so corners are never cut.
      const auto c0 = cell_center(path[0][0], path[0][1]);
      const auto c1 = cell_center(path[1][0], path[1][1]);
      const Eigen::Vector2d centre0(c0[0], c0[1]), centre1(c1[0], c1[1]);
      const Eigen::Vector2d dir = (centre1 - centre0).normalized();
      const Eigen::Vector2d off = p - centre0;
      if (std::abs(off.dot(perp(dir))) > 0.03)
        target = centre0 + dir * std::clamp(off.dot(dir), 0.0, kCell);
      else
        target = centre1;
    }
    return target - p;
  }

 private:
  using Cell = std::array<int, 2>;

  static Cell cell_of(const Eigen::Vector2d& p) {
    using namespace maze;
    Cell best{1, 1};
    double best_d = 1e9;
    for (int r = 0; r < 5; ++r)
      for (int c = 0; c < 5; ++c) {
        if (kLayout[r][c]) continue;
        const auto cc = cell_center(r, c);
        const double dd = std::hypot(p.x() - cc[0], p.y() - cc[1]);
        if (dd < best_d) best_d = dd, best = {r, c};
      }
    return best;
  }

  static std::vector<Cell> bfs(Cell from, Cell to) {
    using namespace maze;
    std::array<std::array<Cell, 5>, 5> parent{};
    std::array<std::array<bool, 5>, 5> seen{};
    std::deque<Cell> queue{from};
    seen[from[0]][from[1]] = true;
    while (!queue.empty()) {
      const Cell cur = queue.front();
      queue.pop_front();
      if (cur == to) break;
      static constexpr int kMoves[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
      for (const auto& mv : kMoves) {
        const int r = cur[0] + mv[0], c = cur[1] + mv[1];
        if (r < 0 || r > 4 || c < 0 || c > 4 || kLayout[r][c] || seen[r][c]) continue;
        seen[r][c] = true;
        parent[r][c] = cur;
        queue.push_back({r, c});
      }
    }
    std::vector<Cell> path{to};
    while (path.back() != from) path.push_back(parent[path.back()[0]][path.back()[1]]);
    std::reverse(path.begin(), path.end());
    return path;
  }
};

}  // namespace

std::unique_ptr<Policy> make_expert(const Environment& env) {
  const std::string name = env.name();
  if (name == "reach") return std::make_unique<ReachExpert>();
  if (name == "push_cube") return std::make_unique<PushCubeExpert>();
  if (name == "wall") return std::make_unique<WallExpert>();
  if (name == "point_maze") return std::make_unique<MazeExpert>();
  throw std::invalid_argument("no expert policy for environment '" + name + "'");
}

}  // namespace stamo::sim::tasks
