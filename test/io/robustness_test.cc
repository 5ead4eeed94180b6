// Bad input that must never reach the estimators (docs/robustness.md): values beyond the
// physically plausible ranges, non-finite values, truncated and empty files. One test per class;
// the classes covered elsewhere are listed in docs/robustness.md with their tests.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/io/sequence.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::vikd::testing::ExpectInputError;
using ::vikd::testing::kDt;
using ::vikd::testing::kT0;
using ::vikd::testing::ReadFile;
using ::vikd::testing::ReplaceInFile;
using ::vikd::testing::WriteFile;

class RobustnessTest : public vikd::testing::MiniSequenceTest {
 protected:
  RobustnessTest() : MiniSequenceTest("robustness") {}
  // The IMU row i of the mini sequence as written (line i + 2).
  static std::string ImuRow(int i) {
    return T(i) + "," + std::to_string(0.01 * i) + ",0.02,-0.03,0.1,0.2,9.81";
  }
};

// ---- IMU samples beyond any sensor's full scale: dropped and counted ----

TEST_F(RobustnessTest, AGyroValueOf1e300IsDroppedAndCounted) {
  // The reported crash: one wx of 1e300 made the preintegration non-finite inside Ceres.
  Replace("imu.csv", ImuRow(7), T(7) + ",1e300,0.02,-0.03,0.1,0.2,9.81");
  const Sequence s = ReadSequence(dir_);
  EXPECT_EQ(s.dropped_imu_samples, 1u);
  ASSERT_EQ(s.imu.size(), 39u);
  EXPECT_EQ(s.imu[6].t_ns, kT0 + 6 * kDt);
  EXPECT_EQ(s.imu[7].t_ns, kT0 + 8 * kDt);  // the sample at T(7) is gone
  for (const ImuSample& sample : s.imu) {
    EXPECT_TRUE(sample.gyro.allFinite() && sample.gyro.cwiseAbs().maxCoeff() < 35.0);
  }
}

TEST_F(RobustnessTest, AnAccelerationBeyond24gIsDroppedAndCounted) {
  Replace("imu.csv", ImuRow(12), T(12) + ",0.12,0.02,-0.03,0.1,-300,9.81");  // −30.6 g on y
  const Sequence s = ReadSequence(dir_);
  EXPECT_EQ(s.dropped_imu_samples, 1u);
  EXPECT_EQ(s.imu.size(), 39u);
  // Just inside the limit (per axis, inclusive) is a measurement and kept.
  SetUp();
  Replace("imu.csv", ImuRow(12), T(12) + ",-35,0.02,-0.03,0.1,235.3,9.81");
  EXPECT_EQ(ReadSequence(dir_).dropped_imu_samples, 0u);
}

TEST_F(RobustnessTest, ManyImplausibleImuSamplesAreAnError) {
  // Two of 40 samples beyond the range: more than max(1, 1% of 40): wrong units or a broken
  // sensor, not an isolated outlier. The error names the first one.
  Replace("imu.csv", ImuRow(5), T(5) + ",0.05,0.02,-0.03,0.1,0.2,1e300");
  Replace("imu.csv", ImuRow(9), T(9) + ",0.09,40,-0.03,0.1,0.2,9.81");
  ExpectError("imu.csv", 7, "az",
              {"2 of 40 IMU samples are beyond the plausible ranges", "max_dropped_imu_fraction",
               "imu.csv:7: field 'az': dropped this IMU sample", "got 1e+300"});
  // A larger fraction allows them.
  ReadOptions lax;
  lax.ranges.max_dropped_imu_fraction = 0.1;
  EXPECT_EQ(ReadSequence(dir_, lax).dropped_imu_samples, 2u);
}

TEST_F(RobustnessTest, ADroppedSampleStillCountsForTheGapCheck) {
  // Dropping T(20) leaves a 5 ms gap between T(19) (line 21) and T(21) (line 23).
  Replace("imu.csv", ImuRow(20), T(20) + ",50,0.02,-0.03,0.1,0.2,9.81");
  ReadOptions options;
  options.max_imu_gap_s = 0.004;
  ExpectError("imu.csv", 23, "t_ns", {"IMU gap of 0.005 s", "(line 21)"}, options);
}

TEST_F(RobustnessTest, RangesCanBeWidenedForOtherSensors) {
  Replace("imu.csv", ImuRow(3), T(3) + ",40,0.02,-0.03,0.1,0.2,9.81");
  ReadOptions options;
  options.ranges.max_abs_gyro_rad_s = 70.0;  // a ±4000 deg/s gyro
  const Sequence s = ReadSequence(dir_, options);
  EXPECT_EQ(s.dropped_imu_samples, 0u);
  EXPECT_EQ(s.imu[3].gyro.x(), 40.0);
}

TEST_F(RobustnessTest, SingleFileImuReaderReportsTheDropCount) {
  Replace("imu.csv", ImuRow(2), T(2) + ",0.02,-1e300,-0.03,0.1,0.2,9.81");
  size_t dropped = 0;
  EXPECT_EQ(ReadImuCsv(File("imu.csv"), {}, &dropped).size(), 39u);
  EXPECT_EQ(dropped, 1u);
}

// ---- other values beyond their ranges: errors naming file, line and field ----

TEST_F(RobustnessTest, ImplausibleJointValuesAreErrors) {
  // The q_ columns hold 0.55, 0.54, ..., 0.50 (R_KFE first); line 2 is the first row.
  Replace("joints.csv", ",0.550000,", ",100,");
  ExpectError("joints.csv", 2, "q_R_KFE", {"expected |value| <= 12.56", "max_abs_joint_position"});
  SetUp();
  Replace("joints.csv", ",0.100000,", ",1e300,");  // dq_L_HFE
  ExpectError("joints.csv", 2, "dq_L_HFE", {"max_abs_joint_velocity", "got 1e+300"});
  SetUp();
  Replace("joints.csv", ",0.100000,", ",nan,");
  ExpectError("joints.csv", 2, "dq_L_HFE", {"expected a finite number, got 'nan'"});
}

TEST_F(RobustnessTest, ImplausibleJointTorquesAreErrors) {
  std::string joints = "#t_ns,q_L_HAA,q_L_HFE,q_L_KFE,q_R_HAA,q_R_HFE,q_R_KFE";
  for (const char* j : vikd::testing::kLegJoints) joints += std::string(",tau_") + j;
  joints += "\n" + T(0) + ",0,0,0,0,0,0,1,2,3,4,5,6\n" + T(4) + ",0,0,0,0,0,0,1,2,3,4,5,2e4\n";
  WriteFile(File("joints.csv"), joints);
  ExpectError("joints.csv", 3, "tau_R_KFE", {"max_abs_joint_torque", "got 20000"});
}

TEST_F(RobustnessTest, ImplausibleContactForcesAreErrors) {
  Replace("calibration.yaml", "contacts: {type: probability, threshold: 0.5}",
          "contacts: {type: force, threshold_n: 50, hysteresis_n: 20}");
  Replace("contacts.csv", T(4) + ",0.9,0.1", T(4) + ",1e300,0.1");
  ExpectError("contacts.csv", 3, "L_FOOT", {"max_abs_contact_force_n", "got 1e+300"});
}

TEST_F(RobustnessTest, ImplausibleGroundTruthValuesAreErrors) {
  Replace("groundtruth.csv", T(4) + ",1,0.010000,0.5", T(4) + ",1,1e300,0.5");
  ExpectError("groundtruth.csv", 3, "py", {"max_abs_position_m"});
  SetUp();
  Replace("groundtruth.csv", ",0.1,0,0\n", ",-1e3,0,0\n");
  ExpectError("groundtruth.csv", 2, "vx", {"max_abs_velocity_m_s", "got -1000"});
  SetUp();
  WriteFile(File("groundtruth.csv"), "#t_ns,px,py,pz,qw,qx,qy,qz,bgx,bgy,bgz,bax,bay,baz\n" + T(0) +
                                         ",0,0,0,1,0,0,0,0.01,0,0,0,0,0.2\n" + T(4) +
                                         ",0,0,0,1,0,0,0,0.01,0,50,0,0,0.2\n");
  ExpectError("groundtruth.csv", 3, "bgz", {"max_abs_gyro_rad_s", "got 50"});
}

TEST_F(RobustnessTest, InvalidRangesAreRejected) {
  ReadOptions options;
  options.ranges.max_abs_accel_m_s2 = std::nan("");
  ExpectError("ReadOptions", 0, "", {"ranges.max_abs_accel_m_s2 must be finite and > 0"}, options);
  options = ReadOptions();
  options.ranges.max_dropped_imu_fraction = 2.0;
  ExpectError("ReadOptions", 0, "", {"max_dropped_imu_fraction must be in [0, 1]"}, options);
}

// ---- truncated and empty files ----

TEST_F(RobustnessTest, ATruncatedLastLineIsRejected) {
  // A recording cut off mid-row: the last line lacks cells (and its newline).
  std::string text = ReadFile(File("imu.csv"));
  text.erase(text.rfind(",0.1,0.2,9.81\n"));
  WriteFile(File("imu.csv"), text);
  ExpectError("imu.csv", 41, "", {"expected 7 comma-separated cells", "got 4"});
}

TEST_F(RobustnessTest, EmptyFilesAreRejectedAndHeaderOnlyOptionalFilesAreEmpty) {
  WriteFile(File("imu.csv"), "");
  ExpectError("imu.csv", 1, "", {"empty file"});
  SetUp();
  WriteFile(File("joints.csv"), "");
  ExpectError("joints.csv", 1, "", {"empty file"});
  // A header without rows: for imu.csv too few samples, for an optional file an empty stream
  // (the same as an absent file).
  SetUp();
  WriteFile(File("imu.csv"), "#t_ns,wx,wy,wz,ax,ay,az\n");
  ExpectError("imu.csv", 0, "", {"at least 2 IMU samples, got 0"});
  SetUp();
  std::string joints = ReadFile(File("joints.csv"));
  WriteFile(File("joints.csv"), joints.substr(0, joints.find('\n') + 1));
  const Sequence s = ReadSequence(dir_);
  EXPECT_FALSE(s.HasJoints());
  EXPECT_EQ(s.joints.names.size(), 6u);
}

// ---- found in the review for the fuzz targets (fuzz/imu_csv, fuzz/csv_reader) ----

TEST_F(RobustnessTest, AnImuGapTooLargeForInt64IsStillAGap) {
  // 1.8e19 ns between two samples overflows int64: the gap used to wrap to a negative number,
  // pass the check, and reach the estimators as a span of -4e8 s.
  WriteFile(File("imu.csv"),
            "#t_ns,wx,wy,wz,ax,ay,az\n"
            "-9000000000000000000,0,0,0,0,0,9.81\n"
            "9000000000000000000,0,0,0,0,0,9.81\n");
  ExpectError("imu.csv", 3, "t_ns", {"IMU gap of 1.8e+10 s", "max_imu_gap_s"});
}

TEST_F(RobustnessTest, TextAfterAnUnderflowingNumberIsRejected) {
  Replace("imu.csv", ImuRow(3), T(3) + ",1e-400abc,0.02,-0.03,0.1,0.2,9.81");
  ExpectError("imu.csv", 5, "wx", {"expected a finite number, got '1e-400abc'"});
}

// The shipped and shared real sequences lie within the default ranges.
TEST(RobustnessRealData, ShippedAndSharedSequencesDropNothing) {
  const std::string sample = std::string(VIKD_SOURCE_DIR) + "/data/sequences/slippery_30s";
  ASSERT_TRUE(fs::is_directory(sample)) << sample;
  EXPECT_EQ(ReadSequence(sample).dropped_imu_samples, 0u);
  for (const char* name : {"euroc_v1_02", "icub_walking"}) {
    const std::string dir = vikd::testing::SharedPath(std::string("data/") + name);
    if (!fs::is_directory(dir)) {
      std::cout << "[  SKIPPED ] " << dir << " is absent\n";
      continue;
    }
    ReadOptions options;
    options.load_images = false;
    EXPECT_EQ(ReadSequence(dir, options).dropped_imu_samples, 0u) << name;
  }
}

}  // namespace
}  // namespace vikd
