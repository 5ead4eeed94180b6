#include "vikd/runner/presets.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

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
  vec3("displacement_oracle_bias_m", &o.bias_m);
  o.seed = static_cast<uint64_t>(
      m.Optional<int64_t>("displacement_oracle_seed", static_cast<int64_t>(o.seed)));
  std::string why;
  if (!d.IsValid(&why)) throw InputError(path, 0, "", why);
}

}  // namespace

const std::vector<std::string>& KnownPresets() {
  static const std::vector<std::string> kPresets{"FG-IK",  "FG-IKD",  "FG-VIK", "FG-VIKD",
                                                 "EKF-IK", "EKF-IKD", "EKF-ID"};
  return kPresets;
}

bool IsPresetImplemented(const std::string& name) { return name == "FG-IK" || name == "FG-IKD"; }

bool MakePreset(const std::string& name, EstimatorConfig* config, std::string* why) {
  const auto& known = KnownPresets();
  if (std::find(known.begin(), known.end(), name) == known.end()) {
    std::ostringstream os;
    os << "unknown preset '" << name << "'; known presets:";
    for (const auto& k : known) os << " " << k;
    if (why) *why = os.str();
    return false;
  }
  if (!IsPresetImplemented(name)) {
    if (why) {
      *why = "preset '" + name +
             "' is not implemented in this build yet (vision front-end and EKF are pending; "
             "implemented: FG-IK, FG-IKD)";
    }
    return false;
  }
  EstimatorConfig c;
  c.preset = name;
  c.smoother.node_rate_hz = 20.0;
  c.smoother.lag_s = 5.0;
  c.smoother.use_leg_odometry = true;
  c.use_displacement = name == "FG-IKD";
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

void ApplyConfigYaml(const std::string& path, EstimatorConfig* config) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap m(root, path);
  SmootherOptions& s = config->smoother;
  static const std::vector<std::string> kKeys{"lag_s",
                                              "node_rate_hz",
                                              "leg_bias_random_walk",
                                              "leg_velocity_sigma_floor",
                                              "leg_huber_threshold",
                                              "max_iterations",
                                              "initial_trust_region_radius",
                                              "max_time_s",
                                              "num_threads",
                                              "init",
                                              "first_estimate_jacobians",
                                              "displacement_rate_hz",
                                              "displacement_huber",
                                              "displacement_overlap_inflation",
                                              "displacement_overlap_inflation_xyz",
                                              "displacement_correlation_inflation_factor",
                                              "displacement_heading",
                                              "displacement_axes",
                                              "displacement_gate_probability",
                                              "displacement_gate_prediction_sigma_m",
                                              "displacement_oracle",
                                              "displacement_oracle_white_sigma_m",
                                              "displacement_oracle_correlated_sigma_m",
                                              "displacement_oracle_correlation_s",
                                              "displacement_oracle_bias_m",
                                              "displacement_oracle_seed",
                                              "displacement_oracle_sigma_m",
                                              "linear_solver",
                                              "sparse_library",
                                              "time_ordering",
                                              "jacobi_scaling",
                                              "function_tolerance",
                                              "imu_gyro_noise_scale",
                                              "imu_accel_noise_scale",
                                              "leg_velocity_source",
                                              "leg_model_noise_mps",
                                              "leg_impact_noise_mps",
                                              "init_leg_bias_sigma",
                                              "init_gyro_bias_sigma",
                                              "init_stationary_gyro_bias_sigma_factor",
                                              "init_accel_bias_sigma",
                                              "init_stationary_window_s",
                                              "solver_backend",
                                              "fill_reducing_ordering",
                                              "min_relative_decrease",
                                              "factorization"};
  for (const std::string& key : m.Keys()) {
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
      throw InputError(path, m.Line(key), key, "unknown configuration key");
    }
  }
  s.lag_s = m.Optional<double>("lag_s", s.lag_s);
  s.node_rate_hz = m.Optional<double>("node_rate_hz", s.node_rate_hz);
  s.leg_bias_random_walk = m.Optional<double>("leg_bias_random_walk", s.leg_bias_random_walk);
  s.leg_velocity_sigma_floor =
      m.Optional<double>("leg_velocity_sigma_floor", s.leg_velocity_sigma_floor);
  s.leg_huber_threshold = m.Optional<double>("leg_huber_threshold", s.leg_huber_threshold);
  s.solver.max_iterations = m.Optional<int>("max_iterations", s.solver.max_iterations);
  s.solver.initial_trust_region_radius =
      m.Optional<double>("initial_trust_region_radius", s.solver.initial_trust_region_radius);
  s.solver.max_time_s = m.Optional<double>("max_time_s", s.solver.max_time_s);
  s.solver.num_threads = m.Optional<int>("num_threads", s.solver.num_threads);
  s.window.first_estimate_jacobians =
      m.Optional<bool>("first_estimate_jacobians", s.window.first_estimate_jacobians);
  ApplyDisplacementKeys(m, path, config);
  if (m.Has("linear_solver")) {
    const std::string ls = m.Required<std::string>("linear_solver");
    if (!ceres::StringToLinearSolverType(ls, &s.solver.linear_solver)) {
      throw InputError(
          path, m.Line("linear_solver"), "linear_solver",
          "expected a Ceres linear solver name (e.g. SPARSE_NORMAL_CHOLESKY), got '" + ls + "'");
    }
  }
  config->imu_gyro_noise_scale =
      m.Optional<double>("imu_gyro_noise_scale", config->imu_gyro_noise_scale);
  config->imu_accel_noise_scale =
      m.Optional<double>("imu_accel_noise_scale", config->imu_accel_noise_scale);
  s.init.leg_bias_sigma = m.Optional<double>("init_leg_bias_sigma", s.init.leg_bias_sigma);
  s.init.gyro_bias_sigma = m.Optional<double>("init_gyro_bias_sigma", s.init.gyro_bias_sigma);
  s.init.stationary_gyro_bias_sigma_factor = m.Optional<double>(
      "init_stationary_gyro_bias_sigma_factor", s.init.stationary_gyro_bias_sigma_factor);
  s.init.accel_bias_sigma = m.Optional<double>("init_accel_bias_sigma", s.init.accel_bias_sigma);
  s.init.stationary_window_s =
      m.Optional<double>("init_stationary_window_s", s.init.stationary_window_s);
  LegOdometryOptions& lo = config->leg_odometry;
  lo.model_noise_mps = m.Optional<double>("leg_model_noise_mps", lo.model_noise_mps);
  lo.impact_noise_mps = m.Optional<double>("leg_impact_noise_mps", lo.impact_noise_mps);
  ApplyChoice<LegOdometryOptions::VelocitySource>(
      m, path, "leg_velocity_source",
      {{"joint_velocity", LegOdometryOptions::VelocitySource::kJointVelocity},
       {"kinematic_difference", LegOdometryOptions::VelocitySource::kKinematicDifference}},
      &lo.source);
  if (m.Has("sparse_library")) {
    const std::string lib = m.Required<std::string>("sparse_library");
    if (!ceres::StringToSparseLinearAlgebraLibraryType(lib, &s.solver.sparse_library)) {
      throw InputError(path, m.Line("sparse_library"), "sparse_library",
                       "expected SUITE_SPARSE, EIGEN_SPARSE or CX_SPARSE, got '" + lib + "'");
    }
  }
  ApplyChoice<SolverBackend>(
      m, path, "solver_backend",
      {{"gauss_newton", SolverBackend::kGaussNewton}, {"ceres", SolverBackend::kCeres}},
      &s.solver.backend);
  ApplyChoice<GaussNewtonOptions::Factorization>(
      m, path, "factorization",
      {{"supernodal", GaussNewtonOptions::Factorization::kSupernodal},
       {"simplicial", GaussNewtonOptions::Factorization::kSimplicial}},
      &s.solver.factorization);
  s.solver.fill_reducing_ordering =
      m.Optional<bool>("fill_reducing_ordering", s.solver.fill_reducing_ordering);
  s.solver.min_relative_decrease =
      m.Optional<double>("min_relative_decrease", s.solver.min_relative_decrease);
  s.solver.time_ordering = m.Optional<bool>("time_ordering", s.solver.time_ordering);
  s.solver.jacobi_scaling = m.Optional<bool>("jacobi_scaling", s.solver.jacobi_scaling);
  s.solver.function_tolerance =
      m.Optional<double>("function_tolerance", s.solver.function_tolerance);
  ApplyChoice<InitOptions::Mode>(m, path, "init",
                                 {{"stationary", InitOptions::Mode::kStationary},
                                  {"groundtruth", InitOptions::Mode::kGroundTruth}},
                                 &s.init.mode);
  // The model path is set later (command line), so only the options are validated here.
  std::string why;
  if (!config->smoother.IsValid(&why)) throw InputError(path, 0, "", why);
  if (!config->leg_odometry.IsValid(&why)) throw InputError(path, 0, "", why);
  auto check_scale = [&](const char* key, double v) {
    if (!(v > 0) || !std::isfinite(v)) {
      throw InputError(path, m.Line(key), key, "expected a finite value > 0");
    }
  };
  check_scale("imu_gyro_noise_scale", config->imu_gyro_noise_scale);
  check_scale("imu_accel_noise_scale", config->imu_accel_noise_scale);

  if (!(config->displacement.rate_hz > 0)) {
    throw InputError(path, m.Line("displacement_rate_hz"), "displacement_rate_hz", "must be > 0");
  }
}

}  // namespace vikd
