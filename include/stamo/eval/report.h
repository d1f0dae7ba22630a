#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace stamo {

struct RunResult;

/// Version tag of the report schema written by `stamo eval`, `stamo compare` and
/// `stamo report merge` (the "schema" key).
inline constexpr const char* kReportSchema = "stamo-report/1";

/// One episode of one method.
struct EpisodeRecord {
  int episode = 0;          ///< index i: the environment seed is header seed x 1000003 + i
  uint64_t seed = 0;        ///< the environment seed of the episode
  bool success = false;
  int steps = 0;            ///< environment steps taken
  int plans = 0;            ///< planning calls
  int failed_plans = 0;     ///< calls that did not return kOk
  int ompl_plans = 0;       ///< plans whose path was a detour
  double final_distance = 0;
  double plan_ms = 0;       ///< planning time of the episode (sum of call_ms)
  std::vector<double> call_ms;  ///< each planning call (empty in old eval reports)
  std::string message;      ///< why the episode ended if not by success
  /// Expert steps from the start to the episode's goal, when the run measured them (0: not
  /// recorded; JSON key "goal_steps", written only when recorded).
  int goal_steps = 0;
  /// DINO-WM: the horizon (chunks) its plans had in this episode (0: not recorded, as every
  /// StaMo record and reports before it; JSON key "horizon", written only when recorded).
  int horizon = 0;
};

/// The record of episode `episode` (environment seed `seed`) run as `r` says.
EpisodeRecord episode_record(const RunResult& r, int episode, uint64_t seed);

/// One method of a report: its name ("stamo-mpc", "dinowm-open", ...), the
/// settings it ran with (planner options, including the CEM budget), its episodes.
struct MethodReport {
  std::string name;
  nlohmann::json settings = nlohmann::json::object();
  std::vector<EpisodeRecord> episodes;  ///< in episode order
};

/// Figures over a method's episodes (every one recomputed from the records).
struct MethodAggregate {
  int episodes = 0, successes = 0, plans = 0, failed_plans = 0, ompl_plans = 0;
  double success_rate = 0;
  double call_ms_p50 = 0, call_ms_p95 = 0;        ///< over every planning call
  double episode_ms_p50 = 0, episode_ms_p95 = 0;  ///< planning time per episode
  double steps_mean = 0, final_distance_mean = 0;
  double call_ms_mean = 0;                        ///< plan_ms summed over episodes / plans
};

/// Linear-interpolation percentile (q in [0, 1]) of `v`; 0 for an empty `v`.
double percentile(std::vector<double> v, double q);

/// The figures of `m` (episodes without call_ms count plans from EpisodeRecord::plans).
MethodAggregate aggregate(const MethodReport& m);

/// An evaluation or comparison report: the header (what ran: command, kind
/// "eval"/"compare"/"merge", env, model, seed, first_episode, episodes, goals,
/// step_budget, replan_every_chunks, date, machine, and whatever else the
/// writer records), the methods in order, and extra top-level records
/// (e.g. "predictor").
struct Report {
  nlohmann::json header = nlohmann::json::object();
  std::vector<MethodReport> methods;
  nlohmann::json extra = nlohmann::json::object();

  /// The method named `name`, or nullptr.
  const MethodReport* method(const std::string& name) const;
};

/// The JSON of `r` in schema kReportSchema: "schema", "header" (with "methods":
/// [{name, settings}] in order), "per_episode" {method: [records]},
/// "aggregates" {method: figures, speed_ratio_open_p50, speed_ratio_mpc_p50},
/// the extra records, and "markdown" (report_markdown).
nlohmann::json report_to_json(const Report& r);

/// Reads a report from JSON: schema kReportSchema, or the older schemas of
/// `stamo compare` (and scripts/merge-compare.py) and `stamo eval`, whose
/// fields are mapped to the same header, settings and records. `source` names
/// the input in errors. Throws std::invalid_argument (one line naming `source`)
/// when it is not a report.
Report report_from_json(const nlohmann::json& j, const std::string& source);

/// Reads and parses a report file (at most 64 MiB); throws std::invalid_argument
/// naming the file when it cannot be read, is not JSON or is not a report.
Report read_report(const std::string& path);

/// Joins reports of one run split into episode ranges: the same env, model,
/// seed, goals, step budget, replan interval, methods and method settings, and
/// no episode twice (else std::invalid_argument naming both sources and the
/// value). The header is the first report's, with kind "merge", episodes the
/// total count, episode_indices and merged_from (`sources`).
Report merge_reports(const std::vector<Report>& reports, const std::vector<std::string>& sources);

/// Joins reports of the same episodes measured by different runs, method by method: the same env,
/// model, seed, goals, step budget and replan interval, and every method over the same episode
/// indices (else std::invalid_argument naming the source and the value). A method of a later report
/// replaces the method of the same name of an earlier one (a re-run after its settings changed; the
/// others are kept as measured). The header is the first report's, with kind "combine" and
/// "combined_from" {method: source}.
Report combine_reports(const std::vector<Report>& reports, const std::vector<std::string>& sources);

/// DINO-WM plan call p50 / StaMo plan call p50 for "open" or "mpc" (0 when
/// either method is missing or StaMo's p50 is 0).
double speed_ratio(const Report& r, const std::string& mode);

/// Whether stamo-<mode> and dinowm-<mode> of `r` were timed in one run: false only for a report
/// combined from several runs (header "combined_from") whose two methods came from different ones,
/// where the ratio of their call times mixes the loads of two runs.
bool ratio_from_one_run(const Report& r, const std::string& mode);


/// The machine a report was measured on: {"cpu": model name from /proc/cpuinfo
/// (or "unknown"), "cores": hardware threads, "os": uname system and release}.
nlohmann::json machine_record();

/// The current UTC time as "YYYY-MM-DDTHH:MM:SSZ".
std::string utc_now_iso();

/// The header fields every run records: kind, command, episode_seeds (the rule
/// "seed x 1000003 + episode"), date (utc_now_iso) and machine (machine_record).
/// Callers add env, model, seed, first_episode, episodes, goals, step_budget and
/// replan_every_chunks.
nlohmann::json report_header(const std::string& kind, const std::string& command);

/// The Markdown table of a report: a title naming env, episodes, seed, goals and
/// budget, one row per method (success, call and episode p50/p95, steps, plans
/// per episode, final distance), the speed ratios, and each method's settings.
std::string report_markdown(const Report& r);

}  // namespace stamo
