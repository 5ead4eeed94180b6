#include "vikd/runner/presets.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "vikd/core/error.h"
#include "vikd/estimation/displacement_plugin.h"
#include "vikd/io/yaml_utils.h"

namespace vikd {
namespace {

// An optional key whose value is one of a fixed set of names.
template <typename T>
void ApplyChoice(const YamlMap& m, const std::string& path, const std::string& key,
                 const std::vector<std::pair<std::string, T>>& choices, T* out) {
  if (!m.Has(key)) return;
  const std::string value = m.Required<std::string>(key);
  std::string expected;
  for (const auto& [name, v] : choices) {
    if (name == value) {
      *out = v;
      return;
    }
    expected += (expected.empty() ? "'" : ", '") + name + "'";
  }
  throw InputError(path, m.Line(key), key, "expected one of " + expected + ", got '" + value + "'");
}

// The learned-displacement keys (docs/estimation.md "Configuration"), validated by name.
void ApplyDisplacementKeys(const YamlMap& m, const std::string& path, EstimatorConfig* config) {
  DisplacementPluginOptions& d = config->displacement;
  d.rate_hz = m.Optional<double>("displacement_rate_hz", d.rate_hz);
  d.huber_threshold = m.Optional<double>("displacement_huber", d.huber_threshold);
  d.overlap_inflation = m.Optional<double>("displacement_overlap_inflation", d.overlap_inflation);
  auto vec3 = [&](const char* key, Eigen::Vector3d* v) {
    if (!m.Has(key)) return;
    const auto x = m.RequiredFixedList<double>(key, 3);
    *v = Eigen::Vector3d(x[0], x[1], x[2]);
  };
  vec3("displacement_overlap_inflation_xyz", &d.overlap_inflation_xyz);
  d.correlation_inflation_factor = m.Optional<double>("displacement_correlation_inflation_factor",
                                                      d.correlation_inflation_factor);
  ApplyChoice<bool>(m, path, "displacement_heading", {{"live", false}, {"fixed", true}},
                    &d.fixed_heading);
  ApplyChoice<Eigen::Vector3d>(m, path, "displacement_axes",
                               {{"xyz", Eigen::Vector3d(1, 1, 1)},
                                {"xz", Eigen::Vector3d(1, 0, 1)},
                                {"xy", Eigen::Vector3d(1, 1, 0)},
                                {"x", Eigen::Vector3d(1, 0, 0)}},
                               &d.axis_weight);
  d.gate_probability = m.Optional<double>("displacement_gate_probability", d.gate_probability);
  d.gate_prediction_sigma_m =
      m.Optional<double>("displacement_gate_prediction_sigma_m", d.gate_prediction_sigma_m);
  DisplacementOracleOptions& o = d.oracle;
  o.enabled = m.Optional<bool>("displacement_oracle", o.enabled);
  vec3("displacement_oracle_white_sigma_m", &o.white_sigma_m);
  vec3("displacement_oracle_correlated_sigma_m", &o.correlated_sigma_m);
  o.correlation_s = m.Optional<double>("displacement_oracle_correlation_s", o.correlation_s);
  o.sigma_m = m.Optional<double>("displacement_oracle_sigma_m", o.sigma_m);
  vec3("displacement_oracle_sigma_xyz_m", &o.sigma_xyz_m);
  vec3("displacement_oracle_bias_m", &o.bias_m);
  o.seed = static_cast<uint64_t>(
      m.Optional<int64_t>("displacement_oracle_seed", static_cast<int64_t>(o.seed)));
  std::string why;
  if (!d.IsValid(&why)) throw InputError(path, 0, "", why);
}

// A scalar configuration key and the option it sets (read as the option's own type).
struct ScalarKey {
  const char* key;
  std::variant<double*, int*, bool*> option;
};

// Applies the present keys of `keys` in table order, so that the first bad value in that
// order is the one reported.
void ApplyScalarKeys(const YamlMap& m, const std::vector<ScalarKey>& keys) {
  for (const ScalarKey& k : keys) {
    std::visit(
        [&](auto* option) {
          using T = std::remove_pointer_t<decltype(option)>;
          *option = m.Optional<T>(k.key, *option);
        },
        k.option);
  }
}

// The image front-end's keys (FeatureTrackerOptions).
void ApplyFrontendKeys(const YamlMap& m, const std::string& path, FeatureTrackerOptions* f) {
  ApplyScalarKeys(m, {{"frontend_features_per_cell", &f->features_per_cell},
                      {"frontend_min_distance_px", &f->min_distance_px},
                      {"frontend_quality_level", &f->quality_level},
                      {"frontend_klt_window_px", &f->klt_window_px},
                      {"frontend_klt_pyramid_levels", &f->klt_pyramid_levels},
                      {"frontend_fb_threshold_px", &f->fb_threshold_px},
                      {"frontend_ransac_threshold_px", &f->ransac_threshold_px},
                      {"frontend_normalize_exposure", &f->normalize_exposure},
                      {"frontend_affine_refinement", &f->affine_refinement},
                      {"frontend_affine_patch_half_px", &f->affine_patch_half_px},
                      {"frontend_affine_max_iterations", &f->affine_max_iterations},
                      {"frontend_affine_min_step_px", &f->affine_min_step_px},
                      {"frontend_affine_prior_weight", &f->affine_prior_weight},
                      {"frontend_affine_max_rms", &f->affine_max_rms},
                      {"frontend_affine_max_shift_px", &f->affine_max_shift_px}});
  using Unconverged = FeatureTrackerOptions::Unconverged;
  ApplyChoice<Unconverged>(m, path, "frontend_affine_unconverged",
                           {{"klt", Unconverged::kKeepKlt},
                            {"iterate", Unconverged::kUseIterate},
                            {"drop", Unconverged::kDrop}},
                           &f->affine_unconverged);
  std::string why;
  if (!f->IsValid(&why)) throw InputError(path, 0, "frontend_*", why);
}

// linear_solver: a Ceres linear solver name.
void ApplyLinearSolver(const YamlMap& m, const std::string& path, SolverOptions* solver) {
  if (!m.Has("linear_solver")) return;
  const std::string ls = m.Required<std::string>("linear_solver");
  if (!ceres::StringToLinearSolverType(ls, &solver->linear_solver)) {
    throw InputError(
        path, m.Line("linear_solver"), "linear_solver",
        "expected a Ceres linear solver name (e.g. SPARSE_NORMAL_CHOLESKY), got '" + ls + "'");
  }
}

// sparse_library: a Ceres sparse linear algebra library name.
void ApplySparseLibrary(const YamlMap& m, const std::string& path, SolverOptions* solver) {
  if (!m.Has("sparse_library")) return;
  const std::string lib = m.Required<std::string>("sparse_library");
  if (!ceres::StringToSparseLinearAlgebraLibraryType(lib, &solver->sparse_library)) {
    throw InputError(path, m.Line("sparse_library"), "sparse_library",
                     "expected SUITE_SPARSE, EIGEN_SPARSE or CX_SPARSE, got '" + lib + "'");
  }
}

// Checks the options as a whole, after every key is applied.
void ValidateConfig(const YamlMap& m, const std::string& path, const EstimatorConfig& config) {
  // The model path is set later (command line), so only the options are validated here.
  std::string why;
  if (!config.smoother.IsValid(&why)) throw InputError(path, 0, "", why);
  if (!config.leg_odometry.IsValid(&why)) throw InputError(path, 0, "", why);
  auto check_scale = [&](const char* key, double v) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw InputError(path, m.Line(key), key, "expected a finite value > 0");
    }
  };
  check_scale("imu_gyro_noise_scale", config.imu_gyro_noise_scale);
  check_scale("filter_displacement_inflation", config.filter_displacement_inflation);
  check_scale("filter_leg_bias_random_walk", config.filter_leg_bias_random_walk);
  if (!(config.filter_gate_probability > 0 && config.filter_gate_probability < 1)) {
    throw InputError(path, m.Line("filter_gate_probability"), "filter_gate_probability",
                     "expected a value in (0, 1)");
  }
  check_scale("imu_accel_noise_scale", config.imu_accel_noise_scale);
  auto check_non_negative = [&](const char* key, double v, const char* zero_means) {
    if (!(v >= 0) || !std::isfinite(v)) {
      throw InputError(path, m.Line(key), key,
                       std::string("expected a finite value >= 0 (0: ") + zero_means + ")");
    }
  };
  check_non_negative("filter_gate_recovery_s", config.filter_gate_recovery_s, "no recovery");
  check_non_negative("filter_leg_floor_correlation_s", config.filter_leg_floor_correlation_s,
                     "white");

  if (!(config.displacement.rate_hz > 0)) {
    throw InputError(path, m.Line("displacement_rate_hz"), "displacement_rate_hz", "must be > 0");
  }
}

}  // namespace

const std::vector<std::string>& KnownPresets() {
  static const std::vector<std::string> kPresets{"FG-IK",  "FG-IKD",  "FG-VIK", "FG-VIKD",
                                                 "EKF-IK", "EKF-IKD", "EKF-ID"};
  return kPresets;
}

bool MakePreset(const std::string& name, EstimatorConfig* config, std::string* why) {
  const auto& known = KnownPresets();
  if (std::find(known.begin(), known.end(), name) == known.end()) {
    std::ostringstream os;
    os << "unknown preset '" << name << "'; known presets:";
    for (const auto& k : known) os << " " << k;
    if (why) *why = os.str();
    return false;
  }
  EstimatorConfig c;
  c.preset = name;
  c.smoother.node_rate_hz = 20.0;
  c.smoother.lag_s = 5.0;
  c.smoother.use_leg_odometry = name != "EKF-ID";
  c.use_displacement =
      name == "FG-IKD" || name == "FG-VIKD" || name == "EKF-IKD" || name == "EKF-ID";
  c.use_vision = name == "FG-VIK" || name == "FG-VIKD";
  if (name.rfind("EKF-", 0) == 0) c.family = EstimatorConfig::Family::kFilter;
  // A walking robot's IMU sees touchdown impacts that its at-rest noise densities do not
  // describe; chosen on validation seeds (docs/estimation.md "IMU noise in motion").
  c.imu_accel_noise_scale = 10.0;
  c.imu_gyro_noise_scale = 2.0;
  *config = c;
  return true;
}

std::vector<std::unique_ptr<FactorPlugin>> MakePlugins(const EstimatorConfig& config) {
  std::vector<std::unique_ptr<FactorPlugin>> plugins;
  if (config.use_displacement) {
    DisplacementNetworkOptions no;
    no.model_path = config.model_path;
    auto network = std::make_unique<DisplacementNetwork>(no);
    plugins.push_back(
        std::make_unique<DisplacementPlugin>(std::move(network), config.displacement));
  }
  return plugins;
}

namespace {

// The smoother's scalar keys.
void ApplySmootherKeys(const YamlMap& m, SmootherOptions* smoother) {
  SmootherOptions& s = *smoother;
  ApplyScalarKeys(m, {{"lag_s", &s.lag_s},
                      {"marginalize_batch_s", &s.marginalize_batch_s},
                      {"marginalization_relative_eigenvalue_threshold",
                       &s.marginalization.relative_eigenvalue_threshold},
                      {"node_rate_hz", &s.node_rate_hz},
                      {"leg_bias_random_walk", &s.leg_bias_random_walk},
                      {"leg_bias_random_walk_z", &s.leg_bias_random_walk_z},
                      {"leg_scale_random_walk", &s.leg_scale_random_walk},
                      {"estimate_leg_scale", &s.estimate_leg_scale},
                      {"leg_velocity_sigma_floor", &s.leg_velocity_sigma_floor},
                      {"leg_huber_threshold", &s.leg_huber_threshold},
                      {"max_iterations", &s.solver.max_iterations},
                      {"initial_trust_region_radius", &s.solver.initial_trust_region_radius},
                      {"max_time_s", &s.solver.max_time_s},
                      {"num_threads", &s.solver.num_threads},
                      {"first_estimate_jacobians", &s.window.first_estimate_jacobians},
                      {"use_leg_odometry", &s.use_leg_odometry}});
}

// The vision plugin's, keyframe selection's and front-end's keys, validated together.
void ApplyVisionKeys(const YamlMap& m, const std::string& path, EstimatorConfig* config) {
  VisionPluginOptions& v = config->vision;
  ApplyScalarKeys(m, {{"vision_camera_id", &v.camera_id},
                      {"vision_huber_threshold", &v.huber_threshold},
                      {"vision_min_track_observations", &v.min_track_observations},
                      {"vision_min_parallax_deg", &v.min_parallax_deg},
                      {"vision_min_depth_m", &v.min_depth_m},
                      {"vision_max_depth_m", &v.max_depth_m},
                      {"vision_insertion_gate_px", &v.insertion_gate_px},
                      {"vision_solve_gate_px", &v.solve_gate_px},
                      {"vision_max_landmarks", &v.max_landmarks},
                      {"vision_max_track_observations", &v.max_track_observations},
                      {"vision_max_track_span_s", &v.max_track_span_s},
                      {"vision_marginalize_span_s", &v.marginalize_span_s}});
  ApplyChoice<VisionPluginOptions::LeavingRule>(
      m, path, "vision_leaving_rule",
      {{"marginalize", VisionPluginOptions::LeavingRule::kMarginalize},
       {"marginalize_or_fix_pose", VisionPluginOptions::LeavingRule::kMarginalizeOrFixPose},
       {"fix_pose", VisionPluginOptions::LeavingRule::kFixPose},
       {"drop", VisionPluginOptions::LeavingRule::kDrop}},
      &v.leaving_rule);
  ApplyChoice<VisionPluginOptions::Parametrization>(
      m, path, "vision_landmarks",
      {{"world_point", VisionPluginOptions::Parametrization::kWorldPoint},
       {"inverse_depth", VisionPluginOptions::Parametrization::kInverseDepth},
       {"anchored_point", VisionPluginOptions::Parametrization::kAnchoredPoint}},
      &v.parametrization);
  std::string vision_why;
  if (!v.IsValid(&vision_why)) throw InputError(path, 0, "vision_*", vision_why);
  ApplyChoice<bool>(m, path, "vision_nodes", {{"frames", false}, {"keyframes", true}},
                    &config->vision_keyframe_nodes);
  KeyframeOptions& k = config->vision_keyframes;
  ApplyScalarKeys(
      m,
      {{"vision_keyframe_parallax_px", &k.min_parallax_px},
       {"vision_keyframe_tracked_fraction", &k.min_tracked_fraction},
       {"vision_keyframe_max_interval_s", &k.max_interval_s},
       {"vision_keyframe_min_interval_s", &k.min_interval_s},
       {"vision_frontend_noise_scale", &config->vision_frontend_noise_scale},
       {"vision_frontend_max_track_observations", &config->vision_frontend_max_track_observations},
       {"vision_frontend_max_track_span_s", &config->vision_frontend_max_track_span_s}});
  if (!k.IsValid(&vision_why)) throw InputError(path, 0, "vision_keyframe_*", vision_why);
  if (!(config->vision_frontend_noise_scale > 0.0)) {
    throw InputError(path, 0, "vision_frontend_noise_scale", "expected a value > 0");
  }
  if (!config->FrontendVisionOptions().IsValid(&vision_why)) {
    const char* key = m.Has("vision_frontend_max_track_span_s") &&
                              !m.Has("vision_frontend_max_track_observations")
                          ? "vision_frontend_max_track_span_s"
                          : "vision_frontend_max_track_observations";
    throw InputError(path, m.Line(key), key, vision_why);
  }
  ApplyFrontendKeys(m, path, &config->frontend);
  ApplyScalarKeys(m, {{"frontend_thread", &config->frontend_thread}});
}

// The leg odometry's, the IMU noise scales', the initialization sigmas' and the filter's keys.
void ApplyLegAndFilterKeys(const YamlMap& m, const std::string& path, EstimatorConfig* config) {
  SmootherOptions& s = config->smoother;
  LegOdometryOptions& lo = config->leg_odometry;
  ApplyScalarKeys(
      m, {{"imu_gyro_noise_scale", &config->imu_gyro_noise_scale},
          {"imu_accel_noise_scale", &config->imu_accel_noise_scale},
          {"init_leg_bias_sigma", &s.init.leg_bias_sigma},
          {"init_leg_bias_sigma_z", &s.init.leg_bias_sigma_z},
          {"init_leg_scale_sigma", &s.init.leg_scale_sigma},
          {"init_gyro_bias_sigma", &s.init.gyro_bias_sigma},
          {"init_stationary_gyro_bias_sigma_factor", &s.init.stationary_gyro_bias_sigma_factor},
          {"init_accel_bias_sigma", &s.init.accel_bias_sigma},
          {"init_stationary_window_s", &s.init.stationary_window_s},
          {"leg_model_noise_mps", &lo.model_noise_mps},
          {"leg_impact_noise_mps", &lo.impact_noise_mps},
          {"filter_gate_probability", &config->filter_gate_probability},
          {"filter_gate_recovery_s", &config->filter_gate_recovery_s},
          {"filter_leg_floor_correlation_s", &config->filter_leg_floor_correlation_s},
          {"filter_displacement_inflation", &config->filter_displacement_inflation},
          {"filter_leg_bias_random_walk", &config->filter_leg_bias_random_walk}});
  config->filter_leg_bias = m.Optional<bool>("filter_leg_bias", config->filter_leg_bias);
  s.marginalization.floor_unresolved_directions = m.Optional<bool>(
      "marginalization_floor_unresolved", s.marginalization.floor_unresolved_directions);
  ApplyChoice<LegOdometryOptions::VelocitySource>(
      m, path, "leg_velocity_source",
      {{"joint_velocity", LegOdometryOptions::VelocitySource::kJointVelocity},
       {"kinematic_difference", LegOdometryOptions::VelocitySource::kKinematicDifference}},
      &lo.source);
  ApplyChoice<LegVelocityIntegration>(
      m, path, "leg_velocity_integration",
      {{"linear", LegVelocityIntegration::kLinear}, {"hold", LegVelocityIntegration::kHold}},
      &s.leg_velocity_integration);
}

// The solver's and the initialization mode's keys.
void ApplySolverKeys(const YamlMap& m, const std::string& path, SmootherOptions* smoother) {
  SmootherOptions& s = *smoother;
  ApplySparseLibrary(m, path, &s.solver);
  ApplyChoice<SolverBackend>(
      m, path, "solver_backend",
      {{"gauss_newton", SolverBackend::kGaussNewton}, {"ceres", SolverBackend::kCeres}},
      &s.solver.backend);
  ApplyChoice<GaussNewtonOptions::Factorization>(
      m, path, "factorization",
      {{"supernodal", GaussNewtonOptions::Factorization::kSupernodal},
       {"simplicial", GaussNewtonOptions::Factorization::kSimplicial}},
      &s.solver.factorization);
  ApplyScalarKeys(
      m, {{"fill_reducing_ordering", &s.solver.fill_reducing_ordering},
          {"solver_incremental", &s.solver.incremental},
          {"solver_incremental_tail_s", &s.solver.incremental_tail_s},
          {"solver_relinearize_threshold", &s.solver.relinearize_threshold},
          {"solver_relinearize_threshold_euclidean", &s.solver.relinearize_threshold_euclidean},
          {"min_relative_decrease", &s.solver.min_relative_decrease},
          {"time_ordering", &s.solver.time_ordering},
          {"jacobi_scaling", &s.solver.jacobi_scaling},
          {"function_tolerance", &s.solver.function_tolerance}});
  ApplyChoice<InitOptions::Mode>(m, path, "init",
                                 {{"stationary", InitOptions::Mode::kStationary},
                                  {"groundtruth", InitOptions::Mode::kGroundTruth}},
                                 &s.init.mode);
}

// Keys are read in this fixed order (not the file's): the first bad value reported depends on
// it.
void ApplyKeys(const YamlMap& m, const std::string& path, EstimatorConfig* config) {
  ApplySmootherKeys(m, &config->smoother);
  ApplyDisplacementKeys(m, path, config);
  ApplyVisionKeys(m, path, config);
  ApplyLinearSolver(m, path, &config->smoother.solver);
  ApplyLegAndFilterKeys(m, path, config);
  ApplySolverKeys(m, path, &config->smoother);
}

// Rejects keys that are not configuration keys (a misspelt key would silently do nothing).
void RejectUnknownConfigKeys(const YamlMap& m, const std::string& path) {
  for (const std::string& key : m.Keys()) {
    if (KnownConfigKeys().count(key) == 0) {
      throw InputError(path, m.Line(key), key, "unknown configuration key");
    }
  }
}

}  // namespace

// Collected once by running the readers on an empty map.
const std::set<std::string>& KnownConfigKeys() {
  static const std::set<std::string> keys = [] {
    const YAML::Node empty(YAML::NodeType::Map);
    const YamlMap m(empty, "");
    std::vector<std::string> asked;
    m.RecordQueriedKeys(&asked);
    EstimatorConfig unused;
    ApplyKeys(m, "", &unused);
    return std::set<std::string>(asked.begin(), asked.end());
  }();
  return keys;
}

void ApplyConfigYaml(const std::string& path, EstimatorConfig* config) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap m(root, path);
  RejectUnknownConfigKeys(m, path);
  ApplyKeys(m, path, config);
  ValidateConfig(m, path, *config);
}

}  // namespace vikd
