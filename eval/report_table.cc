#include "stamo/eval/report_table.h"

#include <cctype>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "stamo/eval/report.h"
#include "number_text.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

/// DIR/<env>.json, else the DIR/<env>.first<N>.json with the largest N, else "".
fs::path env_report(const fs::path& dir, const std::string& env) {
  if (fs::exists(dir / (env + ".json"))) return dir / (env + ".json");
  const std::regex first(env + R"(\.first(\d+)\.json)");
  long best = -1;
  fs::path out;
  for (const auto& f : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = f.path().filename().string();
    if (std::regex_match(name, m, first) && m[1].length() < 10 && std::stol(m[1].str()) > best) {
      best = std::stol(m[1].str());
      out = f.path();
    }
  }
  return out;
}

using eval_text::fmt;
using eval_text::ms;

/// "met"/"missed" for StaMo MPC successes `stamo` against DINO-WM MPC's `dwm`, plus push_cube's doubling rule.
std::string goal_text(const std::string& env, int stamo, int dwm) {
  std::string goal = std::string(stamo >= dwm ? "met" : "missed") + " (" + std::to_string(stamo) + " vs " +
                     std::to_string(dwm) + ")";
  if (env == "push_cube")
    goal += std::string("; double: ") + ((dwm == 0 && stamo > 0) || (dwm > 0 && stamo >= 2 * dwm) ? "met" : "not shown");
  return goal;
}

std::string scalar(const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

/// One row per environment of the four-method comparison in `dir`: `header` (the Markdown header and
/// its separator line), then for each env its successes, the goal, `row(report, methods, aggregates)`
/// (the four methods in kMethods' order) and the report's file name, or "not run".
template <class Row>
std::string env_table(const fs::path& dir, const char* header, Row row) {
  if (!fs::is_directory(dir)) throw std::invalid_argument(dir.string() + " is not a directory");
  static constexpr const char* kEnvs[] = {"reach", "point_maze", "wall", "push_cube"};
  static constexpr const char* kMethods[] = {"stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc"};
  std::ostringstream out;
  out << header;
  for (const std::string env : kEnvs) {
    const fs::path f = env_report(dir, env);
    if (f.empty()) {
      out << "| " << env << " | not run | | | | | | | |\n";
      continue;
    }
    const Report r = read_report(f.string());
    const MethodReport* m[4];
    MethodAggregate a[4];
    for (int i = 0; i < 4; ++i) {
      m[i] = r.method(kMethods[i]);
      if (!m[i]) throw std::invalid_argument(f.string() + ": no method " + kMethods[i]);
      a[i] = aggregate(*m[i]);
    }
    const auto s = [&](int i) { return std::to_string(a[i].successes) + "/" + std::to_string(a[i].episodes); };
    out << "| " << env << " (" << r.header.value("episodes", a[0].episodes) << ") | " << s(0) << " | **" << s(1)
        << "** | " << s(2) << " | " << s(3) << " | " << goal_text(env, a[1].successes, a[3].successes) << " | "
        << row(r, m, a) << " | `" << f.filename().string() << "` |\n";
  }
  return out.str();
}

}  // namespace

std::string report_date_text(const Report& r) {
  return r.header.contains("date") && r.header["date"].is_string() ? r.header["date"].get<std::string>().substr(0, 10)
                                                                    : "(not recorded)";
}

std::string dinowm_protocol_text(const nlohmann::json& s) {
  if (!s.is_object()) return "-";
  std::vector<std::string> parts;
  if (s.contains("method") || s.contains("samples")) {
    std::string cem = s.contains("method") ? scalar(s["method"]) : std::string("cem");
    for (auto& c : cem) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    if (s.contains("samples")) cem += " " + scalar(s["samples"]) + (s.contains("topk") ? "/" + scalar(s["topk"]) : "");
    if (s.contains("iterations")) cem += " x " + scalar(s["iterations"]) + " it";
    parts.push_back(cem);
  } else if (s.contains("iterations")) {
    parts.push_back(scalar(s["iterations"]) + " it");
  }
  if (s.contains("horizon")) parts.push_back("H " + scalar(s["horizon"]));
  if (s.contains("objective")) parts.push_back(scalar(s["objective"]));
  if (parts.empty()) return "-";
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : ", ") + p;
  return out;
}

std::string success_table(const fs::path& dir) {
  return env_table(dir,
                   "| env (episodes) | StaMo open | StaMo MPC | DINO-WM open | DINO-WM MPC | goal: StaMo MPC >= DINO-WM "
                   "MPC | DINO-WM open loop | DINO-WM MPC | report |\n|---|---|---|---|---|---|---|---|---|\n",
                   [](const Report&, const MethodReport* const* m, const MethodAggregate*) {
                     return dinowm_protocol_text(m[2]->settings) + " | " + dinowm_protocol_text(m[3]->settings);
                   });
}

std::pair<fs::path, std::string> report_and_mode(const std::string& arg) {
  for (const char* mode : {"open", "mpc"}) {
    const std::string suffix = std::string(":") + mode;
    if (arg.size() > suffix.size() && arg.compare(arg.size() - suffix.size(), suffix.size(), suffix) == 0)
      return {arg.substr(0, arg.size() - suffix.size()), mode};
  }
  return {arg, ""};
}

std::string ratio_table(const std::vector<std::pair<fs::path, std::string>>& reports, const fs::path& root) {
  std::ostringstream out;
  out << "| report | env | mode | episodes | StaMo call p50 (calls) | DINO-WM call p50 (calls) | ratio (goal >= 1000x) "
         "| DINO-WM protocol | date |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [f, only] : reports) {
    const Report r = read_report((root / f).string());
    const std::string date = report_date_text(r);
    int rows = 0;
    for (const char* mode : {"open", "mpc"}) {
      if (!only.empty() && only != mode) continue;
      const MethodReport* fast = r.method(std::string("stamo-") + mode);
      const MethodReport* slow = r.method(std::string("dinowm-") + mode);
      if (!fast || !slow) continue;
      const MethodAggregate af = aggregate(*fast), as = aggregate(*slow);
      size_t nf = 0, ns = 0;
      for (const auto& e : fast->episodes) nf += e.call_ms.size();
      for (const auto& e : slow->episodes) ns += e.call_ms.size();
      const double ratio = speed_ratio(r, mode);
      out << "| `" << f.string() << "` | " << r.header.value("env", std::string("-")) << " | " << mode << " | "
          << af.episodes << " | " << ms(af.call_ms_p50) << " (" << nf << ") | " << ms(as.call_ms_p50) << " (" << ns
          << ") | " << fmt("%.0fx", ratio) << " (" << (ratio >= 1000 ? "met" : "missed")
          << (ratio_from_one_run(r, mode) ? "" : "; separate runs") << ") | "
          << dinowm_protocol_text(slow->settings) << " | " << date << " |\n";
      ++rows;
    }
    if (rows == 0)
      throw std::invalid_argument(f.string() + ": holds no stamo-" + (only.empty() ? "<mode>" : only) + " and dinowm-" +
                                  (only.empty() ? "<mode>" : only) + " pair");
  }
  return out.str();
}

std::string compare_table(const fs::path& dir) {
  return env_table(dir,
                   "| env (episodes) | StaMo open | StaMo MPC | DINO-WM open | DINO-WM MPC | goal: StaMo MPC >= DINO-WM "
                   "MPC | plan call p50: StaMo open / MPC, DINO-WM open / MPC | ratio open / MPC (goal >= 1000x) | "
                   "report |\n|---|---|---|---|---|---|---|---|---|\n",
                   [](const Report& r, const MethodReport* const*, const MethodAggregate* a) {
                     const auto ratio = [&](const char* mode) {
                       return fmt("%.0fx", speed_ratio(r, mode)) + (ratio_from_one_run(r, mode) ? "" : " (separate runs)");
                     };
                     return ms(a[0].call_ms_p50) + " / " + ms(a[1].call_ms_p50) + " / " + ms(a[2].call_ms_p50) + " / " +
                            ms(a[3].call_ms_p50) + " | " + ratio("open") + " / " + ratio("mpc");
                   });
}

}  // namespace stamo
