#include "vikd/runner/presets.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

std::string WriteYaml(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir("presets") + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Presets, UnknownPresetListsTheKnownOnes) {
  EstimatorConfig c;
  std::string why;
  EXPECT_FALSE(MakePreset("FG-XYZ", &c, &why));
  for (const std::string& k : KnownPresets()) EXPECT_NE(why.find(k), std::string::npos) << k;
}

TEST(Presets, EveryDocumentedConfigKeyIsAcceptedAndApplied) {
  const std::string path = WriteYaml("all.yaml", R"(lag_s: 4
node_rate_hz: 25
leg_bias_random_walk: 0.001
leg_bias_random_walk_z: 0.0002
estimate_leg_scale: true
leg_scale_random_walk: 0.0005
init_leg_scale_sigma: 0.08
leg_velocity_sigma_floor: 0.03
leg_huber_threshold: 1.5
max_iterations: 2
initial_trust_region_radius: 1.0e12
max_time_s: 0.5
num_threads: 1
linear_solver: SPARSE_NORMAL_CHOLESKY
init: groundtruth
first_estimate_jacobians: false
displacement_rate_hz: 10
displacement_huber: 2
displacement_overlap_inflation: 3
sparse_library: SUITE_SPARSE
time_ordering: true
jacobi_scaling: false
function_tolerance: 1.0e-5
init_leg_bias_sigma: 0.01
init_leg_bias_sigma_z: 0.002
imu_gyro_noise_scale: 2
imu_accel_noise_scale: 10
leg_velocity_source: kinematic_difference
leg_model_noise_mps: 0.02
leg_impact_noise_mps: 0.1
solver_backend: ceres
fill_reducing_ordering: false
min_relative_decrease: 0.01
factorization: simplicial
filter_gate_probability: 0.95
filter_gate_recovery_s: 0.75
filter_leg_floor_correlation_s: 0.05
marginalization_relative_eigenvalue_threshold: 1.0e-12
marginalization_floor_unresolved: false
filter_displacement_inflation: 16
filter_leg_bias: false
filter_leg_bias_random_walk: 0.003
vision_max_landmarks: 120
use_leg_odometry: false
vision_min_parallax_deg: 2.5
vision_nodes: keyframes
vision_keyframe_parallax_px: 12
vision_keyframe_tracked_fraction: 0.5
vision_keyframe_max_interval_s: 0.2
vision_keyframe_min_interval_s: 0.05
vision_frontend_noise_scale: 2
frontend_features_per_cell: 6
frontend_min_distance_px: 15
frontend_quality_level: 0.02
frontend_klt_window_px: 15
frontend_klt_pyramid_levels: 2
frontend_fb_threshold_px: 0.7
frontend_ransac_threshold_px: 1.5
frontend_normalize_exposure: false
frontend_affine_refinement: false
frontend_affine_patch_half_px: 9
frontend_affine_prior_weight: 0.2
frontend_affine_max_rms: 8
frontend_affine_max_shift_px: 1
frontend_affine_unconverged: drop
frontend_affine_max_iterations: 20
frontend_affine_min_step_px: 0.01
frontend_thread: false
vision_max_track_observations: 40
vision_frontend_max_track_observations: 25
vision_landmarks: inverse_depth
vision_max_track_span_s: 1.25
vision_frontend_max_track_span_s: 2
)");
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  ApplyConfigYaml(path, &c);
  EXPECT_EQ(c.smoother.lag_s, 4);
  EXPECT_EQ(c.smoother.node_rate_hz, 25);
  EXPECT_EQ(c.smoother.solver.max_iterations, 2);
  EXPECT_EQ(c.smoother.init.mode, InitOptions::Mode::kGroundTruth);
  EXPECT_FALSE(c.smoother.window.first_estimate_jacobians);
  EXPECT_EQ(c.displacement.overlap_inflation, 3);
  EXPECT_EQ(c.smoother.solver.sparse_library, ceres::SUITE_SPARSE);
  EXPECT_TRUE(c.smoother.solver.time_ordering);
  EXPECT_FALSE(c.smoother.solver.jacobi_scaling);
  EXPECT_EQ(c.smoother.init.leg_bias_sigma, 0.01);
  EXPECT_EQ(c.smoother.init.LegBiasSigma(), Eigen::Vector3d(0.01, 0.01, 0.002));
  EXPECT_EQ(c.smoother.LegBiasRandomWalk(), Eigen::Vector3d(0.001, 0.001, 0.0002));
  EXPECT_TRUE(c.smoother.estimate_leg_scale);
  EXPECT_EQ(c.smoother.leg_scale_random_walk, 0.0005);
  EXPECT_EQ(c.smoother.init.leg_scale_sigma, 0.08);
  EXPECT_EQ(c.imu_accel_noise_scale, 10);
  EXPECT_EQ(c.leg_odometry.source, LegOdometryOptions::VelocitySource::kKinematicDifference);
  EXPECT_EQ(c.leg_odometry.impact_noise_mps, 0.1);
  EXPECT_EQ(c.smoother.solver.backend, SolverBackend::kCeres);
  EXPECT_FALSE(c.smoother.solver.fill_reducing_ordering);
  EXPECT_EQ(c.smoother.solver.min_relative_decrease, 0.01);
  EXPECT_EQ(c.smoother.solver.factorization, GaussNewtonOptions::Factorization::kSimplicial);
  EXPECT_EQ(c.filter_gate_probability, 0.95);
  EXPECT_EQ(c.filter_gate_recovery_s, 0.75);
  EXPECT_EQ(c.filter_leg_floor_correlation_s, 0.05);
  EXPECT_EQ(c.smoother.marginalization.relative_eigenvalue_threshold, 1e-12);
  EXPECT_FALSE(c.smoother.marginalization.floor_unresolved_directions);
  EXPECT_EQ(c.filter_displacement_inflation, 16);
  EXPECT_FALSE(c.filter_leg_bias);
  EXPECT_EQ(c.filter_leg_bias_random_walk, 0.003);
  EXPECT_EQ(c.vision.max_landmarks, 120);
  EXPECT_EQ(c.vision.parametrization, VisionPluginOptions::Parametrization::kInverseDepth);
  EXPECT_EQ(c.vision.max_track_span_s, 1.25);
  EXPECT_EQ(c.vision_frontend_max_track_span_s, 2);
  EXPECT_EQ(c.FrontendVisionOptions().max_track_span_s, 2);
  EXPECT_FALSE(c.smoother.use_leg_odometry);
  EXPECT_EQ(c.vision.min_parallax_deg, 2.5);
  EXPECT_TRUE(c.vision_keyframe_nodes);
  EXPECT_EQ(c.vision_keyframes.min_parallax_px, 12);
  EXPECT_EQ(c.vision_keyframes.min_tracked_fraction, 0.5);
  EXPECT_EQ(c.vision_keyframes.max_interval_s, 0.2);
  EXPECT_EQ(c.vision_keyframes.min_interval_s, 0.05);
  EXPECT_EQ(c.vision_frontend_noise_scale, 2);
  EXPECT_EQ(c.frontend.features_per_cell, 6);
  EXPECT_EQ(c.frontend.min_distance_px, 15);
  EXPECT_EQ(c.frontend.quality_level, 0.02);
  EXPECT_EQ(c.frontend.klt_window_px, 15);
  EXPECT_EQ(c.frontend.klt_pyramid_levels, 2);
  EXPECT_EQ(c.frontend.fb_threshold_px, 0.7);
  EXPECT_EQ(c.frontend.ransac_threshold_px, 1.5);
  EXPECT_FALSE(c.frontend.normalize_exposure);
  EXPECT_FALSE(c.frontend.affine_refinement);
  EXPECT_EQ(c.frontend.affine_patch_half_px, 9);
  EXPECT_EQ(c.frontend.affine_prior_weight, 0.2);
  EXPECT_EQ(c.frontend.affine_max_iterations, 20);
  EXPECT_EQ(c.frontend.affine_min_step_px, 0.01);
  EXPECT_FALSE(c.frontend_thread);
  EXPECT_EQ(c.vision.max_track_observations, 40);
  EXPECT_EQ(c.vision_frontend_max_track_observations, 25);
  EXPECT_EQ(c.frontend.affine_max_rms, 8);
  EXPECT_EQ(c.frontend.affine_max_shift_px, 1);
  EXPECT_EQ(c.frontend.affine_unconverged, FeatureTrackerOptions::Unconverged::kDrop);
  EXPECT_EQ(FilterOptionsOf(c).gate_probability, 0.95);
  EXPECT_EQ(FilterOptionsOf(c).gate_recovery_s, 0.75);
  EXPECT_EQ(FilterDisplacementOptionsOf(c).inflation, Eigen::Vector3d::Constant(16));
  EXPECT_EQ(FilterDisplacementOptionsOf(c).rate_hz, 10);
}

// The learned-displacement and initialization keys of docs/learning.md §13.
TEST(Presets, DisplacementAndInitKeysAreApplied) {
  const std::string path = WriteYaml("disp.yaml", R"(displacement_heading: live
displacement_axes: xz
displacement_gate_probability: 0.95
displacement_gate_prediction_sigma_m: 0.1
displacement_overlap_inflation_xyz: [10, 20, 30]
displacement_correlation_inflation_factor: 4
displacement_oracle: true
displacement_oracle_white_sigma_m: [0.1, 0.2, 0.3]
displacement_oracle_correlated_sigma_m: [0.01, 0.02, 0.03]
displacement_oracle_correlation_s: 2.5
displacement_oracle_bias_m: [0.05, 0.01, 0.001]
displacement_oracle_sigma_m: 0.01
displacement_oracle_sigma_xyz_m: [0.02, 0.03, 0.004]
displacement_oracle_seed: 7
init_gyro_bias_sigma: 0.02
init_accel_bias_sigma: 0.3
init_stationary_window_s: 1.0
init_stationary_gyro_bias_sigma_factor: 3
)");
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IKD", &c, &why)) << why;
  EXPECT_EQ(c.imu_accel_noise_scale, 10.0);  // the FG presets' vibration allowance
  EXPECT_EQ(c.imu_gyro_noise_scale, 2.0);
  EXPECT_TRUE(c.displacement.fixed_heading);  // the default (docs/learning.md §13)
  ApplyConfigYaml(path, &c);
  const DisplacementPluginOptions& d = c.displacement;
  EXPECT_FALSE(d.fixed_heading);
  EXPECT_EQ(d.axis_weight, Eigen::Vector3d(1, 0, 1));
  EXPECT_EQ(d.gate_probability, 0.95);
  EXPECT_EQ(d.gate_prediction_sigma_m, 0.1);
  EXPECT_EQ(d.overlap_inflation_xyz, Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(d.correlation_inflation_factor, 4.0);
  EXPECT_TRUE(d.oracle.enabled);
  EXPECT_EQ(d.oracle.white_sigma_m, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(d.oracle.correlated_sigma_m, Eigen::Vector3d(0.01, 0.02, 0.03));
  EXPECT_EQ(d.oracle.correlation_s, 2.5);
  EXPECT_EQ(d.oracle.bias_m, Eigen::Vector3d(0.05, 0.01, 0.001));
  EXPECT_EQ(d.oracle.sigma_m, 0.01);
  EXPECT_EQ(d.oracle.sigma_xyz_m, Eigen::Vector3d(0.02, 0.03, 0.004));
  EXPECT_EQ(d.oracle.seed, 7u);
  EXPECT_EQ(c.smoother.init.gyro_bias_sigma, 0.02);
  EXPECT_EQ(c.smoother.init.accel_bias_sigma, 0.3);
  EXPECT_EQ(c.smoother.init.stationary_window_s, 1.0);
  EXPECT_EQ(c.smoother.init.stationary_gyro_bias_sigma_factor, 3.0);
}

// The configuration keys come from the readers themselves (KnownConfigKeys); this is the list
// they must give, so that a key cannot appear or vanish unnoticed, and each is documented.
TEST(Presets, ConfigKeysAreTheReadersKeysAndAreDocumented) {
  const std::set<std::string> expected{"displacement_axes",
                                       "displacement_correlation_inflation_factor",
                                       "displacement_gate_prediction_sigma_m",
                                       "displacement_gate_probability",
                                       "displacement_heading",
                                       "displacement_huber",
                                       "displacement_oracle",
                                       "displacement_oracle_bias_m",
                                       "displacement_oracle_correlated_sigma_m",
                                       "displacement_oracle_correlation_s",
                                       "displacement_oracle_seed",
                                       "displacement_oracle_sigma_m",
                                       "displacement_oracle_sigma_xyz_m",
                                       "displacement_oracle_white_sigma_m",
                                       "displacement_overlap_inflation",
                                       "displacement_overlap_inflation_xyz",
                                       "displacement_rate_hz",
                                       "estimate_leg_scale",
                                       "factorization",
                                       "fill_reducing_ordering",
                                       "filter_displacement_inflation",
                                       "filter_gate_probability",
                                       "filter_gate_recovery_s",
                                       "filter_leg_bias",
                                       "filter_leg_bias_random_walk",
                                       "filter_leg_floor_correlation_s",
                                       "first_estimate_jacobians",
                                       "frontend_affine_max_iterations",
                                       "frontend_affine_max_rms",
                                       "frontend_affine_max_shift_px",
                                       "frontend_affine_min_step_px",
                                       "frontend_affine_patch_half_px",
                                       "frontend_affine_prior_weight",
                                       "frontend_affine_refinement",
                                       "frontend_affine_unconverged",
                                       "frontend_fb_threshold_px",
                                       "frontend_features_per_cell",
                                       "frontend_klt_pyramid_levels",
                                       "frontend_klt_window_px",
                                       "frontend_min_distance_px",
                                       "frontend_normalize_exposure",
                                       "frontend_quality_level",
                                       "frontend_ransac_threshold_px",
                                       "frontend_thread",
                                       "function_tolerance",
                                       "imu_accel_noise_scale",
                                       "imu_gyro_noise_scale",
                                       "init",
                                       "init_accel_bias_sigma",
                                       "init_gyro_bias_sigma",
                                       "init_leg_bias_sigma",
                                       "init_leg_bias_sigma_z",
                                       "init_leg_scale_sigma",
                                       "init_stationary_gyro_bias_sigma_factor",
                                       "init_stationary_window_s",
                                       "initial_trust_region_radius",
                                       "jacobi_scaling",
                                       "lag_s",
                                       "leg_bias_random_walk",
                                       "leg_bias_random_walk_z",
                                       "leg_huber_threshold",
                                       "leg_scale_random_walk",
                                       "leg_impact_noise_mps",
                                       "leg_model_noise_mps",
                                       "leg_velocity_integration",
                                       "leg_velocity_sigma_floor",
                                       "leg_velocity_source",
                                       "linear_solver",
                                       "marginalization_floor_unresolved",
                                       "marginalization_relative_eigenvalue_threshold",
                                       "marginalize_batch_s",
                                       "max_iterations",
                                       "max_time_s",
                                       "min_relative_decrease",
                                       "node_rate_hz",
                                       "num_threads",
                                       "solver_backend",
                                       "solver_incremental",
                                       "solver_incremental_tail_s",
                                       "solver_relinearize_threshold",
                                       "solver_relinearize_threshold_euclidean",
                                       "sparse_library",
                                       "time_ordering",
                                       "use_leg_odometry",
                                       "vision_camera_id",
                                       "vision_frontend_max_track_observations",
                                       "vision_frontend_max_track_span_s",
                                       "vision_frontend_noise_scale",
                                       "vision_huber_threshold",
                                       "vision_insertion_gate_px",
                                       "vision_keyframe_max_interval_s",
                                       "vision_keyframe_min_interval_s",
                                       "vision_keyframe_parallax_px",
                                       "vision_keyframe_tracked_fraction",
                                       "vision_landmarks",
                                       "vision_leaving_rule",
                                       "vision_marginalize_span_s",
                                       "vision_max_depth_m",
                                       "vision_max_landmarks",
                                       "vision_max_track_observations",
                                       "vision_max_track_span_s",
                                       "vision_min_depth_m",
                                       "vision_min_parallax_deg",
                                       "vision_min_track_observations",
                                       "vision_nodes",
                                       "vision_solve_gate_px"};
  EXPECT_EQ(KnownConfigKeys(), expected);
  std::ifstream in(vikd::testing::SourcePath("docs/estimation.md"));
  ASSERT_TRUE(in.good());
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t begin = doc.find("## Configuration file");
  ASSERT_NE(begin, std::string::npos);
  const std::string section = doc.substr(begin, doc.find("\n## ", begin + 1) - begin);
  for (const std::string& key : KnownConfigKeys()) {
    EXPECT_NE(section.find("`" + key + "`"), std::string::npos)
        << key << " is not documented in docs/estimation.md \"Configuration file\"";
  }
}

TEST(Presets, BadConfigValuesNameFileLineAndKey) {
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  const std::string unknown = WriteYaml("unknown.yaml", "lag_s: 5\nnot_a_key: 1\n");
  try {
    ApplyConfigYaml(unknown, &c);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not_a_key"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(":2"), std::string::npos) << e.what();
  }
  for (const char* text : {"leg_velocity_source: fast\n",
                           "sparse_library: MKL\n",
                           "imu_accel_noise_scale: -1\n",
                           "init: later\n",
                           "solver_backend: gtsam\n",
                           "factorization: qr\n",
                           "min_relative_decrease: 1.5\n",
                           "displacement_heading: north\n",
                           "displacement_axes: yz\n",
                           "displacement_gate_probability: 1.0\n",
                           "displacement_oracle_bias_m: [1, 2]\n",
                           "displacement_correlation_inflation_factor: 0\n",
                           "init_stationary_gyro_bias_sigma_factor: -1\n",
                           "filter_gate_probability: 1\n",
                           "filter_gate_recovery_s: -0.5\n",
                           "filter_leg_floor_correlation_s: -0.1\n",
                           "marginalization_relative_eigenvalue_threshold: 2\n",
                           "marginalization_floor_unresolved: maybe\n",
                           "filter_displacement_inflation: 0\n",
                           "filter_leg_bias_random_walk: 0\n",
                           "filter_leg_bias: maybe\n",
                           "vision_min_track_observations: 1\n",
                           "vision_max_depth_m: 0.1\n",
                           "vision_max_landmarks: 1.5\n",
                           "vision_nodes: some\n",
                           "vision_keyframe_tracked_fraction: 2\n",
                           "vision_keyframe_min_interval_s: 1\n",
                           "vision_frontend_noise_scale: 0\n",
                           "frontend_klt_window_px: 20\n",
                           "frontend_affine_max_rms: 0\n",
                           "frontend_affine_refinement: perhaps\n",
                           "frontend_affine_unconverged: retry\n",
                           "frontend_affine_min_step_px: 0\n",
                           "frontend_thread: sometimes\n",
                           "vision_max_track_observations: 2\n",
                           "vision_frontend_max_track_observations: 2\n",
                           "vision_landmarks: anchored\n",
                           "vision_max_track_span_s: -1\n",
                           "vision_frontend_max_track_span_s: -0.5\n"}) {
    EXPECT_THROW(ApplyConfigYaml(WriteYaml("bad.yaml", text), &c), InputError) << text;
  }
}

TEST(Presets, ShippedConfigFilesLoad) {
  for (const char* f : {"data/config/fg_ik_40hz.yaml", "data/config/fg_ikd_40hz.yaml",
                        "data/config/icub_walking.yaml", "data/config/fg_ikd_0.1hz.yaml",
                        "data/config/fg_ikd_rolling_feet.yaml", "data/config/rolling_feet.yaml"}) {
    EstimatorConfig c;
    std::string why;
    ASSERT_TRUE(MakePreset("FG-IKD", &c, &why)) << why;
    EXPECT_NO_THROW(ApplyConfigYaml(testing::SourcePath(f), &c)) << f;
  }
}

}  // namespace
}  // namespace vikd
