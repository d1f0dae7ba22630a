#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

namespace stamo {

/// The results table of the 50-episode comparison (README, docs/results.md) from
/// the reports in `dir`: for each of reach, point_maze, wall, push_cube the report
/// DIR/<env>.json (every episode merged) or else the largest DIR/<env>.first<N>.json
/// (the episodes done so far), one Markdown row: the four methods' successes,
/// whether StaMo MPC's success is at least DINO-WM MPC's (push_cube: and at least
/// double), the plan-call p50 of each method, the DINO-WM / StaMo call ratios (each marked
/// "separate runs" unless ratio_from_one_run) and
/// the report's file name. Reads every schema read_report reads; throws
/// std::invalid_argument naming the directory or the report that cannot be read.
std::string compare_table(const std::filesystem::path& dir);

struct Report;

/// The report's date (YYYY-MM-DD of its header's "date"), or "(not recorded)".
std::string report_date_text(const Report& r);

/// The DINO-WM protocol of a method's recorded settings, e.g. "CEM 300/30 x 10 it, H auto, last"
/// (samples/top-k, iterations, horizon, objective; the keys a report lacks are left out; "-" when
/// it records none of them).
std::string dinowm_protocol_text(const nlohmann::json& settings);

/// Success only, for reports whose call times are not all speed measurements: for each of reach,
/// point_maze, wall, push_cube the report DIR/<env>.json (or the largest DIR/<env>.first<N>.json), one
/// row: the four methods' successes, whether StaMo MPC's success is at least DINO-WM MPC's (push_cube:
/// and at least double), DINO-WM's protocol in open loop and in MPC (dinowm_protocol_text) and the
/// report's file name. Throws std::invalid_argument as compare_table does.
std::string success_table(const std::filesystem::path& dir);

/// Speed from runs chosen as speed measurements: for each (report, mode) of `reports` (mode "open",
/// "mpc", or "" for every mode the report holds) where the report holds both stamo-<mode> and
/// dinowm-<mode>, one row: env, mode, episodes, each method's plan-call p50 and number of calls, the
/// ratio DINO-WM / StaMo against the goal of 1000x (marked "separate runs" unless
/// ratio_from_one_run), DINO-WM's protocol and the date. Files are read relative to `root` and shown
/// as given; throws std::invalid_argument naming a report that cannot be read or holds no such pair.
std::string ratio_table(const std::vector<std::pair<std::filesystem::path, std::string>>& reports,
                        const std::filesystem::path& root = {});

/// "FILE" or "FILE:open" / "FILE:mpc" split into the file and the mode ("" for every mode).
std::pair<std::filesystem::path, std::string> report_and_mode(const std::string& arg);

}  // namespace stamo
