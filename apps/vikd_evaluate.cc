// vikd_evaluate: APE and RPE of an estimated trajectory against a reference (docs/evaluation.md).
//
//   vikd_evaluate --reference=groundtruth.csv --estimate=trajectory.tum [--align=se3]
//                 [--rpe_delta_m=5] [--json_out=metrics.json]
//
// Prints a table; writes JSON / per-pair RPE CSV / the aligned estimate on request. Exit code 0
// only on success; bad input prints "file:line: field: what" and exits 1. See
// docs/evaluation.md for the exact definitions.
#include <gflags/gflags.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/evaluation/trajectory.h"

DEFINE_string(reference, "", "Reference (ground-truth) trajectory file. Required.");
DEFINE_string(estimate, "", "Estimated trajectory file. Required.");
DEFINE_string(format, "",
              "tum|kitti|euroc: format of the estimate, and of the reference unless "
              "--reference_format is given. Empty: from each file's extension (.tum/.txt: tum, "
              ".csv: euroc, .kitti: kitti).");
DEFINE_string(reference_format, "",
              "tum|kitti|euroc: format of the reference (overrides --format).");
DEFINE_string(align, "se3", "Alignment of the estimate: se3|sim3|posyaw|origin|none.");
DEFINE_double(rpe_delta_m, 5.0, "RPE path-length step delta [m] (> 0).");
DEFINE_string(rpe_pairs_from, "reference",
              "reference|estimate: the trajectory whose path length selects the RPE pairs.");
DEFINE_bool(align_rpe, true,
            "Compute the RPE on the aligned estimate (as evo_rpe with the same alignment "
            "flags; only sim3 changes the RPE).");
DEFINE_double(max_diff_s, 0.01, "Largest time difference of associated poses [s].");
DEFINE_string(json_out, "", "Write the metrics as JSON to this file.");
DEFINE_string(rpe_out, "", "Write the per-pair RPE (#distance_m,t_s,error_m) to this CSV file.");
DEFINE_string(aligned_out, "", "Write the whole aligned estimate to this TUM file (for plots).");

namespace {

namespace ev = vikd::evaluation;

[[noreturn]] void UsageError(const std::string& what) {
  throw vikd::InputError("vikd_evaluate", 0, "", what);
}

ev::TrajectoryFormat FormatOf(const std::string& path, const std::string& flag_value,
                              const std::string& flag_name) {
  if (flag_value.empty()) return ev::FormatFromExtension(path);
  ev::TrajectoryFormat format;
  if (!ev::ParseTrajectoryFormat(flag_value, &format)) {
    UsageError("--" + flag_name + "=" + flag_value + ": expected tum, kitti or euroc");
  }
  return format;
}

int Run() {
  if (FLAGS_reference.empty()) UsageError("--reference=FILE is required");
  if (FLAGS_estimate.empty()) UsageError("--estimate=FILE is required");

  ev::EvaluationOptions options;
  if (!ev::ParseAlignmentMethod(FLAGS_align, &options.alignment)) {
    UsageError("--align=" + FLAGS_align + ": expected se3, sim3, posyaw, origin or none");
  }
  if (!ev::ParseRpePairsFrom(FLAGS_rpe_pairs_from, &options.rpe_pairs_from)) {
    UsageError("--rpe_pairs_from=" + FLAGS_rpe_pairs_from + ": expected reference or estimate");
  }
  options.rpe_delta_m = FLAGS_rpe_delta_m;
  options.align_rpe = FLAGS_align_rpe;
  options.association.max_diff_s = FLAGS_max_diff_s;
  std::string why;
  if (!options.IsValid(&why)) UsageError(why);

  const ev::TrajectoryFormat estimate_format = FormatOf(FLAGS_estimate, FLAGS_format, "format");
  const ev::TrajectoryFormat reference_format =
      !FLAGS_reference_format.empty()
          ? FormatOf(FLAGS_reference, FLAGS_reference_format, "reference_format")
          : FormatOf(FLAGS_reference, FLAGS_format, "format");
  const ev::Trajectory reference = ev::ReadTrajectory(FLAGS_reference, reference_format);
  const ev::Trajectory estimate = ev::ReadTrajectory(FLAGS_estimate, estimate_format);
  // Repeated timestamps are dropped like evo tolerates them; say how many (also in the JSON).
  for (const ev::Trajectory* t : {&reference, &estimate}) {
    const std::string warning = ev::DroppedRowsWarning(*t);
    if (!warning.empty()) std::cerr << "vikd_evaluate: warning: " << warning << "\n";
  }

  const ev::EvaluationResult result = ev::Evaluate(reference, estimate, options);
  std::cout << ev::FormatReport(result,
                                FLAGS_reference + " [" + ev::ToString(reference_format) + "]",
                                FLAGS_estimate + " [" + ev::ToString(estimate_format) + "]");
  const size_t shorter = std::min(reference.size(), estimate.size());
  if (2 * result.association.size() < shorter) {
    std::cerr << "vikd_evaluate: warning: only " << result.association.size() << " of " << shorter
              << " poses of the shorter trajectory were associated\n";
  }
  if (result.rpe.n == 0) {
    UsageError(
        "no RPE pairs: the " + ev::ToString(options.rpe_pairs_from) + " path (" +
        ev::FormatDouble(result.reference_path_length_m) +
        " m along the reference) reaches --rpe_delta_m=" + ev::FormatDouble(options.rpe_delta_m) +
        " fewer than twice (a pair joins two such marks, as in evo); lower --rpe_delta_m");
  }

  if (!FLAGS_json_out.empty()) {
    std::ofstream out(FLAGS_json_out, std::ios::out | std::ios::trunc);
    if (!out) throw vikd::InputError(FLAGS_json_out, 0, "", "cannot open for writing");
    out << ev::ToJson(result).dump(2) << "\n";
    out.flush();
    if (!out.good()) throw vikd::InputError(FLAGS_json_out, 0, "", "writing failed");
  }
  if (!FLAGS_rpe_out.empty()) ev::WriteRpeCsv(result.rpe_pairs, FLAGS_rpe_out);
  if (!FLAGS_aligned_out.empty())
    ev::WriteTumTrajectory(result.estimate_aligned, FLAGS_aligned_out);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "APE and RPE of an estimated trajectory against a reference.\n"
      "  vikd_evaluate --reference=FILE --estimate=FILE [--format=tum|kitti|euroc]\n"
      "                [--reference_format=...] [--align=se3|sim3|posyaw|origin|none]\n"
      "                [--rpe_delta_m=5] [--rpe_pairs_from=reference|estimate]\n"
      "                [--max_diff_s=0.01] [--json_out=FILE] [--rpe_out=FILE] "
      "[--aligned_out=FILE]");
  if (vikd::app::ParseFlags(&argc, &argv, __FILE__)) return 0;
  try {
    if (argc > 1) UsageError(std::string("unexpected argument '") + argv[1] + "'");
    return Run();
  } catch (const std::exception& e) {
    std::cerr << "vikd_evaluate: error: " << e.what() << "\n";
    return 1;
  }
}
