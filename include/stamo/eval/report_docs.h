#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace stamo {

/// One row per method of each report in `reports` (in the order given): the report's file, the
/// method, its success count, mean environment steps, plans per episode, plan-call p50, mean final
/// distance, the settings that tell runs apart (path planner, refinement, search, head, CEM budget)
/// and the report's date. Reads every schema read_report reads; throws std::invalid_argument naming
/// a report that cannot be read. The files are read relative to `root` and shown as given.
std::string runs_table(const std::vector<std::filesystem::path>& reports, const std::filesystem::path& root = {});

/// The benchmark lines (Google Benchmark's console output, `log`) whose name contains `name_part`
/// (all if empty): name, time, CPU time, iterations and counters as printed. Throws
/// std::invalid_argument when no line matches.
std::string bench_table(const std::string& log, const std::string& name_part = "");

/// One row per JSON file (read relative to `root`, at most 64 MiB each), one column per dotted key
/// ("parts.head_linear.valid_mse"): numbers to 4 significant digits, strings as they are, "-" where
/// a file lacks the key. Throws std::invalid_argument naming a file that is not JSON.
std::string fields_table(const std::vector<std::filesystem::path>& files, const std::vector<std::string>& keys,
                         const std::filesystem::path& root = {});

/// The linear-probing table of `stamo --json probe` outputs (read relative to `root`): one row per
/// file and (features, head) row of its entries, in the entries' order, one column per horizon (the
/// held-out MSE per action element x the file's display_scale, to 3 decimals) and the units. Throws
/// std::invalid_argument naming a file that is not a probe output or whose horizons differ from the
/// first file's.
std::string probe_table(const std::vector<std::filesystem::path>& files, const std::filesystem::path& root = {});

/// The two-sided exact sign test of paired successes: the chance of a split at least as uneven as
/// `a_only` against `b_only` discordant pairs if either planner were as likely to be the one that
/// succeeds (1 when there are none).
double sign_test_p(int a_only, int b_only);

/// For each pair (sides[2i], sides[2i+1]) of (report file, method), the same episodes paired: both
/// succeed, only A, only B, neither, and sign_test_p. Throws std::invalid_argument naming the files
/// when a method is missing or the two do not hold the same env, seed and episodes.
std::string pairs_table(const std::vector<std::pair<std::string, std::string>>& sides,
                        const std::filesystem::path& root = {});

/// A Markdown file's generated tables: every line `<!-- generated: stamo report GEN ARGS... -->`
/// followed by a table (the lines that start with '|') whose content is the output of `stamo report
/// GEN ARGS...`: `table [DIR]` (compare_table, default results/compare50), `successes [DIR]`
/// (success_table), `ratios REPORT[:MODE]...` (ratio_table), `runs REPORT...`
/// (runs_table), `bench LOG [NAME_PART]` (bench_table), `fields FILE... : KEY...` (fields_table) or
/// `pairs REPORT:METHOD REPORT:METHOD...` (pairs_table) or `probe FILE...` (probe_table).
/// An argument with '*' in its file name stands for the matching files of its folder, sorted. Paths are relative to `root` and may not be absolute or contain "..".
struct GeneratedTables {
  std::string text;                ///< the file with every generated table regenerated
  std::vector<std::string> stale;  ///< the directives whose table differed (empty: up to date)
  int blocks = 0;                  ///< directives found
};

/// Regenerates the tables of `markdown` (the contents of `source`, named in errors) as above.
/// Throws std::invalid_argument naming `source`, the line and the reason for an unknown generator,
/// a bad path, a directive without a table after it, or a report that cannot be read.
GeneratedTables regenerate_tables(const std::string& markdown, const std::string& source,
                                  const std::filesystem::path& root);

}  // namespace stamo
