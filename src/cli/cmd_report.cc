// `stamo report`: reports of `stamo eval` and `stamo compare` (any schema they ever wrote):
// `merge` joins the parts of one run split into episode ranges, `combine` joins the methods of runs
// over the same episodes, `table` prints the results table of the 50-episode comparison, `runs`
// a table of any reports, `docs` regenerates (or checks) the generated tables of Markdown files.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "stamo/common/atomic_file.h"
#include "stamo/eval/report.h"
#include "stamo/eval/report_docs.h"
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

  auto sdir = std::make_shared<std::string>("results/compare50");
  auto* st = c->add_subcommand("successes",
                               "Success only, with DINO-WM's protocol per mode, from DIR/<env>.json (for reports whose "
                               "call times are not speed measurements)");
  st->add_option("dir", *sdir, "Directory of merged or combined compare reports (default results/compare50)");
  st->callback([sdir] { std::cout << success_table(*sdir); });

  auto rat = std::make_shared<std::vector<std::string>>();
  auto* ra = c->add_subcommand("ratios", "Plan-call p50 of StaMo and DINO-WM and their ratio, per report and mode, from "
                                         "runs chosen as speed measurements");
  ra->add_option("reports", *rat, "Report JSON files, each optionally FILE:open or FILE:mpc for one mode")->required();
  ra->callback([rat] {
    std::vector<std::pair<std::filesystem::path, std::string>> runs;
    for (const auto& a : *rat) runs.push_back(report_and_mode(a));
    std::cout << ratio_table(runs);
  });

  auto runs = std::make_shared<std::vector<std::string>>();
  auto* r = c->add_subcommand("runs", "A table of any reports: one row per method (success, steps, plans, call p50, "
                                      "final distance, settings, date)");
  r->add_option("reports", *runs, "Report JSON files")->required()->check(CLI::ExistingFile);
  r->callback([runs] {
    std::vector<std::filesystem::path> files(runs->begin(), runs->end());
    std::cout << runs_table(files);
  });

  struct DocsArgs {
    std::vector<std::string> files;
    bool check = false;
  };
  auto d = std::make_shared<DocsArgs>();
  auto* dc = c->add_subcommand(
      "docs", "Regenerate every table of Markdown files marked '<!-- generated: stamo report GEN ARGS -->' (GEN: "
              "table, successes, ratios, runs, bench, fields, pairs, probe; paths relative to the current directory, the repository root)");
  dc->add_option("files", d->files, "Markdown files (e.g. README.md docs/results.md)")->required()->check(CLI::ExistingFile);
  dc->add_flag("--check", d->check, "Change nothing; exit 1 naming every table that differs from its reports");
  dc->callback([d] {
    std::vector<std::string> stale;
    for (const auto& f : d->files) {
      const std::string text = read_file_capped(f, 8u << 20, "Markdown file");
      const GeneratedTables g = regenerate_tables(text, f, std::filesystem::current_path());
      for (const auto& s : g.stale) stale.push_back(s);
      if (!d->check && g.text != text) write_text_atomic(f, g.text, true);
      std::cout << "report docs: " << f << ": " << g.blocks << " generated table(s), " << g.stale.size()
                << (d->check ? " differ from their reports\n" : " regenerated\n");
    }
    if (d->check && !stale.empty()) {
      for (const auto& s : stale) std::cerr << "stale: " << s << "\n";
      throw CommandFailed("report docs --check: " + std::to_string(stale.size()) +
                          " table(s) differ from their reports (run without --check to regenerate)");
    }
  });
}

}  // namespace stamo::cli
