#pragma once

#include <array>
#include <memory>
#include <vector>

#include "stamo/sim/environment.h"

/// Geometry and constants of the built-in tasks, shared by the environments and
/// their scripted experts. Units: metres; actions are per control step (10 Hz).
namespace stamo::sim::tasks {

namespace reach {
inline constexpr double kStep = 0.008;       ///< max |delta| per axis and step
inline constexpr double kRadius = 0.035;    ///< effector sphere radius
inline constexpr double kThreshold = 0.02;  ///< success distance
inline constexpr int kMaxSteps = 80;
}  // namespace reach

namespace push_cube {
inline constexpr double kStep = 0.01;
inline constexpr double kEeRadius = 0.03;
inline constexpr double kCubeHalf = 0.035;
inline constexpr double kThreshold = 0.025;  ///< cube centre (x, y) within 2.5 cm of the goal
inline constexpr double kWorkspace = 0.25;   ///< effector |x|, |y| bound
inline constexpr int kMaxSteps = 120;
}  // namespace push_cube

namespace wall {
inline constexpr double kStep = 0.025;
inline constexpr double kRadius = 0.055;
inline constexpr double kHalfArena = 0.5;       ///< arena interior is [-0.5, 0.5]^2 (width 1 m)
inline constexpr double kDividerHalf = 0.025;   ///< divider occupies |x| < 0.025
inline constexpr double kDoorLow = 0.12;        ///< door: y in [0.12, 0.38]
inline constexpr double kDoorHigh = 0.38;
inline constexpr double kThreshold = 0.07;      ///< 7% of the arena width
inline constexpr int kMaxSteps = 100;
}  // namespace wall

namespace maze {
inline constexpr double kStep = 0.015;
inline constexpr double kRadius = 0.05;
inline constexpr double kCell = 0.2;
inline constexpr double kThreshold = 0.1;  ///< half a cell
inline constexpr int kMaxSteps = 100;
/// D4RL maze2d-umaze layout, rows top (y > 0) to bottom; 1 = wall.
inline constexpr std::array<std::array<int, 5>, 5> kLayout{{{1, 1, 1, 1, 1},
                                                            {1, 0, 0, 0, 1},
                                                            {1, 1, 1, 0, 1},
                                                            {1, 0, 0, 0, 1},
                                                            {1, 1, 1, 1, 1}}};
/// Centre (x, y) of cell (row, col).
inline std::array<double, 2> cell_center(int row, int col) { return {kCell * (col - 2), kCell * (2 - row)}; }
}  // namespace maze

std::unique_ptr<Environment> make_reach(const EnvOptions& options);
std::unique_ptr<Environment> make_push_cube(const EnvOptions& options);
std::unique_ptr<Environment> make_wall(const EnvOptions& options);
std::unique_ptr<Environment> make_point_maze(const EnvOptions& options);

/// The scripted expert of `env` (noise-free); throws for an unknown environment.
std::unique_ptr<Policy> make_expert(const Environment& env);

}  // namespace stamo::sim::tasks
