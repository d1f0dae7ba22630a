#pragma once

#include <filesystem>
#include <string>

namespace stamo {

/// The results table of the 50-episode comparison (README, docs/results.md) from
/// the reports in `dir`: for each of reach, point_maze, wall, push_cube the report
/// DIR/<env>.json (every episode merged) or else the largest DIR/<env>.first<N>.json
/// (the episodes done so far), one Markdown row: the four methods' successes,
/// whether StaMo MPC's success is at least DINO-WM MPC's (push_cube: and at least
/// double), the plan-call p50 of each method, the DINO-WM / StaMo call ratios and
/// the report's file name. Reads every schema read_report reads; throws
/// std::invalid_argument naming the directory or the report that cannot be read.
std::string compare_table(const std::filesystem::path& dir);

}  // namespace stamo
