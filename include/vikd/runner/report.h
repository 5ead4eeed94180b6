// report.md: the page a person opens first after a vikd_run (docs/formats.md "Run outputs").
// What was run (command, presets, sequences, model, config, date, vikd build), the summary
// table, per sequence its plots and each preset's key metrics (APE, RPE, real-time factor,
// update time; the filter's NEES; the learned-displacement counters) with links to the
// metrics.json files, and every failure with its error text. RunBatch writes it.
#pragma once

#include <string>

#include "vikd/runner/batch.h"

namespace vikd {

/// What report.md says about the run beyond the summary and the options.
struct ReportInfo {
  std::string date;        // when the batch ran, e.g. "2024-05-01 12:00:00 UTC"
  std::string version;     // vikd's version
  std::string git_commit;  // the source commit the program was configured from ("": unknown)
  std::string model_path;  // the displacement model used ("": no preset used one)
};

/// The date now (UTC) and this build's version and commit; model_path is left empty.
ReportInfo CurrentReportInfo();

/// The text of report.md. Links (plots, metrics.json) are relative to OUT, where report.md is
/// written; images only for the files in summary.plots.
std::string RenderReport(const BatchSummary& summary, const BatchOptions& options,
                         const ReportInfo& info);

}  // namespace vikd
