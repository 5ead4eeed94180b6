#include "vikd/io/calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/core/so3.h"
#include "vikd/robot/robot_model.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::vikd::testing::ExpectInputError;
using ::vikd::testing::MiniCalibrationYaml;
using ::vikd::testing::MiniUrdf;
using ::vikd::testing::ReplaceInFile;
using ::vikd::testing::WriteFile;

class CalibrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = vikd::testing::TempDir("calibration");
    WriteFile(dir_ + "/robot/mini.urdf", MiniUrdf());
    path_ = dir_ + "/calibration.yaml";
    WriteFile(path_, MiniCalibrationYaml());
  }
  Calibration Load() const { return LoadCalibration(path_); }
  void Replace(const std::string& from, const std::string& to) { ReplaceInFile(path_, from, to); }
  void ExpectError(int line, const char* field, const std::vector<std::string>& parts) {
    ExpectInputError([this] { Load(); }, "calibration.yaml", line, field, parts);
  }
  std::string dir_;
  std::string path_;
};

TEST_F(CalibrationTest, LoadsTheMiniRobotAndResolvesFrames) {
  const Calibration c = Load();
  EXPECT_EQ(c.path, fs::path(path_).lexically_normal().string());
  ASSERT_TRUE(c.has_robot);
  EXPECT_EQ(c.robot.urdf, fs::weakly_canonical(dir_ + "/robot/mini.urdf").string());
  EXPECT_EQ(c.robot.base_frame, "base");
  EXPECT_EQ(c.robot.feet, (std::vector<std::string>{"L_FOOT", "R_FOOT"}));
  EXPECT_EQ(c.imu.frame, "imu_link");
  // imu_link: xyz (0.1, 0.02, 0.05), yaw 90 degrees.
  EXPECT_TRUE(c.imu.T_B_I.translation().isApprox(Eigen::Vector3d(0.1, 0.02, 0.05), 1e-12));
  EXPECT_TRUE(c.imu.T_B_I.linear().isApprox(so3::Exp(Eigen::Vector3d(0, 0, M_PI / 2)), 1e-12));
  EXPECT_EQ(c.imu.rate_hz, 400.0);
  EXPECT_EQ(c.imu.gyroscope_noise_density, 2.0e-4);
  EXPECT_EQ(c.imu.gyroscope_random_walk, 4.0e-6);
  EXPECT_EQ(c.imu.accelerometer_noise_density, 1.2e-3);
  EXPECT_EQ(c.imu.accelerometer_random_walk, 1.0e-4);
  EXPECT_EQ(c.contacts.type, ContactCalibration::Type::kProbability);
  ASSERT_EQ(c.cameras.size(), 1u);
  const CameraCalibration& cam = c.cameras[0];
  EXPECT_EQ(cam.width, 640);
  EXPECT_EQ(cam.height, 480);
  EXPECT_EQ(cam.fy, 401.0);
  EXPECT_EQ(cam.distortion, Eigen::Vector4d(0.01, -0.02, 0.001, 0.002));
  EXPECT_EQ(cam.frame, "camera_link");
  EXPECT_EQ(cam.pixel_noise, 1.5);
  // Optical frame: z_C along x_B.
  EXPECT_TRUE(
      (cam.T_B_C.linear() * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  EXPECT_TRUE(c.has_groundtruth);
  EXPECT_TRUE(c.T_B_G.isApprox(Eigen::Isometry3d::Identity()));
  std::string why;
  EXPECT_TRUE(c.IsValid(&why)) << why;
}

TEST_F(CalibrationTest, DocumentedDefaultsForOptionalFields) {
  Replace("joints: {position_noise: 1.0e-3, velocity_noise: 2.0e-2}\n", "");
  Replace("contacts: {type: probability, threshold: 0.5}\n", "");
  Replace(", pixel_noise: 1.5", "");
  Replace("distortion: [0.01, -0.02, 0.001, 0.002], ", "");
  Replace("groundtruth: {frame: base}\n", "");
  const Calibration c = Load();
  const JointNoiseCalibration joints;
  EXPECT_EQ(c.joints.position_noise, joints.position_noise);
  EXPECT_EQ(c.joints.velocity_noise, joints.velocity_noise);
  EXPECT_EQ(c.contacts.type, ContactCalibration::Type::kProbability);
  EXPECT_EQ(c.contacts.threshold, 0.5);
  EXPECT_EQ(c.cameras[0].pixel_noise, 1.0);
  EXPECT_EQ(c.cameras[0].distortion, Eigen::Vector4d::Zero());
  EXPECT_FALSE(c.has_groundtruth);
  EXPECT_EQ(c.groundtruth.frame, "base");
}

TEST_F(CalibrationTest, MissingRequiredFieldsAreRejected) {
  for (const std::string field :
       {"gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
        "accelerometer_random_walk", "rate_hz"}) {
    SetUp();
    const std::string text = vikd::testing::ReadFile(path_);
    const size_t begin = text.find("  " + field + ":");
    ASSERT_NE(begin, std::string::npos);
    std::string broken = text;
    broken.erase(begin, text.find('\n', begin) + 1 - begin);
    WriteFile(path_, broken);
    ExpectError(6, ("imu." + field).c_str(), {"required field is missing"});
  }
}

TEST_F(CalibrationTest, MissingSectionsAndExtrinsics) {
  Replace("  frame: imu_link\n", "");
  ExpectError(-1, "imu.frame", {"required field is missing", "T_B_I"});
  SetUp();
  Replace("  urdf: robot/mini.urdf\n", "");
  ExpectError(2, "robot.urdf", {"required field is missing"});
  SetUp();
  Replace("contacts: {type: probability, threshold: 0.5}", "contacts: {type: force}");
  ExpectError(-1, "contacts.threshold_n", {"required field is missing"});
  SetUp();
  Replace("contacts: {type: probability, threshold: 0.5}", "contacts: {threshold: 0.5}");
  ExpectError(-1, "contacts.type", {"required field is missing"});
  // No imu section at all.
  WriteFile(path_, "groundtruth: {frame: base}\n");
  ExpectError(1, "imu", {"required field is missing"});
}

TEST_F(CalibrationTest, MisspelledAndInvalidValuesAreRejected) {
  Replace("gyroscope_random_walk", "gyroscope_random_wlak");
  ExpectError(9, "imu.gyroscope_random_wlak", {"unknown field"});
  SetUp();
  Replace("rate_hz: 400", "rate_hz: -400");
  ExpectError(7, "imu.rate_hz", {"positive"});
  SetUp();
  Replace("rate_hz: 400", "rate_hz: fast");
  ExpectError(7, "imu.rate_hz", {"expected a finite number, got 'fast'"});
  SetUp();
  Replace("type: probability, threshold: 0.5", "type: probability, threshold: 1.5");
  ExpectError(13, "contacts.threshold", {"(0, 1)"});
  SetUp();
  Replace("type: probability", "type: pressure");
  ExpectError(13, "contacts.type", {"'probability' or 'force'"});
  SetUp();
  Replace("model: pinhole-radtan", "model: fisheye");
  ExpectError(15, "cameras[0].model", {"pinhole-radtan"});
  SetUp();
  Replace("resolution: [640, 480]", "resolution: [640]");
  ExpectError(15, "cameras[0].resolution", {"list of 2 integers, got 1"});
  SetUp();
  Replace("intrinsics: [400, 401, 320, 240]", "intrinsics: [400, 401, 320]");
  ExpectError(15, "cameras[0].intrinsics", {"list of 4 numbers"});
}

TEST_F(CalibrationTest, UrdfAndFrameProblems) {
  Replace("urdf: robot/mini.urdf", "urdf: robot/absent.urdf");
  ExpectError(2, "robot.urdf", {"URDF file does not exist", "absent.urdf"});
  SetUp();
  Replace("feet: [L_FOOT, R_FOOT]", "feet: [L_FOOT, X_FOOT]");
  ExpectError(2, "robot", {"cannot build the robot model", "X_FOOT"});
  SetUp();
  Replace("frame: imu_link", "frame: imu_lnk");
  ExpectError(6, "imu.frame", {"imu_lnk", "unknown frame"});
  SetUp();
  Replace("frame: imu_link", "frame: arm_camera");
  ExpectError(6, "imu.frame", {"moves with joints"});
  SetUp();
  Replace("frame: camera_link", "frame: arm_camera");
  ExpectError(16, "cameras[0].frame", {"moves with joints"});
  SetUp();
  Replace("groundtruth: {frame: base}", "groundtruth: {frame: nowhere}");
  ExpectError(17, "groundtruth.frame", {"nowhere"});
  SetUp();
  Replace("  frame: imu_link\n",
          "  frame: imu_link\n  T_B_I: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n");
  ExpectError(7, "imu.T_B_I", {"not both"});
}

// Found by fuzzing (fuzz/calibration_yaml): a URDF path the OS refuses escaped the reader as a
// std::filesystem_error ("File name too long") instead of an InputError naming the field.
TEST_F(CalibrationTest, AUrdfPathTooLongForTheOsIsAMissingFile) {
  Replace("urdf: robot/mini.urdf", "urdf: robot/" + std::string(5000, 'x') + ".urdf");
  ExpectError(2, "robot.urdf", {"URDF file does not exist", "File name too long"});
}

TEST_F(CalibrationTest, FrameWithoutRobotIsRejected) {
  WriteFile(path_,
            "imu:\n  frame: imu_link\n  rate_hz: 200\n  gyroscope_noise_density: 1\n"
            "  gyroscope_random_walk: 1\n  accelerometer_noise_density: 1\n"
            "  accelerometer_random_walk: 1\n");
  ExpectError(2, "imu.frame", {"without a robot section", "T_B_I"});
}

TEST_F(CalibrationTest, GroundTruthFrames) {
  Replace("groundtruth: {frame: base}", "groundtruth: {frame: imu}");
  Calibration c = Load();
  EXPECT_TRUE(c.T_B_G.isApprox(c.imu.T_B_I, 0.0));
  SetUp();
  Replace("groundtruth: {frame: base}", "groundtruth: {frame: camera_link}");
  c = Load();
  EXPECT_TRUE(c.T_B_G.isApprox(c.cameras[0].T_B_C, 1e-15));
  EXPECT_EQ(c.groundtruth.frame, "camera_link");
}

std::string NumericCalibration(const std::string& T_B_I) {
  return "imu:\n  T_B_I: " + T_B_I +
         "\n  rate_hz: 200\n  gyroscope_noise_density: 1.6968e-04\n"
         "  gyroscope_random_walk: 1.9393e-05\n  accelerometer_noise_density: 2.0e-3\n"
         "  accelerometer_random_walk: 3.0e-3\n";
}

TEST_F(CalibrationTest, NumericExtrinsicsMustBeRigid) {
  WriteFile(path_, NumericCalibration("[1, 0, 0, 0.5,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]"));
  Calibration c = Load();
  EXPECT_EQ(c.imu.T_B_I.translation(), Eigen::Vector3d(0.5, 0, 0));
  EXPECT_FALSE(c.has_robot);
  // Orthonormal to 1e-6: accepted, re-orthonormalized.
  WriteFile(path_,
            NumericCalibration("[1.0000001, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]"));
  c = Load();
  EXPECT_LT((c.imu.T_B_I.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // Scaled rotation: rejected.
  WriteFile(path_, NumericCalibration("[2, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]"));
  ExpectError(2, "imu.T_B_I", {"not orthonormal"});
  WriteFile(path_, NumericCalibration("[1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 1, 1]"));
  ExpectError(2, "imu.T_B_I", {"last row"});
  WriteFile(path_, NumericCalibration("[1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0]"));
  ExpectError(2, "imu.T_B_I", {"list of 16 numbers, got 12"});
}

TEST_F(CalibrationTest, MalformedYamlNamesTheLine) {
  Replace("  rate_hz: 400\n", "  rate_hz: [400\n");
  try {
    Load();
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path_);
    EXPECT_GE(e.line(), 7);
    EXPECT_THAT(e.what(), HasSubstr("malformed YAML"));
  }
  ExpectInputError([this] { LoadCalibration(dir_ + "/absent.yaml"); }, "absent.yaml", 0, "",
                   {"does not exist"});
}

void ExpectSameCalibration(const Calibration& a, const Calibration& b) {
  EXPECT_EQ(a.has_robot, b.has_robot);
  EXPECT_EQ(a.robot.urdf, b.robot.urdf);
  EXPECT_EQ(a.robot.base_frame, b.robot.base_frame);
  EXPECT_EQ(a.robot.feet, b.robot.feet);
  EXPECT_EQ(a.imu.frame, b.imu.frame);
  EXPECT_EQ(a.imu.T_B_I.matrix(), b.imu.T_B_I.matrix());
  EXPECT_EQ(a.imu.rate_hz, b.imu.rate_hz);
  EXPECT_EQ(a.imu.gyroscope_noise_density, b.imu.gyroscope_noise_density);
  EXPECT_EQ(a.imu.gyroscope_random_walk, b.imu.gyroscope_random_walk);
  EXPECT_EQ(a.imu.accelerometer_noise_density, b.imu.accelerometer_noise_density);
  EXPECT_EQ(a.imu.accelerometer_random_walk, b.imu.accelerometer_random_walk);
  EXPECT_EQ(a.joints.position_noise, b.joints.position_noise);
  EXPECT_EQ(a.joints.velocity_noise, b.joints.velocity_noise);
  EXPECT_EQ(a.contacts.type, b.contacts.type);
  EXPECT_EQ(a.contacts.threshold, b.contacts.threshold);
  EXPECT_EQ(a.contacts.threshold_n, b.contacts.threshold_n);
  EXPECT_EQ(a.contacts.hysteresis_n, b.contacts.hysteresis_n);
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const CameraCalibration& x = a.cameras[i];
    const CameraCalibration& y = b.cameras[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.model, y.model);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_EQ(Eigen::Vector4d(x.fx, x.fy, x.cx, x.cy), Eigen::Vector4d(y.fx, y.fy, y.cx, y.cy));
    EXPECT_EQ(x.distortion, y.distortion);
    EXPECT_EQ(x.frame, y.frame);
    EXPECT_EQ(x.T_B_C.matrix(), y.T_B_C.matrix());
    EXPECT_EQ(x.pixel_noise, y.pixel_noise);
  }
  EXPECT_EQ(a.has_groundtruth, b.has_groundtruth);
  EXPECT_EQ(a.groundtruth.frame, b.groundtruth.frame);
  EXPECT_EQ(a.T_B_G.matrix(), b.T_B_G.matrix());
}

TEST_F(CalibrationTest, WriteThenLoadGivesIdenticalValues) {
  Replace("contacts: {type: probability, threshold: 0.5}",
          "contacts: {type: force, threshold_n: 55.5, hysteresis_n: 12.25}");
  const Calibration original = Load();
  const std::string out = dir_ + "/elsewhere/deeper/calibration.yaml";
  fs::create_directories(fs::path(out).parent_path());
  WriteCalibration(original, out);
  EXPECT_THAT(vikd::testing::ReadFile(out), HasSubstr("../../robot/mini.urdf"));
  const Calibration again = LoadCalibration(out);
  ExpectSameCalibration(original, again);
}

TEST_F(CalibrationTest, WriteThenLoadNumericExtrinsicsIsBitExact) {
  Calibration c;
  c.imu.T_B_I.linear() = so3::Exp(Eigen::Vector3d(0.1, 0.2, -0.3));
  c.imu.T_B_I.translation() << 0.1 / 3.0, -2.0 / 7.0, 1e-3;
  c.imu.rate_hz = 123.456;
  c.imu.gyroscope_noise_density = 1.0 / 3.0 * 1e-4;
  CameraCalibration cam;
  cam.id = 3;
  cam.width = 752;
  cam.height = 480;
  cam.fx = 458.654;
  cam.fy = 457.296;
  cam.cx = 367.215;
  cam.cy = 248.375;
  cam.distortion << -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  cam.T_B_C.linear() = so3::Exp(Eigen::Vector3d(1.0, -2.0, 0.5));
  cam.T_B_C.translation() << -0.0216401454975, -0.064676986768, 0.00981073058949;
  c.cameras.push_back(cam);
  c.has_groundtruth = true;
  c.groundtruth.frame = "imu";
  c.T_B_G = c.imu.T_B_I;
  const std::string out = dir_ + "/numeric.yaml";
  WriteCalibration(c, out);
  ExpectSameCalibration(c, LoadCalibration(out));
}

// ---- the real calibration files of ../shared/data ----

TEST(RealCalibration, EurocV102) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/calibration.yaml");
  const Calibration c =
      LoadCalibration(vikd::testing::SharedPath("data/euroc_v1_02/calibration.yaml"));
  EXPECT_FALSE(c.has_robot);
  EXPECT_TRUE(c.imu.frame.empty());
  EXPECT_EQ(c.imu.T_B_I.matrix(), Eigen::Matrix4d::Identity());
  EXPECT_EQ(c.imu.rate_hz, 200.0);
  EXPECT_EQ(c.imu.gyroscope_noise_density, 1.6968e-04);
  EXPECT_EQ(c.imu.gyroscope_random_walk, 1.9393e-05);
  EXPECT_EQ(c.imu.accelerometer_noise_density, 2.0e-3);
  EXPECT_EQ(c.imu.accelerometer_random_walk, 3.0e-3);
  EXPECT_TRUE(c.cameras.empty());
  EXPECT_TRUE(c.has_groundtruth);
  EXPECT_EQ(c.groundtruth.frame, "base");
}

TEST(RealCalibration, EurocMicroCamera) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_01_micro/calibration.yaml");
  const Calibration c =
      LoadCalibration(vikd::testing::SharedPath("data/euroc_v1_01_micro/calibration.yaml"));
  ASSERT_EQ(c.cameras.size(), 1u);
  const CameraCalibration& cam = c.cameras[0];
  EXPECT_EQ(cam.id, 0);
  EXPECT_EQ(cam.width, 752);
  EXPECT_EQ(cam.height, 480);
  EXPECT_EQ(cam.fx, 458.654);
  EXPECT_EQ(cam.cy, 248.375);
  EXPECT_EQ(cam.distortion[3], 1.76187114e-05);
  EXPECT_TRUE(cam.frame.empty());
  EXPECT_NEAR(cam.T_B_C(0, 3), -0.0216401454975, 1e-15);
  EXPECT_NEAR(cam.T_B_C(1, 0), 0.999557249008, 1e-9);  // re-orthonormalized only below 1e-12
  EXPECT_FALSE(c.has_groundtruth);
}

TEST(RealCalibration, IcubResolvesUrdfAndImuFrame) {
  for (const std::string name : {"icub_walking", "icub_walking_short"}) {
    VIKD_REQUIRE_SHARED("data/" + name + "/calibration.yaml");
    VIKD_REQUIRE_SHARED("robots/icub/iCubGenova04.urdf");
    const Calibration c =
        LoadCalibration(vikd::testing::SharedPath("data/" + name + "/calibration.yaml"));
    ASSERT_TRUE(c.has_robot);
    EXPECT_EQ(
        c.robot.urdf,
        fs::weakly_canonical(vikd::testing::SharedPath("robots/icub/iCubGenova04.urdf")).string());
    EXPECT_EQ(c.robot.base_frame, "root_link");
    EXPECT_EQ(c.robot.feet, (std::vector<std::string>{"l_sole", "r_sole"}));
    EXPECT_EQ(c.imu.frame, "root_link_imu_frame");
    const RobotModel model = RobotModel::FromUrdfFile(c.robot.urdf, "root_link", c.robot.feet);
    EXPECT_TRUE(c.imu.T_B_I.isApprox(model.LinkPoseAtZero("root_link_imu_frame"), 1e-12));
    EXPECT_FALSE(c.imu.T_B_I.isApprox(Eigen::Isometry3d::Identity(), 1e-3));
    EXPECT_EQ(c.imu.rate_hz, 100.0);
    EXPECT_EQ(c.imu.gyroscope_noise_density, 1.0e-3);
    EXPECT_EQ(c.contacts.type, ContactCalibration::Type::kForce);
    EXPECT_EQ(c.contacts.threshold_n, 50.0);
    EXPECT_EQ(c.contacts.hysteresis_n, 20.0);
    EXPECT_EQ(c.joints.position_noise, 1.0e-3);
    EXPECT_EQ(c.groundtruth.frame, "base");
  }
}

}  // namespace
}  // namespace vikd
