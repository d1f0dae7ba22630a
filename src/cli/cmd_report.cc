// `stamo report`: reports of `stamo eval` and `stamo compare` (any schema they ever wrote):
// `merge` joins the parts of one run split into episode ranges, `combine` joins the methods of runs
// over the same episodes, `table` prints the results table
// of the 50-episode comparison.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "stamo/eval/report.h"
#include "stamo/eval/report_table.h"

namespace stamo::cli {

namespace {

struct MergeArgs {
  std::vector<std::string> parts;
  std::string out, md;
  bool force = false;
};

void merge(const MergeArgs& a, const GlobalOptions& g, bool combine) {
  std::vector<Report> reports;
  for (const auto& p : a.parts) reports.push_back(read_report(p));
  Report m = combine ? combine_reports(reports, a.parts) : merge_reports(reports, a.parts);
  m.header["command"] = g.command_line;
  m.header["date"] = utc_now_iso();
  const nlohmann::json j = report_to_json(m);
  write_text_atomic(a.out, j.dump(2) + "\n", a.force);
  if (!a.md.empty()) write_text_atomic(a.md, j["markdown"].get<std::string>(), a.force);
  if (g.json)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << j["markdown"].get<std::string>();
}

}  // namespace

void add_report_command(CLI::App& app, GlobalOptions& g) {
  auto* c = app.add_subcommand("report", "Merge eval/compare reports and print their tables");
  c->require_subcommand(1);
  auto a = std::make_shared<MergeArgs>();
  auto* m = c->add_subcommand(
      "merge", "Join reports of one run split into episode ranges (same env, model, seed, settings; no episode twice)");
  m->add_option("parts", a->parts, "Report JSON files (stamo compare --json-out, stamo eval --out, merged ones)")
      ->required()
      ->check(CLI::ExistingFile);
  m->add_option("--out", a->out, "Merged report (JSON)")->required();
  m->add_option("--md", a->md, "Also write its Markdown table here");
  add_force_flag(m, a->force);
  m->callback([a, &g] {
    check_outputs({a->out, a->md}, a->force);
    merge(*a, g, false);
  });
  auto b = std::make_shared<MergeArgs>();
  auto* cb = c->add_subcommand("combine",
                               "Join reports of the same episodes method by method (a later report's method replaces "
                               "an earlier one's: a re-run after its settings changed)");
  cb->add_option("reports", b->parts, "Report JSON files, earliest first")->required()->check(CLI::ExistingFile);
  cb->add_option("--out", b->out, "Combined report (JSON)")->required();
  cb->add_option("--md", b->md, "Also write its Markdown table here");
  add_force_flag(cb, b->force);
  cb->callback([b, &g] {
    check_outputs({b->out, b->md}, b->force);
    merge(*b, g, true);
  });
  auto dir = std::make_shared<std::string>("results/compare50");
  auto* t = c->add_subcommand("table",
                              "The 50-episode comparison table (README, docs/results.md) from DIR/<env>.json or the "
                              "largest DIR/<env>.first<N>.json");
  t->add_option("dir", *dir, "Directory of merged compare reports (default results/compare50)");
  t->callback([dir] { std::cout << compare_table(*dir); });
}

}  // namespace stamo::cli
