#include "vikd/runner/report.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

// The build passes these for this file only (CMakeLists.txt), so that a new commit recompiles
// one file.
#ifndef VIKD_VERSION
#define VIKD_VERSION "unknown"
#endif
#ifndef VIKD_GIT_COMMIT
#define VIKD_GIT_COMMIT ""
#endif

namespace vikd {
namespace {

using Json = evaluation::Json;

// A number with `precision` significant digits; "–" when missing, null or not finite.
std::string Num(double v, int precision = 4) {
  if (!std::isfinite(v)) return "–";
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

// The value at `path` ("a/b") of a metrics object, or null.
const Json* Find(const Json& j, const std::string& path) {
  const Json* node = &j;
  size_t start = 0;
  while (true) {
    const size_t slash = path.find('/', start);
    const std::string key = path.substr(start, slash - start);
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
    if (slash == std::string::npos) return node;
    start = slash + 1;
  }
}

std::string Metric(const Json& metrics, const std::string& path, int precision = 4) {
  const Json* v = Find(metrics, path);
  return v != nullptr && v->is_number() ? Num(v->get<double>(), precision) : "–";
}

// Table cells must not contain a bare '|'.
std::string Cell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

// A relative link; a target with spaces or parentheses goes in <> (CommonMark).
std::string Link(const std::string& text, const std::string& target) {
  const bool plain = target.find_first_of(" ()<>") == std::string::npos;
  return "[" + text + "](" + (plain ? target : "<" + target + ">") + ")";
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

int CountFailedRuns(const BatchSummary& s) {
  int failed = 0;
  for (const auto& [seq, row] : s.cells) {
    for (const auto& [preset, cell] : row) failed += cell.ok ? 0 : 1;
  }
  return failed;
}

// What was run: command, inputs, build, date and the overall result.
void WriteHeader(const BatchSummary& s, const BatchOptions& o, const ReportInfo& info,
                 std::ostream& md) {
  md << "# vikd run report\n\n";
  if (!o.command_line.empty()) md << "```sh\n" << o.command_line << "\n```\n\n";
  std::vector<std::string> seqs;
  for (size_t i = 0; i < s.sequences.size(); ++i) {
    seqs.push_back(s.sequences[i] + " (`" + s.sequence_dirs[i] + "`)");
  }
  for (const auto& [dir, error] : s.unreadable) seqs.push_back("`" + dir + "` (unreadable)");
  md << "- date: " << info.date << "\n";
  md << "- vikd: " << info.version;
  if (!info.git_commit.empty()) md << " (commit " << info.git_commit << ")";
  md << "\n- presets: " << Join(s.presets) << "\n";
  md << "- sequences: " << Join(seqs) << "\n";
  md << "- model: "
     << (info.model_path.empty() ? "none (no learned-displacement preset)"
                                 : "`" + info.model_path + "`")
     << "\n";
  md << "- config file: "
     << (o.config_path.empty() ? "none (preset defaults)" : "`" + o.config_path + "`") << "\n";
  md << "- initialization: " << (o.init.empty() ? "preset default" : o.init) << "\n";
  md << "- RPE distance: " << Num(o.rpe_delta_m) << " m; plots: " << (o.plots ? "on" : "off")
     << "; jobs: " << o.jobs << "\n";
  const int runs = static_cast<int>(s.sequences.size() * s.presets.size());
  const int failed = CountFailedRuns(s);
  md << "- result: ";
  if (failed == 0 && s.unreadable.empty()) {
    md << "all " << runs << " runs ok\n\n";
  } else {
    md << failed << " of " << runs << " runs failed, " << s.unreadable.size()
       << " sequence(s) unreadable (see Failures)\n\n";
  }
}

// Unreadable sequences, failed runs and failed evaluations, with their error text.
void WriteFailures(const BatchSummary& s, std::ostream& md) {
  std::vector<std::string> items;
  for (const auto& [dir, error] : s.unreadable) {
    items.push_back("sequence `" + dir + "` could not be read: " + error);
  }
  for (const auto& seq : s.sequences) {
    for (const auto& preset : s.presets) {
      const BatchCell& c = s.cells.at(seq).at(preset);
      if (!c.ok) items.push_back(seq + " / " + preset + ": " + c.error);
      const Json* e = Find(c.metrics, "evaluation_error");
      if (e != nullptr && e->is_string()) {
        items.push_back(seq + " / " + preset + ": evaluation failed: " + e->get<std::string>());
      }
    }
  }
  if (items.empty()) return;
  md << "## Failures\n\n";
  for (const auto& item : items) md << "- " << item << "\n";
  md << "\n";
}

// The integer counters of a metrics group ("plugins", "updaters"): the learned displacement's
// factors added, gated, updates, ... ("" when the group has none).
std::string Counters(const Json& metrics, const std::string& group) {
  const Json* g = Find(metrics, group);
  if (g == nullptr || !g->is_object()) return "";
  std::vector<std::string> items;
  for (const auto& [name, value] : g->items()) {
    if (value.is_number_integer()) items.push_back("`" + name + "` " + value.dump());
  }
  return Join(items);
}

// The lines below a sequence's table for one run: its plugin / updater counters and its first
// events.
void AddNotes(const std::string& preset, const Json& metrics, std::vector<std::string>* notes) {
  for (const char* group : {"plugins", "updaters"}) {
    const std::string counters = Counters(metrics, group);
    if (!counters.empty()) notes->push_back(preset + " " + group + ": " + counters);
  }
  const Json* events = Find(metrics, "events");
  if (events == nullptr || !events->is_array() || events->empty()) return;
  // A diverging run can log hundreds; the first few say what happened.
  constexpr size_t kShown = 5;
  std::vector<std::string> texts;
  for (size_t i = 0; i < std::min(kShown, events->size()); ++i) {
    const Json& e = (*events)[i];
    texts.push_back(e.is_string() ? e.get<std::string>() : e.dump());
  }
  std::string more;
  if (events->size() > kShown) more = " (" + std::to_string(events->size()) + " in all)";
  notes->push_back(preset + " events: " + Join(texts) + more);
}

// The key-metrics table of one sequence, then counters and events per preset.
void WriteSequenceMetrics(const BatchSummary& s, const std::string& seq, std::ostream& md) {
  const auto& row = s.cells.at(seq);
  bool nees = false;
  for (const auto& [preset, c] : row) nees = nees || Find(c.metrics, "consistency") != nullptr;
  md << "| preset | APE rmse [m] | RPE rmse [m] | RTF | update median [ms] | update p99 [ms] |";
  if (nees) md << " NEES position (3) | NEES yaw (1) |";
  md << " metrics |\n|---|---|---|---|---|---|" << (nees ? "---|---|" : "") << "---|\n";
  std::vector<std::string> notes;
  for (const auto& preset : s.presets) {
    const BatchCell& c = row.at(preset);
    md << "| " << Cell(preset) << " | ";
    if (!c.ok) {
      md << "failed (see Failures) | – | – | – | – |" << (nees ? " – | – |" : "") << " – |\n";
      continue;
    }
    // "n/a" as in summary.md: no ground truth, or no RPE pair over the sequence's path.
    auto error = [&](double rmse) {
      return c.has_metrics && std::isfinite(rmse) ? Num(rmse) : "n/a";
    };
    md << error(c.ape.rmse) << " | " << error(c.rpe.rmse) << " | " << Num(c.realtime_factor, 3)
       << " | " << Metric(c.metrics, "update_ms/median", 3) << " | "
       << Metric(c.metrics, "update_ms/p99", 3) << " |";
    if (nees) {
      md << " " << Metric(c.metrics, "consistency/nees_position_mean", 3) << " | "
         << Metric(c.metrics, "consistency/nees_yaw_mean", 3) << " |";
    }
    md << " " << Link("metrics.json", seq + "/" + preset + "/metrics.json") << " |\n";
    AddNotes(preset, c.metrics, &notes);
  }
  md << "\n";
  for (const auto& note : notes) md << "- " << note << "\n";
  if (!notes.empty()) md << "\n";
}

}  // namespace

ReportInfo CurrentReportInfo() {
  ReportInfo info;
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[64];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M:%S UTC", &utc);
  info.date = text;
  info.version = VIKD_VERSION;
  info.git_commit = VIKD_GIT_COMMIT;
  return info;
}

std::string RenderReport(const BatchSummary& summary, const BatchOptions& options,
                         const ReportInfo& info) {
  std::ostringstream md;
  WriteHeader(summary, options, info, md);
  md << "## Summary\n\n" << summary.markdown << "\n";
  WriteFailures(summary, md);
  for (const auto& seq : summary.sequences) {
    md << "## " << seq << "\n\n";
    const auto plots = summary.plots.find(seq);
    if (plots != summary.plots.end()) {
      for (const auto& file : plots->second) {
        md << "!" << Link(file, seq + "/" + file) << "\n";
      }
      if (!plots->second.empty()) md << "\n";
    }
    WriteSequenceMetrics(summary, seq, md);
  }
  return md.str();
}

}  // namespace vikd
