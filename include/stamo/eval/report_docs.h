#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace stamo {

/// One row per method of each report in `reports` (in the order given): the report's file, the
/// method, its success count, mean environment steps, plans per episode, plan-call p50, mean final
/// distance, the settings that tell runs apart (path planner, refinement, search, head, CEM budget)
/// and the report's date. Reads every schema read_report reads; throws std::invalid_argument naming
/// a report that cannot be read. The files are read relative to `root` and shown as given.
std::string runs_table(const std::vector<std::filesystem::path>& reports, const std::filesystem::path& root = {});

/// A Markdown file's generated tables: every line `<!-- generated: stamo report GEN ARGS... -->`
/// followed by a table (the lines that start with '|') whose content is the output of `stamo report
/// GEN ARGS...`: `table [DIR]` (compare_table, default results/compare50) or `runs REPORT...`
/// (runs_table; an argument with '*' in its file name stands for the matching files of its folder,
/// sorted). Paths are relative to `root` and may not be absolute or contain "..".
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
