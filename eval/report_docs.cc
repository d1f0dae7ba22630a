#include "stamo/eval/report_docs.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "stamo/common/atomic_file.h"
#include "stamo/eval/probe.h"
#include "stamo/eval/report.h"
#include "stamo/eval/report_table.h"
#include "number_text.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

constexpr const char* kOpen = "<!-- generated: stamo report ";
constexpr const char* kClose = "-->";
constexpr size_t kMaxArgs = 256;  ///< reports one directive may name

using eval_text::fmt;
using eval_text::ms;

/// The scalar settings of a method that tell runs apart, as "key=value" joined by ", " (sorted by key).
std::string settings_text(const nlohmann::json& s) {
  std::string out;
  for (const auto& [k, v] : s.items()) {
    if (k == "mode" || v.is_object() || v.is_array() || v.is_null()) continue;
    if (!out.empty()) out += ", ";
    out += k + "=" + (v.is_string() ? v.get<std::string>() : v.dump());
  }
  return out.empty() ? "defaults" : out;
}

/// The plan-call p50, or the mean call for reports written before each call's time was recorded
/// ("not recorded" if they have neither).
std::string call_text(const MethodReport& m, const MethodAggregate& a) {
  const bool calls = std::any_of(m.episodes.begin(), m.episodes.end(), [](const EpisodeRecord& e) { return !e.call_ms.empty(); });
  if (calls) return ms(a.call_ms_p50);
  return a.call_ms_mean > 0 ? "mean " + ms(a.call_ms_mean) : "not recorded";
}

std::vector<std::string> split_words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string t; in >> t;) w.push_back(t);
  return w;
}

/// `arg` checked (relative, no "..") and, when its file name has a '*', the sorted matches in its folder.
std::vector<fs::path> expand(const std::string& arg, const fs::path& root, const std::string& where) {
  const fs::path p(arg);
  if (p.is_absolute()) throw std::invalid_argument(where + ": path '" + arg + "' is absolute (give it relative to the repository)");
  for (const auto& part : p)
    if (part == "..") throw std::invalid_argument(where + ": path '" + arg + "' contains '..'");
  // The one component with a '*' (a file or a folder name) is matched against its folder's entries.
  std::vector<fs::path> parts(p.begin(), p.end());
  size_t star_at = parts.size();
  for (size_t k = 0; k < parts.size(); ++k) {
    const std::string n = parts[k].string();
    if (n.find('*') == std::string::npos) continue;
    if (star_at != parts.size() || n.find('*', n.find('*') + 1) != std::string::npos)
      throw std::invalid_argument(where + ": '" + arg + "' has more than one '*'");
    star_at = k;
  }
  if (star_at == parts.size()) return {p};
  fs::path head, tail;
  for (size_t k = 0; k < star_at; ++k) head /= parts[k];
  for (size_t k = star_at + 1; k < parts.size(); ++k) tail /= parts[k];
  const std::string name = parts[star_at].string();
  const size_t star = name.find('*');
  const std::string pre = name.substr(0, star), post = name.substr(star + 1);
  std::vector<fs::path> out;
  const fs::path dir = root / head;
  if (!fs::is_directory(dir)) throw std::invalid_argument(where + ": " + head.string() + " is not a directory");
  for (const auto& f : fs::directory_iterator(dir)) {
    const std::string n = f.path().filename().string();
    if (n.size() >= pre.size() + post.size() && n.compare(0, pre.size(), pre) == 0 &&
        n.compare(n.size() - post.size(), post.size(), post) == 0) {
      const fs::path match = tail.empty() ? head / n : head / n / tail;
      if (fs::exists(root / match)) out.push_back(match);
    }
  }
  if (out.empty()) throw std::invalid_argument(where + ": no file matches '" + arg + "'");
  std::sort(out.begin(), out.end());
  return out;
}

/// expand() of every argument in [first, last), in order.
std::vector<fs::path> expand_all(std::vector<std::string>::const_iterator first, std::vector<std::string>::const_iterator last,
                                 const fs::path& root, const std::string& where) {
  std::vector<fs::path> files;
  for (; first != last; ++first)
    for (auto& f : expand(*first, root, where)) files.push_back(std::move(f));
  return files;
}

/// The table a directive's words (after "stamo report ") stand for.
std::string generate(const std::vector<std::string>& words, const fs::path& root, const std::string& where) {
  if (words.empty()) throw std::invalid_argument(where + ": no generator named (table, successes, ratios, runs, bench, fields, pairs, probe)");
  if (words.size() > kMaxArgs + 1) throw std::invalid_argument(where + ": more than " + std::to_string(kMaxArgs) + " arguments");
  if (words[0] == "table") {
    if (words.size() > 2) throw std::invalid_argument(where + ": 'table' takes at most one directory");
    const std::string dir = words.size() == 2 ? words[1] : "results/compare50";
    return compare_table(root / expand(dir, root, where).front());
  }
  if (words[0] == "successes") {
    if (words.size() > 2) throw std::invalid_argument(where + ": 'successes' takes at most one directory");
    const std::string dir = words.size() == 2 ? words[1] : "results/compare50";
    return success_table(root / expand(dir, root, where).front());
  }
  if (words[0] == "ratios") {
    if (words.size() < 2) throw std::invalid_argument(where + ": 'ratios' needs at least one report");
    std::vector<std::pair<fs::path, std::string>> runs;
    for (size_t i = 1; i < words.size(); ++i) {
      const auto [file, mode] = report_and_mode(words[i]);
      for (auto& f : expand(file.string(), root, where)) runs.emplace_back(std::move(f), mode);
    }
    return ratio_table(runs, root);
  }
  if (words[0] == "runs") {
    if (words.size() < 2) throw std::invalid_argument(where + ": 'runs' needs at least one report");
    return runs_table(expand_all(words.begin() + 1, words.end(), root, where), root);
  }
  if (words[0] == "bench") {
    if (words.size() < 2 || words.size() > 3) throw std::invalid_argument(where + ": 'bench' takes LOG [NAME_PART]");
    const fs::path log = expand(words[1], root, where).front();
    return bench_table(read_file_capped(root / log, 16u << 20, "benchmark log"), words.size() == 3 ? words[2] : "");
  }
  if (words[0] == "fields") {
    const auto colon = std::find(words.begin(), words.end(), ":");
    if (colon == words.begin() + 1 || colon == words.end() || colon + 1 == words.end())
      throw std::invalid_argument(where + ": 'fields' takes FILE... : KEY... (dotted JSON keys)");
    return fields_table(expand_all(words.begin() + 1, colon, root, where), std::vector<std::string>(colon + 1, words.end()), root);
  }
  if (words[0] == "pairs") {
    if (words.size() < 3 || words.size() % 2 == 0)
      throw std::invalid_argument(where + ": 'pairs' takes pairs of REPORT:METHOD REPORT:METHOD");
    std::vector<std::pair<std::string, std::string>> sides;
    for (size_t i = 1; i < words.size(); ++i) {
      const size_t colon = words[i].rfind(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == words[i].size())
        throw std::invalid_argument(where + ": '" + words[i] + "' is not REPORT:METHOD");
      const std::string file = expand(words[i].substr(0, colon), root, where).front().string();
      sides.emplace_back(file, words[i].substr(colon + 1));
    }
    return pairs_table(sides, root);
  }
  if (words[0] == "probe") {
    if (words.size() < 2) throw std::invalid_argument(where + ": 'probe' needs at least one probe output (JSON)");
    return probe_table(expand_all(words.begin() + 1, words.end(), root, where), root);
  }
  throw std::invalid_argument(where + ": unknown generator '" + words[0] + "' (table, successes, ratios, runs, bench, fields, pairs, probe)");
}

}  // namespace

std::string runs_table(const std::vector<fs::path>& reports, const fs::path& root) {
  std::ostringstream out;
  out << "| report | method | success | mean steps | plans / episode | plan call p50 | mean final distance | "
         "settings | date |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& f : reports) {
    const Report r = read_report((root / f).string());
    const std::string date = report_date_text(r);
    for (const auto& m : r.methods) {
      const MethodAggregate a = aggregate(m);
      out << "| `" << f.string() << "` | " << m.name << " | " << a.successes << "/" << a.episodes << " | "
          << fmt("%.1f", a.steps_mean) << " | " << fmt("%.1f", a.episodes ? double(a.plans) / a.episodes : 0.0)
          << " | " << call_text(m, a) << " | " << fmt("%.3f", a.final_distance_mean) << " | "
          << settings_text(m.settings) << " | " << date << " |\n";
    }
  }
  return out.str();
}

std::string bench_table(const std::string& log, const std::string& name_part) {
  std::ostringstream out;
  out << "| benchmark | time | CPU | iterations | counters |\n|---|---|---|---|---|\n";
  std::istringstream in(log);
  int rows = 0;
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("BM_", 0) != 0 || (!name_part.empty() && l.find(name_part) == std::string::npos)) continue;
    std::istringstream w(l);
    std::string name, t, tu, c, cu, it;
    if (!(w >> name >> t >> tu >> c >> cu >> it)) continue;  // an error line of the benchmark
    std::string counters, kv;
    while (w >> kv) counters += (counters.empty() ? "" : " ") + kv;
    out << "| " << name << " | " << t << " " << tu << " | " << c << " " << cu << " | " << it << " | " << counters << " |\n";
    ++rows;
  }
  if (rows == 0) throw std::invalid_argument("no benchmark line" + (name_part.empty() ? "" : " with '" + name_part + "'"));
  return out.str();
}

std::string fields_table(const std::vector<fs::path>& files, const std::vector<std::string>& keys, const fs::path& root) {
  std::ostringstream out;
  out << "| file |";
  for (const auto& k : keys) out << " " << k << " |";
  out << "\n|---|";
  for (size_t i = 0; i < keys.size(); ++i) out << "---|";
  out << "\n";
  for (const auto& f : files) {
    const std::string text = read_file_capped(root / f, 64u << 20, "JSON file");
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded()) throw std::invalid_argument(f.string() + " is not JSON");
    out << "| `" << f.string() << "` |";
    for (const auto& k : keys) {
      const nlohmann::json* v = &j;
      for (size_t at = 0; v && at <= k.size();) {
        const size_t dot = std::min(k.find('.', at), k.size());
        const std::string part = k.substr(at, dot - at);
        v = v->is_object() && v->contains(part) ? &(*v)[part] : nullptr;
        at = dot + 1;
      }
      std::string cell = "-";
      if (v && v->is_number_float()) cell = fmt("%.4g", v->get<double>());
      else if (v && v->is_string()) cell = v->get<std::string>();
      else if (v && !v->is_null()) cell = v->dump();
      out << " " << cell << " |";
    }
    out << "\n";
  }
  return out.str();
}

std::string probe_table(const std::vector<fs::path>& files, const fs::path& root) {
  std::ostringstream out;
  std::vector<int> horizons;
  for (const auto& f : files) {
    const nlohmann::json j = nlohmann::json::parse(read_file_capped(root / f, 16u << 20, "probe output"), nullptr, false);
    if (j.is_discarded()) throw std::invalid_argument(f.string() + ": not a probe output (not JSON)");
    ProbeReport r;
    try {
      r = ProbeReport::from_json(j);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(f.string() + ": " + e.what());
    }
    if (horizons.empty()) {
      horizons = r.horizons;
      out << "| file | env | features | head |";
      for (int k : horizons) out << " k=" << k << " |";
      out << " units |\n|---|---|---|---|";
      for (size_t i = 0; i < horizons.size(); ++i) out << "---|";
      out << "---|\n";
    } else if (r.horizons != horizons) {
      throw std::invalid_argument(f.string() + ": its horizons differ from " + files.front().string() + "'s");
    }
    const double scale = r.display_scale();
    if (!j.contains("display_scale") || !j["display_scale"].is_number() || j["display_scale"].get<double>() != scale)
      throw std::invalid_argument(f.string() + ": not a probe output (needs a display_scale that matches its entries)");
    const std::string units = r.scaled_units(j.contains("action_units") && j["action_units"].is_string()
                                                 ? j["action_units"].get<std::string>()
                                                 : std::string("(action units)^2"));
    const std::string env = j.contains("env") && j["env"].is_string() ? j["env"].get<std::string>() : "-";
    for (const auto& [feat, head] : r.rows()) {
      out << "| `" << f.string() << "` | " << env << " | " << feat << " | " << head << " |";
      for (int k : horizons) {
        const double v = r.mse(feat, head, k);
        out << " " << (std::isfinite(v) ? fmt("%.3f", v * scale) : std::string("-")) << " |";
      }
      out << " " << units << " |\n";
    }
  }
  return out.str();
}

double sign_test_p(int a_only, int b_only) {
  const int n = a_only + b_only, k = std::min(a_only, b_only);
  if (n == 0) return 1.0;
  // Two-sided exact binomial test at p = 1/2: 2 * P(X <= k), in logs to stay finite for large n.
  double tail = 0;
  for (int i = 0; i <= k; ++i)
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) - n * std::log(2.0));
  return std::min(1.0, 2 * tail);
}

std::string pairs_table(const std::vector<std::pair<std::string, std::string>>& sides, const fs::path& root) {
  if (sides.empty() || sides.size() % 2 != 0) throw std::invalid_argument("pairs_table needs pairs of sides");
  std::ostringstream out;
  out << "| A | B | paired episodes | both succeed | A only | B only | neither | exact sign test p (two-sided) |\n"
         "|---|---|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < sides.size(); i += 2) {
    const Report ra = read_report((root / sides[i].first).string()), rb = read_report((root / sides[i + 1].first).string());
    const MethodReport* a = ra.method(sides[i].second);
    const MethodReport* b = rb.method(sides[i + 1].second);
    if (!a) throw std::invalid_argument(sides[i].first + " has no method " + sides[i].second);
    if (!b) throw std::invalid_argument(sides[i + 1].first + " has no method " + sides[i + 1].second);
    if (ra.header.value("seed", -1LL) != rb.header.value("seed", -1LL) || ra.header.value("env", "") != rb.header.value("env", ""))
      throw std::invalid_argument(sides[i].first + " and " + sides[i + 1].first + " differ in env or seed: not paired");
    std::map<int, bool> bs;
    for (const auto& e : b->episodes) bs[e.episode] = e.success;
    if (bs.size() != a->episodes.size())
      throw std::invalid_argument(sides[i].first + " and " + sides[i + 1].first + " hold different episodes");
    int both = 0, a_only = 0, b_only = 0, neither = 0;
    for (const auto& e : a->episodes) {
      const auto it = bs.find(e.episode);
      if (it == bs.end())
        throw std::invalid_argument(sides[i + 1].first + " has no episode " + std::to_string(e.episode));
      (e.success ? (it->second ? both : a_only) : (it->second ? b_only : neither))++;
    }
    const double p = sign_test_p(a_only, b_only);
    out << "| `" << sides[i].first << "` " << sides[i].second << " | `" << sides[i + 1].first << "` "
        << sides[i + 1].second << " | " << a->episodes.size() << " | " << both << " | " << a_only << " | " << b_only
        << " | " << neither << " | " << (p < 0.001 ? fmt("%.1e", p) : fmt("%.3f", p)) << " |\n";
  }
  return out.str();
}

GeneratedTables regenerate_tables(const std::string& markdown, const std::string& source, const fs::path& root) {
  GeneratedTables g;
  std::istringstream in(markdown);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const bool final_newline = !markdown.empty() && markdown.back() == '\n';
  std::ostringstream out;
  for (size_t i = 0; i < lines.size(); ++i) {
    out << lines[i] << "\n";
    const std::string& l = lines[i];
    if (l.rfind(kOpen, 0) != 0) continue;
    const std::string where = source + ":" + std::to_string(i + 1);
    const size_t close = l.find(kClose, std::char_traits<char>::length(kOpen));
    if (close == std::string::npos) throw std::invalid_argument(where + ": directive without '-->' on its line");
    const std::string spec = l.substr(std::char_traits<char>::length(kOpen), close - std::char_traits<char>::length(kOpen));
    ++g.blocks;
    size_t end = i + 1;
    while (end < lines.size() && lines[end].rfind("|", 0) == 0) ++end;
    if (end == i + 1) throw std::invalid_argument(where + ": no table after the directive");
    std::string old;
    for (size_t k = i + 1; k < end; ++k) old += lines[k] + "\n";
    std::string now;
    try {
      now = generate(split_words(spec), root, where);
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      throw std::invalid_argument(what.rfind(where, 0) == 0 ? what : where + ": " + what);
    } catch (const std::runtime_error& e) {  // a file that cannot be read
      throw std::invalid_argument(where + ": " + e.what());
    }
    if (now != old) g.stale.push_back(where + ": stamo report " + spec);
    out << now;
    i = end - 1;
  }
  g.text = out.str();
  if (!final_newline && !g.text.empty()) g.text.pop_back();
  return g;
}

}  // namespace stamo
