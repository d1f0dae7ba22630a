#include "stamo/eval/report_docs.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "stamo/eval/report.h"
#include "stamo/eval/report_table.h"

namespace stamo {
namespace {

namespace fs = std::filesystem;

constexpr const char* kOpen = "<!-- generated: stamo report ";
constexpr const char* kClose = "-->";
constexpr size_t kMaxArgs = 256;  ///< reports one directive may name

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string ms(double v) { return v >= 1000 ? fmt("%.1f s", v / 1000) : fmt("%.1f ms", v); }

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
  const std::string name = p.filename().string();
  const size_t star = name.find('*');
  if (star == std::string::npos) return {p};
  if (name.find('*', star + 1) != std::string::npos) throw std::invalid_argument(where + ": '" + arg + "' has more than one '*'");
  const std::string pre = name.substr(0, star), post = name.substr(star + 1);
  std::vector<fs::path> out;
  const fs::path dir = root / p.parent_path();
  if (!fs::is_directory(dir)) throw std::invalid_argument(where + ": " + p.parent_path().string() + " is not a directory");
  for (const auto& f : fs::directory_iterator(dir)) {
    const std::string n = f.path().filename().string();
    if (n.size() >= pre.size() + post.size() && n.compare(0, pre.size(), pre) == 0 &&
        n.compare(n.size() - post.size(), post.size(), post) == 0)
      out.push_back(p.parent_path() / n);
  }
  if (out.empty()) throw std::invalid_argument(where + ": no file matches '" + arg + "'");
  std::sort(out.begin(), out.end());
  return out;
}

/// The table a directive's words (after "stamo report ") stand for.
std::string generate(const std::vector<std::string>& words, const fs::path& root, const std::string& where) {
  if (words.empty()) throw std::invalid_argument(where + ": no generator named (table, runs)");
  if (words.size() > kMaxArgs + 1) throw std::invalid_argument(where + ": more than " + std::to_string(kMaxArgs) + " arguments");
  if (words[0] == "table") {
    if (words.size() > 2) throw std::invalid_argument(where + ": 'table' takes at most one directory");
    const std::string dir = words.size() == 2 ? words[1] : "results/compare50";
    return compare_table(root / expand(dir, root, where).front());
  }
  if (words[0] == "runs") {
    if (words.size() < 2) throw std::invalid_argument(where + ": 'runs' needs at least one report");
    std::vector<fs::path> files;
    for (size_t i = 1; i < words.size(); ++i)
      for (auto& f : expand(words[i], root, where)) files.push_back(std::move(f));
    return runs_table(files, root);
  }
  throw std::invalid_argument(where + ": unknown generator '" + words[0] + "' (table, runs)");
}

}  // namespace

std::string runs_table(const std::vector<fs::path>& reports, const fs::path& root) {
  std::ostringstream out;
  out << "| report | method | success | mean steps | plans / episode | plan call p50 | mean final distance | "
         "settings | date |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& f : reports) {
    const Report r = read_report((root / f).string());
    const std::string date = r.header.contains("date") && r.header["date"].is_string()
                                 ? r.header["date"].get<std::string>().substr(0, 10)
                                 : "(not recorded)";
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
    const std::string now = generate(split_words(spec), root, where);
    if (now != old) g.stale.push_back(where + ": stamo report " + spec);
    out << now;
    i = end - 1;
  }
  g.text = out.str();
  if (!final_newline && !g.text.empty()) g.text.pop_back();
  return g;
}

}  // namespace stamo
