#include "stamo/eval/report_table.h"

#include <cstdio>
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

using eval_text::ms;

}  // namespace

std::string compare_table(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw std::invalid_argument(dir.string() + " is not a directory");
  static constexpr const char* kEnvs[] = {"reach", "point_maze", "wall", "push_cube"};
  static constexpr const char* kMethods[] = {"stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc"};
  std::ostringstream out;
  out << "| env (episodes) | StaMo open | StaMo MPC | DINO-WM open | DINO-WM MPC | goal: StaMo MPC >= DINO-WM MPC "
         "| plan call p50: StaMo open / MPC, DINO-WM open / MPC | ratio open / MPC (goal >= 1000x) | report |\n"
         "|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string env : kEnvs) {
    const fs::path f = env_report(dir, env);
    if (f.empty()) {
      out << "| " << env << " | not run | | | | | | | |\n";
      continue;
    }
    const Report r = read_report(f.string());
    MethodAggregate a[4];
    for (int i = 0; i < 4; ++i) {
      const MethodReport* m = r.method(kMethods[i]);
      if (!m) throw std::invalid_argument(f.string() + ": no method " + kMethods[i]);
      a[i] = aggregate(*m);
    }
    auto s = [&](int i) { return std::to_string(a[i].successes) + "/" + std::to_string(a[i].episodes); };
    const int stamo = a[1].successes, dwm = a[3].successes;
    std::string goal = std::string(stamo >= dwm ? "met" : "missed") + " (" + std::to_string(stamo) + " vs " +
                       std::to_string(dwm) + ")";
    if (env == "push_cube")
      goal += std::string("; double: ") + ((dwm == 0 && stamo > 0) || (dwm > 0 && stamo >= 2 * dwm) ? "met" : "not shown");
    const int episodes = r.header.value("episodes", a[0].episodes);
    char ratios[64];
    std::snprintf(ratios, sizeof ratios, "%.0fx / %.0fx", speed_ratio(r, "open"), speed_ratio(r, "mpc"));
    out << "| " << env << " (" << episodes << ") | " << s(0) << " | **" << s(1) << "** | " << s(2) << " | " << s(3)
        << " | " << goal << " | " << ms(a[0].call_ms_p50) << " / " << ms(a[1].call_ms_p50) << " / "
        << ms(a[2].call_ms_p50) << " / " << ms(a[3].call_ms_p50) << " | " << ratios << " | `"
        << f.filename().string() << "` |\n";
  }
  return out.str();
}

}  // namespace stamo
