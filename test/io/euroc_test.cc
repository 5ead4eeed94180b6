// ReadEurocAsl on EuRoC-layout folders written by the tests (synthetic, and rebuilt from the real
// rows of ../shared/data/euroc_v1_02 and euroc_v1_01_micro with EuRoC's own headers).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/io/sequence.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::vikd::testing::ExpectInputError;
using ::vikd::testing::ReadFile;
using ::vikd::testing::ReplaceInFile;
using ::vikd::testing::WriteFile;

const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";
const char* kGtHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]";
const char* kImuSensor =
    "#Default imu sensor yaml file\nsensor_type: imu\ncomment: VI-Sensor IMU (ADIS16448)\n"
    "T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0,\n         0.0, 1.0, 0.0, 0.0,\n"
    "         0.0, 0.0, 1.0, 0.0,\n         0.0, 0.0, 0.0, 1.0]\nrate_hz: 200\n"
    "gyroscope_noise_density: 1.6968e-04\ngyroscope_random_walk: 1.9393e-05\n"
    "accelerometer_noise_density: 2.0000e-3\naccelerometer_random_walk: 3.0000e-3\n";
const char* kCamSensor =
    "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\n"
    "comment: VI-Sensor cam0 (MT9M034)\nT_BS:\n  cols: 4\n  rows: 4\n"
    "  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n"
    "         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n"
    "        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n"
    "         0.0, 0.0, 0.0, 1.0]\nrate_hz: 20\nresolution: [752, 480]\ncamera_model: pinhole\n"
    "intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv\n"
    "distortion_model: radial-tangential\n"
    "distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n";

// Copies the data rows of a vikd CSV under a different header (line endings as given).
void Rewrite(const std::string& from, const std::string& to, const std::string& header,
             const std::string& eol = "\n") {
  const std::string text = ReadFile(from);
  std::string out = header + eol;
  size_t b = text.find('\n') + 1;
  while (b < text.size()) {
    size_t e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    out += text.substr(b, e - b) + eol;
    b = e + 1;
  }
  WriteFile(to, out);
}

class EurocTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = vikd::testing::TempDir("euroc") + "/V1_02_medium";
    mav0_ = root_ + "/mav0";
    std::string imu = std::string(kImuHeader) + "\r\n";
    for (int i = 0; i < 30; ++i) {
      imu += std::to_string(1000000000 + i * 5000000LL) + ",0.1,0.2,0.3,9.8," + std::to_string(i) +
             ",-1\r\n";
    }
    WriteFile(mav0_ + "/imu0/data.csv", imu);
    WriteFile(mav0_ + "/imu0/sensor.yaml", kImuSensor);
    WriteFile(mav0_ + "/cam0/sensor.yaml", kCamSensor);
    std::string cam = "#timestamp [ns],filename\n";
    for (int i = 0; i < 3; ++i) {
      const std::string t = std::to_string(1000000000 + i * 50000000LL);
      cam += t + "," + t + ".png\n";
      WriteFile(mav0_ + "/cam0/data/" + t + ".png", "png");
    }
    WriteFile(mav0_ + "/cam0/data.csv", cam);
    WriteFile(mav0_ + "/state_groundtruth_estimate0/data.csv",
              std::string(kGtHeader) +
                  "\n1000000000,0.5,1.5,1,0.161996,0.789985,-0.205376,0.554528,-0.002276,"
                  "-0.009616,-0.005214,-0.002153,0.020744,0.075806,-0.013337,0.103464,0.093086\n");
  }
  std::string root_, mav0_;
};

TEST_F(EurocTest, ReadsImuCamerasAndGroundTruth) {
  for (const std::string& dir : {root_, mav0_}) {
    const Sequence s = ReadEurocAsl(dir);
    EXPECT_EQ(s.info.name, "V1_02_medium");
    EXPECT_EQ(s.info.tags, (std::vector<std::string>{"euroc"}));
    EXPECT_NEAR(s.info.duration_s, 0.145, 1e-12);
    ASSERT_EQ(s.imu.size(), 30u);
    EXPECT_EQ(s.imu[7].t_ns, 1035000000);
    EXPECT_EQ(s.imu[7].accel, Eigen::Vector3d(9.8, 7, -1));
    const Calibration& c = s.calibration;
    EXPECT_EQ(c.imu.rate_hz, 200);
    EXPECT_EQ(c.imu.gyroscope_noise_density, 1.6968e-04);
    EXPECT_EQ(c.imu.accelerometer_random_walk, 3.0e-3);
    EXPECT_EQ(c.imu.T_B_I.matrix(), Eigen::Matrix4d::Identity());
    ASSERT_EQ(c.cameras.size(), 1u);
    EXPECT_EQ(c.cameras[0].width, 752);
    EXPECT_EQ(c.cameras[0].fx, 458.654);
    EXPECT_EQ(c.cameras[0].distortion[0], -0.28340811);
    EXPECT_NEAR(c.cameras[0].T_B_C(1, 3), -0.064676986768, 1e-15);
    ASSERT_EQ(s.images.size(), 3u);
    EXPECT_TRUE(fs::is_regular_file(s.images[2].image_path));
    ASSERT_EQ(s.groundtruth.size(), 1u);
    EXPECT_TRUE(s.groundtruth[0].has_velocity && s.groundtruth[0].has_biases);
    EXPECT_EQ(s.groundtruth[0].b_a.z(), 0.093086);
    EXPECT_TRUE(c.has_groundtruth);
    EXPECT_EQ(c.groundtruth.frame, "imu");
  }
}

TEST_F(EurocTest, WritesAsAVikdSequence) {
  const Sequence s = ReadEurocAsl(root_);
  const std::string out = vikd::testing::TempDir("euroc_written");
  WriteSequence(s, out);
  const Sequence back = ReadSequence(out);
  EXPECT_EQ(back.imu.size(), s.imu.size());
  EXPECT_EQ(back.images.size(), 3u);
  EXPECT_EQ(back.calibration.cameras[0].T_B_C.matrix(), s.calibration.cameras[0].T_B_C.matrix());
  EXPECT_EQ(back.groundtruth[0].q_W.coeffs(), s.groundtruth[0].q_W.coeffs());
}

TEST_F(EurocTest, BadInput) {
  ExpectInputError([&] { ReadEurocAsl(root_ + "/absent"); }, "/absent", 0, "",
                   {"EuRoC ASL folder"});
  ReplaceInFile(mav0_ + "/imu0/sensor.yaml", "gyroscope_noise_density: 1.6968e-04\n", "");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "imu0/sensor.yaml", -1, "gyroscope_noise_density",
                   {"required field is missing"});
  SetUp();
  ReplaceInFile(mav0_ + "/imu0/data.csv", "a_RS_S_x [m s^-2]", "acc_x");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "imu0/data.csv", 1, "acc_x", {"unknown column"});
  SetUp();
  ReplaceInFile(mav0_ + "/imu0/data.csv", "1010000000,", "1000000000,");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "imu0/data.csv", 4, "timestamp", {"backwards"});
  SetUp();
  ReplaceInFile(mav0_ + "/cam0/sensor.yaml", "camera_model: pinhole", "camera_model: omni");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "cam0/sensor.yaml", 14, "camera_model",
                   {"'pinhole'"});
  SetUp();
  fs::remove(mav0_ + "/cam0/data/1050000000.png");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "cam0/data.csv", 3, "filename",
                   {"does not exist"});
  ReadOptions no_images;
  no_images.load_images = false;
  EXPECT_TRUE(ReadEurocAsl(root_, no_images).images.empty());
  SetUp();
  ReplaceInFile(mav0_ + "/state_groundtruth_estimate0/data.csv", ",0.161996,", ",0.9,");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "state_groundtruth_estimate0/data.csv", 2,
                   "q_RS_w", {"unit quaternion"});
}

// The plausibility ranges of docs/robustness.md apply to EuRoC folders too.
TEST_F(EurocTest, ImplausibleImuSampleIsDroppedAndImplausibleGroundTruthRejected) {
  ReplaceInFile(mav0_ + "/imu0/data.csv", "1010000000,0.1,", "1010000000,1e300,");
  const Sequence s = ReadEurocAsl(root_);
  EXPECT_EQ(s.dropped_imu_samples, 1u);
  EXPECT_EQ(s.imu.size(), 29u);
  ReplaceInFile(mav0_ + "/state_groundtruth_estimate0/data.csv", "1000000000,0.5,",
                "1000000000,1e300,");
  ExpectInputError([&] { ReadEurocAsl(root_); }, "state_groundtruth_estimate0/data.csv", 2,
                   "p_RS_R_x", {"max_abs_position_m"});
}

// The real EuRoC rows, put back under EuRoC's headers and layout, read the same as the vikd
// sequences made from them.
TEST(EurocReal, RebuiltAslFolderMatchesTheVikdSequence) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/imu.csv");
  VIKD_REQUIRE_SHARED("data/euroc_v1_01_micro/cam0/data.csv");
  const std::string shared = vikd::testing::SharedPath("data");
  const std::string mav0 = vikd::testing::TempDir("euroc_real") + "/mav0";
  Rewrite(shared + "/euroc_v1_02/imu.csv", mav0 + "/imu0/data.csv", kImuHeader, "\r\n");
  WriteFile(mav0 + "/imu0/sensor.yaml", kImuSensor);
  Rewrite(shared + "/euroc_v1_02/groundtruth.csv", mav0 + "/state_groundtruth_estimate0/data.csv",
          kGtHeader);
  Rewrite(shared + "/euroc_v1_01_micro/cam0/data.csv", mav0 + "/cam0/data.csv",
          "#timestamp [ns],filename");
  WriteFile(mav0 + "/cam0/sensor.yaml", kCamSensor);
  // The 95 real images are linked, not copied.
  fs::create_directory_symlink(shared + "/euroc_v1_01_micro/cam0/data", mav0 + "/cam0/data");

  const Sequence asl = ReadEurocAsl(mav0);
  const Sequence v102 = ReadSequence(shared + "/euroc_v1_02");
  const Sequence micro = ReadSequence(shared + "/euroc_v1_01_micro");
  ASSERT_EQ(asl.imu.size(), 16701u);
  ASSERT_EQ(asl.groundtruth.size(), 16702u);
  for (size_t i = 0; i < asl.imu.size(); ++i) {
    ASSERT_EQ(asl.imu[i].t_ns, v102.imu[i].t_ns);
    ASSERT_EQ(asl.imu[i].gyro, v102.imu[i].gyro);
    ASSERT_EQ(asl.imu[i].accel, v102.imu[i].accel);
  }
  for (size_t i = 0; i < asl.groundtruth.size(); ++i) {
    ASSERT_EQ(asl.groundtruth[i].t_ns, v102.groundtruth[i].t_ns);
    ASSERT_EQ(asl.groundtruth[i].p_W, v102.groundtruth[i].p_W);
    ASSERT_EQ(asl.groundtruth[i].q_W.coeffs(), v102.groundtruth[i].q_W.coeffs());
    ASSERT_EQ(asl.groundtruth[i].b_g, v102.groundtruth[i].b_g);
  }
  ASSERT_EQ(asl.images.size(), 95u);
  for (size_t i = 0; i < asl.images.size(); ++i) {
    ASSERT_EQ(asl.images[i].t_ns, micro.images[i].t_ns);
    ASSERT_EQ(fs::path(asl.images[i].image_path).filename(),
              fs::path(micro.images[i].image_path).filename());
  }
  const CameraCalibration& a = asl.calibration.cameras[0];
  const CameraCalibration& b = micro.calibration.cameras[0];
  EXPECT_EQ(a.T_B_C.matrix(), b.T_B_C.matrix());
  EXPECT_EQ(Eigen::Vector4d(a.fx, a.fy, a.cx, a.cy), Eigen::Vector4d(b.fx, b.fy, b.cx, b.cy));
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(asl.calibration.imu.gyroscope_random_walk, v102.calibration.imu.gyroscope_random_walk);
}

}  // namespace
}  // namespace vikd
