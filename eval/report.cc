#include "stamo/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <sys/utsname.h>
#include <ctime>

#include "stamo/eval/runner.h"
#include "number_text.h"

namespace stamo {
namespace {

using nlohmann::json;

/// The compared methods in report order (others follow in the order they come).
constexpr const char* kMethodOrder[] = {"stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc"};
/// Largest report file read_report accepts.
constexpr std::uintmax_t kMaxReportBytes = 64ull << 20;
/// The header fields every part of a merged run must share.
constexpr const char* kMergeKeys[] = {"env", "model", "seed", "goals", "step_budget", "replan_every_chunks"};

/// Throws std::invalid_argument naming `source` and the key if `r` was not measured like `first`
/// (kMergeKeys of their headers differ): what merge and combine both require.
void check_same_run(const Report& r, const Report& first, const std::string& source) {
  for (const char* k : kMergeKeys) {
    const json mine = r.header.value(k, json()), theirs = first.header.value(k, json());
    if (mine != theirs)
      throw std::invalid_argument(source + ": " + k + " is " + mine.dump() + ", the first report has " + theirs.dump());
  }
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

json record_json(const EpisodeRecord& e) {
  json j = {{"episode", e.episode},         {"seed", e.seed},
            {"success", e.success},         {"steps", e.steps},
            {"plans", e.plans},             {"failed_plans", e.failed_plans},
            {"ompl_plans", e.ompl_plans},   {"final_distance", e.final_distance},
            {"plan_ms", e.plan_ms},         {"call_ms", e.call_ms},
            {"message", e.message}};
  if (e.goal_steps > 0) j["goal_steps"] = e.goal_steps;
  if (e.horizon > 0) j["horizon"] = e.horizon;
  return j;
}

/// A record of any schema: missing fields keep their defaults; plans defaults to the calls listed.
EpisodeRecord record_from(const json& e, int index, const json& header) {
  if (!e.is_object()) throw std::invalid_argument("an episode record is not an object");
  EpisodeRecord r;
  r.episode = e.value("episode", index);
  const uint64_t base = header.value("seed", uint64_t{0});
  r.seed = e.value("seed", base * 1000003ull + static_cast<uint64_t>(r.episode));
  r.success = e.value("success", false);
  r.steps = e.value("steps", 0);
  if (e.contains("call_ms")) r.call_ms = e.at("call_ms").get<std::vector<double>>();
  r.plans = e.value("plans", static_cast<int>(r.call_ms.size()));
  r.message = e.value("message", std::string());
  // Old eval records name a failed plan only in the message (it ends the episode).
  r.failed_plans = e.value("failed_plans", r.message.rfind("plan failed", 0) == 0 ? 1 : 0);
  r.ompl_plans = e.value("ompl_plans", 0);
  r.final_distance = e.value("final_distance", 0.0);
  double sum = 0;
  for (double c : r.call_ms) sum += c;
  r.plan_ms = e.value("plan_ms", sum);
  r.goal_steps = e.value("goal_steps", 0);
  r.horizon = e.value("horizon", 0);
  return r;
}

void order_methods(std::vector<MethodReport>& ms) {
  auto rank = [](const std::string& n) {
    for (size_t i = 0; i < std::size(kMethodOrder); ++i)
      if (n == kMethodOrder[i]) return static_cast<int>(i);
    return static_cast<int>(std::size(kMethodOrder));
  };
  std::stable_sort(ms.begin(), ms.end(),
                   [&](const MethodReport& a, const MethodReport& b) { return rank(a.name) < rank(b.name); });
}

Report from_current(const json& j) {
  Report r;
  r.header = j.at("header");
  if (!r.header.is_object()) throw std::invalid_argument("\"header\" is not an object");
  const json& per = j.at("per_episode");
  for (const auto& m : r.header.at("methods")) {
    MethodReport mr;
    mr.name = m.at("name").get<std::string>();
    mr.settings = m.value("settings", json::object());
    int i = 0;
    for (const auto& e : per.at(mr.name)) mr.episodes.push_back(record_from(e, i++, r.header));
    r.methods.push_back(std::move(mr));
  }
  r.header.erase("methods");
  for (const auto& [k, v] : j.items())
    if (k != "schema" && k != "header" && k != "per_episode" && k != "aggregates" && k != "markdown") r.extra[k] = v;
  return r;
}

/// `stamo compare --json-out` and the former scripts/merge-compare.py, before the common schema.
Report from_old_compare(const json& j) {
  Report r;
  for (const char* k : {"env", "model", "seed", "first_episode", "episodes", "goals", "step_budget",
                        "replan_every_chunks", "episode_indices", "merged_from"})
    if (j.contains(k)) r.header[k] = j[k];
  r.header["kind"] = j.contains("merged_from") ? "merge" : "compare";
  if (!r.header.contains("first_episode")) r.header["first_episode"] = 0;
  // Reports written before a key existed ran with the default of their day (as the former merge-compare.py read them).
  const json stamo = {{"path_planner", j.value("stamo_path", std::string("rrtconnect"))},
                      {"refiner", j.value("stamo_refiner", std::string("slsqp"))}};
  const json dwm = j.value("dinowm_options", json::object());
  for (const auto& [name, s] : j.at("methods").items()) {
    if (!s.is_object()) throw std::invalid_argument("method " + name + " is not an object");
    MethodReport mr;
    mr.name = name;
    mr.settings = name.rfind("dinowm", 0) == 0 ? dwm : stamo;
    mr.settings["mode"] = name.find("open") != std::string::npos ? "open" : "mpc";
    if (!s.contains("per_episode"))
      throw std::invalid_argument("method " + name + " has no per-episode records (written before they existed)");
    int i = 0;
    for (const auto& e : s.at("per_episode")) mr.episodes.push_back(record_from(e, i++, r.header));
    r.methods.push_back(std::move(mr));
  }
  order_methods(r.methods);
  if (j.contains("predictor")) r.extra["predictor"] = j["predictor"];
  return r;
}

/// `stamo eval --out/--json` before the common schema: one method, "stamo-<mode>".
Report from_old_eval(const json& j) {
  Report r;
  for (const char* k : {"env", "model", "seed", "episodes", "goals"})
    if (j.contains(k)) r.header[k] = j[k];
  r.header["kind"] = "eval";
  r.header["first_episode"] = 0;
  if (j.contains("replan_every")) r.header["replan_every_chunks"] = j["replan_every"];
  MethodReport mr;
  const std::string mode = j.value("mode", std::string("mpc"));
  mr.name = "stamo-" + mode;
  mr.settings = {{"mode", mode}};
  for (const char* k : {"path_planner", "head", "refine", "search"})
    if (j.contains(k)) mr.settings[k] = j[k];
  int i = 0;
  for (const auto& e : j.at("per_episode")) mr.episodes.push_back(record_from(e, i++, r.header));
  r.methods.push_back(std::move(mr));
  return r;
}

using eval_text::fmt;

std::string scalar_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

}  // namespace

EpisodeRecord episode_record(const RunResult& r, int episode, uint64_t seed) {
  EpisodeRecord e;
  e.episode = episode;
  e.seed = seed;
  e.success = r.success;
  e.steps = r.steps;
  e.plans = r.plans;
  e.failed_plans = r.failed_plans;
  e.ompl_plans = r.ompl_plans;
  e.final_distance = r.final_distance;
  e.plan_ms = r.plan_ms;
  e.call_ms = r.call_ms;
  e.message = r.message;
  return e;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

MethodAggregate aggregate(const MethodReport& m) {
  MethodAggregate a;
  std::vector<double> calls, per_episode, steps, dist;
  double plan_ms = 0;
  for (const auto& e : m.episodes) {
    ++a.episodes;
    a.successes += e.success;
    a.plans += e.plans;
    a.failed_plans += e.failed_plans;
    a.ompl_plans += e.ompl_plans;
    calls.insert(calls.end(), e.call_ms.begin(), e.call_ms.end());
    per_episode.push_back(e.plan_ms);
    steps.push_back(e.steps);
    dist.push_back(e.final_distance);
    plan_ms += e.plan_ms;
  }
  a.success_rate = a.episodes ? static_cast<double>(a.successes) / a.episodes : 0;
  a.call_ms_p50 = percentile(calls, 0.5);
  a.call_ms_p95 = percentile(calls, 0.95);
  a.episode_ms_p50 = percentile(per_episode, 0.5);
  a.episode_ms_p95 = percentile(per_episode, 0.95);
  a.steps_mean = mean(steps);
  a.final_distance_mean = mean(dist);
  a.call_ms_mean = a.plans ? plan_ms / a.plans : 0;
  return a;
}

const MethodReport* Report::method(const std::string& name) const {
  for (const auto& m : methods)
    if (m.name == name) return &m;
  return nullptr;
}

double speed_ratio(const Report& r, const std::string& mode) {
  const MethodReport* slow = r.method("dinowm-" + mode);
  const MethodReport* fast = r.method("stamo-" + mode);
  if (!slow || !fast) return 0;
  const double f = aggregate(*fast).call_ms_p50;
  return f > 0 ? aggregate(*slow).call_ms_p50 / f : 0;
}

bool ratio_from_one_run(const Report& r, const std::string& mode) {
  const auto it = r.header.find("combined_from");
  if (it == r.header.end() || !it->is_object()) return true;
  const auto a = it->find("stamo-" + mode), b = it->find("dinowm-" + mode);
  return a == it->end() || b == it->end() || *a == *b;
}

json report_to_json(const Report& r) {
  json j;
  j["schema"] = kReportSchema;
  j["header"] = r.header;
  j["header"]["methods"] = json::array();
  j["per_episode"] = json::object();
  j["aggregates"] = json::object();
  for (const auto& m : r.methods) {
    j["header"]["methods"].push_back({{"name", m.name}, {"settings", m.settings}});
    json eps = json::array();
    for (const auto& e : m.episodes) eps.push_back(record_json(e));
    j["per_episode"][m.name] = std::move(eps);
    const MethodAggregate a = aggregate(m);
    j["aggregates"][m.name] = {{"episodes", a.episodes},
                               {"successes", a.successes},
                               {"success_rate", a.success_rate},
                               {"plans", a.plans},
                               {"failed_plans", a.failed_plans},
                               {"ompl_plans", a.ompl_plans},
                               {"plan_call_ms_p50", a.call_ms_p50},
                               {"plan_call_ms_p95", a.call_ms_p95},
                               {"mean_plan_ms", a.call_ms_mean},
                               {"episode_plan_ms_p50", a.episode_ms_p50},
                               {"episode_plan_ms_p95", a.episode_ms_p95},
                               {"env_steps_mean", a.steps_mean},
                               {"final_distance_mean", a.final_distance_mean}};
  }
  j["aggregates"]["speed_ratio_open_p50"] = speed_ratio(r, "open");
  j["aggregates"]["speed_ratio_mpc_p50"] = speed_ratio(r, "mpc");
  for (const auto& [k, v] : r.extra.items()) j[k] = v;
  j["markdown"] = report_markdown(r);
  return j;
}

Report report_from_json(const json& j, const std::string& source) {
  try {
    if (!j.is_object()) throw std::invalid_argument("not a JSON object");
    Report r;
    if (j.contains("schema")) {
      if (j["schema"] != kReportSchema)
        throw std::invalid_argument("schema " + j["schema"].dump() + " is not " + kReportSchema);
      r = from_current(j);
    } else if (j.contains("methods") && j["methods"].is_object() && !j["methods"].empty()) {
      r = from_old_compare(j);
    } else if (j.contains("per_episode") && j["per_episode"].is_array() && j.contains("mode")) {
      r = from_old_eval(j);
    } else {
      throw std::invalid_argument("not a stamo compare report (nor an eval report): no \"schema\", \"methods\" or \"per_episode\"");
    }
    if (r.methods.empty()) throw std::invalid_argument("no methods");
    return r;
  } catch (const json::exception& e) {
    throw std::invalid_argument(source + ": not a stamo report: " + e.what());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(source + ": " + e.what());
  }
}

Report read_report(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw std::invalid_argument("cannot read report " + path + ": " + ec.message());
  if (size > kMaxReportBytes)
    throw std::invalid_argument("report " + path + " has " + std::to_string(size) + " bytes, more than the " +
                                std::to_string(kMaxReportBytes) + " a report may have");
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read report " + path);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) throw std::invalid_argument(path + " is not JSON");
  return report_from_json(j, path);
}

Report merge_reports(const std::vector<Report>& reports, const std::vector<std::string>& sources) {
  if (reports.empty()) throw std::invalid_argument("merge: no reports");
  if (sources.size() != reports.size()) throw std::invalid_argument("merge: one source name per report");
  const Report& first = reports.front();
  std::map<int, std::string> seen;
  for (size_t i = 0; i < reports.size(); ++i) {
    const Report& r = reports[i];
    check_same_run(r, first, sources[i]);
    std::set<std::string> a, b;
    for (const auto& m : r.methods) a.insert(m.name);
    for (const auto& m : first.methods) b.insert(m.name);
    if (a != b) {
      auto list = [](const std::set<std::string>& s) {
        std::string t;
        for (const auto& x : s) t += (t.empty() ? "" : ",") + x;
        return t;
      };
      throw std::invalid_argument(sources[i] + ": methods " + list(a) + " differ from " + list(b));
    }
    std::set<int> mine;
    for (const auto& m : r.methods) {
      const MethodReport* f = first.method(m.name);
      if (m.settings != f->settings)
        throw std::invalid_argument(sources[i] + ": " + m.name + " settings " + m.settings.dump() +
                                    ", the first report has " + f->settings.dump());
      for (const auto& e : m.episodes) mine.insert(e.episode);
    }
    for (int e : mine) {
      if (seen.count(e))
        throw std::invalid_argument("episode " + std::to_string(e) + " is in both " + seen[e] + " and " + sources[i]);
      seen[e] = sources[i];
    }
  }
  Report out;
  out.header = first.header;
  out.header["kind"] = "merge";
  out.header["episodes"] = seen.size();
  out.header["first_episode"] = seen.empty() ? 0 : seen.begin()->first;
  json idx = json::array();
  for (const auto& [e, _] : seen) idx.push_back(e);
  out.header["episode_indices"] = idx;
  out.header["merged_from"] = sources;
  out.extra = first.extra;
  for (const auto& fm : first.methods) {
    MethodReport m;
    m.name = fm.name;
    m.settings = fm.settings;
    for (const auto& r : reports) {
      const MethodReport* p = r.method(fm.name);
      m.episodes.insert(m.episodes.end(), p->episodes.begin(), p->episodes.end());
    }
    std::stable_sort(m.episodes.begin(), m.episodes.end(),
                     [](const EpisodeRecord& a, const EpisodeRecord& b) { return a.episode < b.episode; });
    out.methods.push_back(std::move(m));
  }
  return out;
}

Report combine_reports(const std::vector<Report>& reports, const std::vector<std::string>& sources) {
  if (reports.empty()) throw std::invalid_argument("combine: no reports");
  if (sources.size() != reports.size()) throw std::invalid_argument("combine: one source name per report");
  const Report& first = reports.front();
  auto indices = [](const MethodReport& m) {
    std::set<int> e;
    for (const auto& r : m.episodes) e.insert(r.episode);
    return e;
  };
  std::set<int> episodes;
  bool have = false;
  Report out;
  out.header = first.header;
  out.extra = first.extra;
  json from = json::object();
  for (size_t i = 0; i < reports.size(); ++i) {
    const Report& r = reports[i];
    check_same_run(r, first, sources[i]);
    for (const auto& m : r.methods) {
      const std::set<int> e = indices(m);
      if (!have) {
        episodes = e;
        have = true;
      } else if (e != episodes) {
        throw std::invalid_argument(sources[i] + ": " + m.name + " covers " + std::to_string(e.size()) +
                                    " episodes, not the same ones as the others (" + std::to_string(episodes.size()) + ")");
      }
      auto same = std::find_if(out.methods.begin(), out.methods.end(), [&](const MethodReport& x) { return x.name == m.name; });
      if (same != out.methods.end()) *same = m;
      else out.methods.push_back(m);
      from[m.name] = sources[i];
    }
  }
  out.header["kind"] = "combine";
  out.header["combined_from"] = from;
  return out;
}

json machine_record() {
  std::string cpu = "unknown";
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      cpu = line.substr(line.find(':') + 1);
      cpu.erase(0, cpu.find_first_not_of(' '));
      break;
    }
  struct utsname u {};
  std::string os = "unknown";
  if (uname(&u) == 0) os = std::string(u.sysname) + " " + u.release;
  return {{"cpu", cpu}, {"cores", std::thread::hardware_concurrency()}, {"os", os}};
}

std::string utc_now_iso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

json report_header(const std::string& kind, const std::string& command) {
  return {{"kind", kind},
          {"command", command},
          {"episode_seeds", "seed * 1000003 + episode"},
          {"date", utc_now_iso()},
          {"machine", machine_record()}};
}

std::string report_markdown(const Report& r) {
  const json& h = r.header;
  std::ostringstream md;
  const int episodes = r.methods.empty() ? 0 : static_cast<int>(r.methods.front().episodes.size());
  md << "### stamo " << (h.value("kind", std::string("compare")) == "eval" ? "eval" : "compare") << " --env "
     << h.value("env", std::string("?")) << " (" << episodes << " episodes";
  if (h.contains("merged_from")) md << " merged from " << h["merged_from"].size() << " runs";
  else if (h.value("first_episode", 0) > 0) md << " from episode " << h.value("first_episode", 0);
  md << ", seed " << scalar_text(h.value("seed", json(0))) << ", goals " << h.value("goals", std::string("dset"));
  if (h.contains("step_budget")) md << ", budget " << scalar_text(h["step_budget"]) << " steps";
  md << ")\n\n";
  md << "| method | success | plan call p50 / p95 (ms) | planning per episode p50 / p95 (ms) | env steps (mean) | "
        "plans / episode | final goal distance (mean) |\n|---|---|---|---|---|---|---|\n";
  for (const auto& m : r.methods) {
    const MethodAggregate a = aggregate(m);
    char line[512];
    std::snprintf(line, sizeof line, "| %s | %d/%d (%.0f%%) | %.3g / %.3g | %.3g / %.3g | %.1f | %.1f | %.4f |\n",
                  m.name.c_str(), a.successes, a.episodes, 100 * a.success_rate, a.call_ms_p50, a.call_ms_p95,
                  a.episode_ms_p50, a.episode_ms_p95, a.steps_mean,
                  static_cast<double>(a.plans) / std::max(1, a.episodes), a.final_distance_mean);
    md << line;
  }
  const double ro = speed_ratio(r, "open"), rm = speed_ratio(r, "mpc");
  if (ro > 0 || rm > 0) {
    auto x = [&](double v, const char* mode) {
      if (!(v > 0)) return std::string("n/a (not run)");
      return fmt("%.0fx", v) + (ratio_from_one_run(r, mode) ? "" : " (separate runs: not one measurement)");
    };
    md << "\nDINO-WM plan call / StaMo plan call (p50): open " << x(ro, "open") << ", MPC " << x(rm, "mpc") << "\n";
  }
  if (h.contains("dinowm") && h["dinowm"].is_object()) {
    // Where DINO-WM's main options came from (the bundle, a flag or the built-in default).
    md << "\nDINO-WM options (source):\n";
    for (const auto& [name, e] : h["dinowm"].items()) {
      if (!e.is_object()) continue;
      const json opts = e.value("options", json::object()), src = e.value("source", json::object());
      md << "- " << name << ":";
      for (const char* k : {"method", "samples", "topk", "iterations", "horizon", "objective"})
        if (opts.contains(k)) md << " " << k << " " << scalar_text(opts[k]) << " (" << scalar_text(src.value(k, json("?"))) << ");";
      if (e.contains("horizon_rule")) md << " auto horizon " << scalar_text(e["horizon_rule"]) << ";";
      if (const MethodReport* m = r.method(name)) {
        int lo = 0, hi = 0;
        double sum = 0;
        int n = 0;
        for (const auto& ep : m->episodes)
          if (ep.horizon > 0) {
            lo = n ? std::min(lo, ep.horizon) : ep.horizon;
            hi = std::max(hi, ep.horizon);
            sum += ep.horizon;
            ++n;
          }
        if (n > 0 && lo != hi) md << " horizon per episode " << lo << ".." << hi << " (mean " << fmt("%.1f", sum / n) << ");";
      }
      md << "\n";
    }
  }
  md << "\nSettings:\n";
  for (const auto& m : r.methods) {
    md << "- " << m.name << ":";
    for (const auto& [k, v] : m.settings.items()) md << " " << k << " " << scalar_text(v) << ";";
    md << "\n";
  }
  return md.str();
}

}  // namespace stamo
