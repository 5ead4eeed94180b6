// Evaluate: association → alignment → APE and RPE, as evo_ape / evo_rpe compute them
// (docs/evaluation.md). Also the JSON and CSV outputs used by vikd_evaluate and
// vikd_run.
//
// Pipeline (evo's order):
//   1. associate reference and estimate (AssociateTrajectories);
//   2. compute the alignment from the associated poses and apply it to the estimate;
//   3. APE on the associated, aligned poses;
//   4. RPE on the same associated lists; the estimate is the aligned one (as evo_rpe with the
//      same alignment flags) unless align_rpe is false. A rigid alignment (se3, posyaw, origin)
//      does not change the RPE; sim3 does (its scale). Pairs are selected along the reference
//      (default) or the estimate (evo's --pairs_from_reference / default).
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/evaluation/alignment.h"
#include "vikd/evaluation/association.h"
#include "vikd/evaluation/metrics.h"
#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation {

enum class RpePairsFrom { kReference, kEstimate };

/// "reference", "estimate".
std::string ToString(RpePairsFrom from);
bool ParseRpePairsFrom(const std::string& name, RpePairsFrom* from);

struct EvaluationOptions {
  AssociationOptions association;  // max_diff_s = 0.01 s
  /// Alignment of the estimate to the reference before APE (and RPE, see align_rpe).
  AlignmentMethod alignment = AlignmentMethod::kSe3;
  /// RPE path-length step Δ [m]: 5 m for lab runs, 10 m for long runs (paper). > 0.
  double rpe_delta_m = 5.0;
  /// Trajectory whose path length selects the RPE pairs.
  RpePairsFrom rpe_pairs_from = RpePairsFrom::kReference;
  /// Compute the RPE on the aligned estimate (evo_rpe given the same alignment flags); only
  /// sim3 changes the result. False: on the unaligned estimate (plain `evo_rpe`).
  bool align_rpe = true;
  /// Fewer associated pose pairs than this is bad input (InputError). ≥ 1.
  size_t min_associated_poses = 3;

  bool IsValid(std::string* why) const;
};

/// One RPE pair (i, j), indices into the associated lists.
struct RpePair {
  size_t i = 0;
  size_t j = 0;
  Timestamp t_i_ns = 0;  // reference stamps of the pair
  Timestamp t_j_ns = 0;
  /// Reference path length from the first associated pose to pose j [m] (x axis of plots).
  double distance_m = 0.0;
  /// Path length between i and j along the trajectory that selected the pairs (≥ Δ) [m].
  double pair_path_m = 0.0;
  double error_m = 0.0;
};

struct EvaluationResult {
  EvaluationOptions options;
  size_t num_reference_poses = 0;
  size_t num_estimate_poses = 0;
  /// Rows the file readers dropped (repeated timestamps), copied from the inputs.
  DroppedRows reference_dropped;
  DroppedRows estimate_dropped;
  Association association;
  /// Path length of the associated reference poses [m].
  double reference_path_length_m = 0.0;
  /// Estimate-to-reference alignment (identity for none).
  Sim3 alignment;
  /// The whole estimate (all poses, not only associated ones) with the alignment applied.
  Trajectory estimate_aligned;
  /// APE per associated pair, in association order.
  std::vector<double> ape_errors;
  ErrorStatistics ape;
  std::vector<RpePair> rpe_pairs;
  ErrorStatistics rpe;  // n = 0 when the path is shorter than Δ
};

/// Runs the pipeline above. Throws InputError for bad trajectories (see ValidateTrajectory),
/// association failures, fewer than options.min_associated_poses pairs, or degenerate
/// alignment geometry; std::invalid_argument for invalid options. An RPE without pairs (path
/// shorter than Δ) is not an error here: rpe.n = 0.
EvaluationResult Evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluationOptions& options);

/// JSON documents keep their keys in insertion order (the documented field order).
using Json = nlohmann::ordered_json;

/// A number as JSON: null when not finite (JSON has no NaN or infinity).
Json JsonNumber(double value);
/// {"rmse": .., "mean": .., "median": .., "std": .., "min": .., "max": .., "n": ..}; non-finite
/// numbers (empty statistics) are null.
Json ToJson(const ErrorStatistics& stats);
/// {"ape": {..}, "rpe": {..}, "rpe_delta_m", "rpe_pairs_from", "rpe_aligned",
/// "alignment": {"method", "scale", "rotation" (row-major 3x3), "translation"},
/// "association": {"pairs", "reference_poses", "estimate_poses", "max_diff_s", "by_index"},
/// "reference_path_length_m", "dropped_duplicate_rows": {"reference": {"exact", "conflicting"},
/// "estimate": {...}}}.
Json ToJson(const EvaluationResult& result);

/// Per-pair RPE CSV for plots: `#distance_m,t_s,error_m`, t_s the reference time of the pair's
/// end pose in seconds (same clock as the trajectory files). Throws InputError on I/O failure.
void WriteRpeCsv(const std::vector<RpePair>& pairs, const std::string& path);

/// A human-readable summary table (what vikd_evaluate prints).
std::string FormatReport(const EvaluationResult& result, const std::string& reference_label,
                         const std::string& estimate_label);

}  // namespace vikd::evaluation
