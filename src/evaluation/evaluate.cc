#include "vikd/evaluation/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vikd/core/error.h"

namespace vikd::evaluation {
namespace {

constexpr double kPi = 3.14159265358979323846;

StampedPose Normalized(const StampedPose& pose) {
  StampedPose out = pose;
  out.q.normalize();
  return out;
}

std::string Fixed(double value, int width, int precision) {
  if (std::abs(value) < 0.5 * std::pow(10.0, -precision)) value = 0.0;  // no "-0.0000"
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%*.*f", width, precision, value);
  return buf;
}

std::string StatsRow(const std::string& label, const ErrorStatistics& s) {
  std::string row = label;
  row.resize(10, ' ');
  for (double v : {s.rmse, s.mean, s.median, s.std, s.min, s.max}) row += Fixed(v, 10, 4);
  char n[32];
  std::snprintf(n, sizeof(n), "%8zu", s.n);
  return row + n + "\n";
}

}  // namespace

std::string ToString(RpePairsFrom from) {
  return from == RpePairsFrom::kReference ? "reference" : "estimate";
}

bool ParseRpePairsFrom(const std::string& name, RpePairsFrom* from) {
  if (name == "reference") {
    *from = RpePairsFrom::kReference;
  } else if (name == "estimate") {
    *from = RpePairsFrom::kEstimate;
  } else {
    return false;
  }
  return true;
}

bool EvaluationOptions::IsValid(std::string* why) const {
  if (!association.IsValid(why)) return false;
  if (!std::isfinite(rpe_delta_m) || !(rpe_delta_m > 0.0)) {
    if (why) *why = "rpe_delta_m must be finite and > 0";
    return false;
  }
  if (min_associated_poses < 1) {
    if (why) *why = "min_associated_poses must be >= 1";
    return false;
  }
  return true;
}

EvaluationResult Evaluate(const Trajectory& reference, const Trajectory& estimate,
                          const EvaluationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("EvaluationOptions: " + why);
  ValidateTrajectory(reference);
  ValidateTrajectory(estimate);
  const std::string est_name = estimate.name.empty() ? "estimate" : estimate.name;

  EvaluationResult result;
  result.options = options;
  result.num_reference_poses = reference.size();
  result.num_estimate_poses = estimate.size();
  result.reference_dropped = reference.dropped;
  result.estimate_dropped = estimate.dropped;
  result.association = AssociateTrajectories(reference, estimate, options.association);
  const Association& association = result.association;
  if (association.size() < options.min_associated_poses) {
    throw InputError(est_name, 0, "",
                     "only " + std::to_string(association.size()) +
                         " pose pairs could be associated with the reference (need at least " +
                         std::to_string(options.min_associated_poses) + ")");
  }

  std::vector<StampedPose> ref;
  std::vector<StampedPose> est;
  ref.reserve(association.size());
  est.reserve(association.size());
  for (size_t k = 0; k < association.size(); ++k) {
    ref.push_back(Normalized(reference.poses[association.reference_index[k]]));
    est.push_back(Normalized(estimate.poses[association.estimate_index[k]]));
  }

  if (!ComputeAlignment(options.alignment, ref, est, &result.alignment, &why)) {
    throw InputError(est_name, 0, "align", why);
  }
  std::vector<StampedPose> est_aligned;
  est_aligned.reserve(est.size());
  for (const StampedPose& pose : est) est_aligned.push_back(result.alignment.Apply(pose));

  Trajectory estimate_normalized = estimate;
  for (StampedPose& pose : estimate_normalized.poses) pose.q.normalize();
  result.estimate_aligned = ApplyAlignment(result.alignment, estimate_normalized);

  result.ape_errors = AbsoluteTranslationErrors(ref, est_aligned);
  result.ape = ComputeStatistics(result.ape_errors);

  // RPE on the associated lists (evo computes it on the synchronised trajectories).
  const std::vector<StampedPose>& est_rpe = options.align_rpe ? est_aligned : est;
  std::vector<Eigen::Vector3d> ref_positions;
  std::vector<Eigen::Vector3d> est_positions;
  for (size_t k = 0; k < ref.size(); ++k) {
    ref_positions.push_back(ref[k].p);
    est_positions.push_back(est_rpe[k].p);
  }
  const std::vector<Eigen::Vector3d>& selection =
      options.rpe_pairs_from == RpePairsFrom::kReference ? ref_positions : est_positions;
  const std::vector<double> ref_distance = AccumulatedDistances(ref_positions);
  const std::vector<double> sel_distance = AccumulatedDistances(selection);
  result.reference_path_length_m = ref_distance.back();
  std::vector<double> rpe_errors;
  for (const auto& [i, j] : SelectPairsByPath(selection, options.rpe_delta_m)) {
    RpePair pair;
    pair.i = i;
    pair.j = j;
    pair.t_i_ns = ref[i].t_ns;
    pair.t_j_ns = ref[j].t_ns;
    pair.distance_m = ref_distance[j];
    pair.pair_path_m = sel_distance[j] - sel_distance[i];
    pair.error_m = RelativeTranslationError(ref[i], ref[j], est_rpe[i], est_rpe[j]);
    rpe_errors.push_back(pair.error_m);
    result.rpe_pairs.push_back(pair);
  }
  result.rpe = ComputeStatistics(rpe_errors);
  return result;
}

Json JsonNumber(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json ToJson(const ErrorStatistics& s) {
  Json j = Json::object();
  j["rmse"] = JsonNumber(s.rmse);
  j["mean"] = JsonNumber(s.mean);
  j["median"] = JsonNumber(s.median);
  j["std"] = JsonNumber(s.std);
  j["min"] = JsonNumber(s.min);
  j["max"] = JsonNumber(s.max);
  j["n"] = s.n;
  return j;
}

Json ToJson(const EvaluationResult& r) {
  const Sim3& S = r.alignment;
  Json rotation = Json::array(), translation = Json::array();
  for (int k = 0; k < 9; ++k) rotation.push_back(JsonNumber(S.R(k / 3, k % 3)));
  for (int k = 0; k < 3; ++k) translation.push_back(JsonNumber(S.t(k)));
  Json j = Json::object();
  j["ape"] = ToJson(r.ape);
  j["rpe"] = ToJson(r.rpe);
  j["rpe_delta_m"] = JsonNumber(r.options.rpe_delta_m);
  j["rpe_pairs_from"] = ToString(r.options.rpe_pairs_from);
  j["rpe_aligned"] = r.options.align_rpe;
  j["alignment"] = {{"method", ToString(r.options.alignment)},
                    {"scale", JsonNumber(S.s)},
                    {"rotation", rotation},
                    {"translation", translation}};
  j["association"] = {{"pairs", r.association.size()},
                      {"reference_poses", r.num_reference_poses},
                      {"estimate_poses", r.num_estimate_poses},
                      {"max_diff_s", JsonNumber(r.options.association.max_diff_s)},
                      {"by_index", r.association.by_index}};
  j["reference_path_length_m"] = JsonNumber(r.reference_path_length_m);
  const auto dropped = [](const DroppedRows& d) {
    return Json{{"exact", d.exact}, {"conflicting", d.conflicting}};
  };
  j["dropped_duplicate_rows"] = {{"reference", dropped(r.reference_dropped)},
                                 {"estimate", dropped(r.estimate_dropped)}};
  return j;
}

void WriteRpeCsv(const std::vector<RpePair>& pairs, const std::string& path) {
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) throw InputError(path, 0, "", "cannot open for writing");
  out << "#distance_m,t_s,error_m\n";
  for (const RpePair& pair : pairs) {
    out << FormatDouble(pair.distance_m) << ',' << FormatSeconds(pair.t_j_ns) << ','
        << FormatDouble(pair.error_m) << '\n';
  }
  out.flush();
  if (!out.good()) throw InputError(path, 0, "", "writing failed");
}

std::string FormatReport(const EvaluationResult& r, const std::string& reference_label,
                         const std::string& estimate_label) {
  std::ostringstream s;
  s << "reference    " << reference_label << " (" << r.num_reference_poses << " poses)\n";
  s << "estimate     " << estimate_label << " (" << r.num_estimate_poses << " poses)\n";
  s << "association  " << r.association.size() << " pose pairs";
  if (r.association.by_index) {
    s << " (by index)\n";
  } else {
    s << " (max |dt| " << FormatDouble(r.options.association.max_diff_s) << " s)\n";
  }
  const Sim3& S = r.alignment;
  const double angle_deg = Eigen::AngleAxisd(S.R).angle() * 180.0 / kPi;
  s << "alignment    " << ToString(r.options.alignment) << ": rotation " << Fixed(angle_deg, 0, 3)
    << " deg, translation (" << Fixed(S.t.x(), 0, 4) << ", " << Fixed(S.t.y(), 0, 4) << ", "
    << Fixed(S.t.z(), 0, 4) << ") m";
  if (r.options.alignment == AlignmentMethod::kSim3) s << ", scale " << Fixed(S.s, 0, 6);
  s << "\n";
  s << "path length  " << Fixed(r.reference_path_length_m, 0, 3) << " m (associated reference)\n\n";
  s << "metric [m]      rmse      mean    median       std       min       max       n\n";
  s << StatsRow("APE", r.ape);
  if (r.rpe.n > 0) {
    s << StatsRow("RPE", r.rpe);
    s << "\nRPE: consecutive pairs every " << FormatDouble(r.options.rpe_delta_m)
      << " m of path along the " << ToString(r.options.rpe_pairs_from)
      << (r.options.align_rpe ? ", aligned estimate\n" : ", unaligned estimate\n");
  } else {
    s << "RPE       no pairs: the " << ToString(r.options.rpe_pairs_from)
      << " path reaches delta = " << FormatDouble(r.options.rpe_delta_m)
      << " m fewer than twice (evo's consecutive pairs join such marks)\n";
  }
  return s.str();
}

}  // namespace vikd::evaluation
