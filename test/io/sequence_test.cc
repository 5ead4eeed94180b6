#include "vikd/io/sequence.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::vikd::testing::ExpectInputError;
using ::vikd::testing::kDt;
using ::vikd::testing::kT0;
using ::vikd::testing::ReadFile;
using ::vikd::testing::ReplaceInFile;
using ::vikd::testing::WriteFile;

class SequenceTest : public vikd::testing::MiniSequenceTest {
 protected:
  SequenceTest() : MiniSequenceTest("sequence") {}
};

TEST_F(SequenceTest, ReadsTheMiniSequence) {
  const Sequence s = ReadSequence(dir_);
  EXPECT_EQ(s.dir, fs::path(dir_).lexically_normal().string());
  EXPECT_EQ(s.info.name, "mini");
  EXPECT_EQ(s.info.description, "a small test sequence");
  EXPECT_EQ(s.info.duration_s, 0.1);
  EXPECT_EQ(s.info.tags, (std::vector<std::string>{"test", "flat"}));
  ASSERT_EQ(s.imu.size(), 40u);
  EXPECT_EQ(s.imu[3].t_ns, kT0 + 3 * kDt);
  EXPECT_EQ(s.imu[3].gyro, Eigen::Vector3d(0.03, 0.02, -0.03));
  EXPECT_EQ(s.imu[3].accel, Eigen::Vector3d(0.1, 0.2, 9.81));
  // Joint names follow the order of the q_ columns (R_KFE first in the file).
  ASSERT_EQ(s.joints.names.size(), 6u);
  EXPECT_EQ(s.joints.names[0], "R_KFE");
  EXPECT_EQ(s.joints.IndexOf("L_HAA"), 5);
  EXPECT_EQ(s.joints.IndexOf("arm_joint"), -1);
  EXPECT_TRUE(s.joints.has_velocity);
  EXPECT_FALSE(s.joints.has_torque);
  ASSERT_EQ(s.joints.samples.size(), 10u);
  EXPECT_EQ(s.joints.samples[0].q[s.joints.IndexOf("L_HAA")], 0.5);
  EXPECT_EQ(s.joints.samples[0].dq[s.joints.IndexOf("L_HAA")], 0.0);
  EXPECT_EQ(s.joints.samples[0].dq[s.joints.IndexOf("R_KFE")], 0.5);
  EXPECT_TRUE(s.joints.samples[0].tau.size() == 0);
  EXPECT_EQ(s.contacts.feet, (std::vector<std::string>{"L_FOOT", "R_FOOT"}));
  EXPECT_EQ(s.contacts.samples[2].values, Eigen::Vector2d(0.9, 0.1));
  ASSERT_EQ(s.groundtruth.size(), 10u);
  EXPECT_TRUE(s.groundtruth[0].has_velocity);
  EXPECT_FALSE(s.groundtruth[0].has_biases);
  EXPECT_EQ(s.groundtruth[1].p_W, Eigen::Vector3d(1, 0.01, 0.5));
  ASSERT_EQ(s.features.size(), 3u);
  EXPECT_EQ(s.features[1].track_id, 2);
  EXPECT_EQ(s.features[2].uv, Eigen::Vector2d(101.5, 201.25));
  ASSERT_EQ(s.images.size(), 3u);
  EXPECT_EQ(s.images[1].t_ns, kT0 + 20 * kDt);
  EXPECT_TRUE(fs::is_regular_file(s.images[1].image_path)) << s.images[1].image_path;
  EXPECT_TRUE(s.terrain.empty());
  EXPECT_TRUE(s.events.empty());
  EXPECT_TRUE(s.HasJoints() && s.HasContacts() && s.HasFeatures() && s.HasGroundTruth());
}

// ---- missing files ----

TEST_F(SequenceTest, MissingFiles) {
  ExpectInputError([&] { ReadSequence(dir_ + "/nope"); }, "/nope", 0, "", {"does not exist"});
  fs::remove(File("imu.csv"));
  ExpectError("imu.csv", 0, "", {"does not exist"});
  SetUp();
  fs::remove(File("sequence.yaml"));
  ExpectError("sequence.yaml", 0, "", {"does not exist"});
  SetUp();
  fs::remove(File("calibration.yaml"));
  ExpectError("calibration.yaml", 0, "", {"does not exist"});
  SetUp();
  fs::remove(File("cam0/data/" + T(20) + ".png"));
  ExpectError("cam0/data.csv", 3, "filename", {"image file does not exist"});
  // Without image loading the missing image is not looked at.
  ReadOptions no_images;
  no_images.load_images = false;
  EXPECT_TRUE(ReadSequence(dir_, no_images).images.empty());
  // Optional files may be absent.
  SetUp();
  for (const char* name :
       {"joints.csv", "contacts.csv", "groundtruth.csv", "features.csv", "cam0/data.csv"}) {
    fs::remove(File(name));
  }
  const Sequence s = ReadSequence(dir_);
  EXPECT_FALSE(s.HasJoints() || s.HasContacts() || s.HasGroundTruth() || s.HasFeatures());
  EXPECT_TRUE(s.images.empty());
}

// ---- headers ----

TEST_F(SequenceTest, BadOrMissingHeaders) {
  Replace("imu.csv", "#t_ns,", "t_ns,");
  ExpectError("imu.csv", 1, "", {"header line starting with '#'"});
  SetUp();
  Replace("imu.csv", "#t_ns,wx", "#t_ns,wq");
  ExpectError("imu.csv", 1, "wq", {"unknown column", "#t_ns,wx,wy,wz,ax,ay,az"});
  SetUp();
  Replace("imu.csv", ",az\n", "\n");
  ExpectError("imu.csv", 1, "az", {"missing column", "#t_ns,wx,wy,wz,ax,ay,az"});
  SetUp();
  Replace("groundtruth.csv", ",vx,vy,vz", ",vx,vy,tau");
  ExpectError("groundtruth.csv", 1, "tau", {"unknown column"});
  SetUp();
  Replace("joints.csv", "#t_ns,", "#time,");
  ExpectError("joints.csv", 1, "time", {"first column must be 't_ns'"});
  SetUp();
  Replace("joints.csv", ",dq_L_HAA", ",velocity_L_HAA");
  ExpectError("joints.csv", 1, "velocity_L_HAA", {"q_<joint>, dq_<joint> or tau_<joint>"});
  SetUp();
  Replace("contacts.csv", "#t_ns,L_FOOT,R_FOOT", "#t_ns,L_FOOT,L_FOOT");
  ExpectError("contacts.csv", 1, "L_FOOT", {"twice"});
  SetUp();
  WriteFile(File("imu.csv"), "");
  ExpectError("imu.csv", 1, "", {"empty file"});
}

TEST_F(SequenceTest, GroundTruthColumnGroupsAreAllOrNone) {
  WriteFile(File("groundtruth.csv"),
            "#t_ns,px,py,pz,qw,qx,qy,qz,vx,vy\n" + T(0) + ",0,0,0,1,0,0,0,0,0\n");
  ExpectError("groundtruth.csv", 1, "vz", {"together or not at all"});
}

// ---- rows ----

TEST_F(SequenceTest, WrongColumnCountOnARow) {
  Replace("imu.csv", T(5) + ",0.050000,0.02,-0.03,0.1,0.2,9.81", T(5) + ",0.05,0.02,-0.03,0.1,0.2");
  ExpectError("imu.csv", 7, "", {"expected 7 comma-separated cells", "got 6"});
  SetUp();
  Replace("contacts.csv", T(8) + ",0.9,0.1", T(8) + ",0.9,0.1,0.5");
  ExpectError("contacts.csv", 4, "", {"expected 3", "got 4"});
}

TEST_F(SequenceTest, NonNumericCells) {
  Replace("imu.csv", T(2) + ",0.020000,0.02,-0.03,0.1", T(2) + ",0.020000,0.02,-0.03,abc");
  ExpectError("imu.csv", 4, "ax", {"imu.csv:4: field 'ax': expected a finite number, got 'abc'"});
  SetUp();
  Replace("imu.csv", T(2) + ",", "12.5e3,");
  ExpectError("imu.csv", 4, "t_ns", {"expected an integer", "'12.5e3'"});
  SetUp();
  Replace("joints.csv", ",0.100000,", ",0.1.0,");
  ExpectError("joints.csv", 2, "dq_L_HFE", {"got '0.1.0'"});
  SetUp();
  Replace("features.csv", ",0,2,", ",zero,2,");
  ExpectError("features.csv", 3, "camera_id", {"expected an integer"});
  SetUp();
  Replace("imu.csv", T(2) + ",0.020000,0.02", T(2) + ",,0.02");
  ExpectError("imu.csv", 4, "wx", {"got an empty cell"});
}

TEST_F(SequenceTest, NanAndInfAreRejected) {
  for (const std::string bad : {"nan", "NaN", "inf", "-inf", "1e999"}) {
    SetUp();
    Replace("imu.csv", T(9) + ",0.090000,0.02,-0.03,0.1,0.2,9.81",
            T(9) + ",0.09,0.02,-0.03,0.1,0.2," + bad);
    ExpectError("imu.csv", 11, "az", {"expected a finite number, got '" + bad + "'"});
  }
  SetUp();
  Replace("groundtruth.csv", ",0.5,1,0,0,0,", ",0.5,1,0,nan,0,");
  ExpectError("groundtruth.csv", 2, "qy", {"finite"});
  SetUp();
  Replace("contacts.csv", ",0.9,0.1\n", ",inf,0.1\n");
  ExpectError("contacts.csv", 2, "L_FOOT", {"finite"});
}

TEST_F(SequenceTest, TimestampsThatGoBackwardsOrRepeat) {
  Replace("imu.csv", T(4) + ",", T(2) + ",");
  ExpectError("imu.csv", 6, "t_ns", {"go backwards", "line 5"});
  SetUp();
  Replace("imu.csv", T(4) + ",", T(3) + ",");
  ExpectError("imu.csv", 6, "t_ns", {"repeats", "duplicate"});
  SetUp();
  Replace("joints.csv", T(8) + ",", T(4) + ",");
  ExpectError("joints.csv", 4, "t_ns", {"repeats"});
  SetUp();
  Replace("contacts.csv", T(8) + ",", T(0) + ",");
  ExpectError("contacts.csv", 4, "t_ns", {"backwards"});
  SetUp();
  Replace("groundtruth.csv", T(4) + ",", T(0) + ",");
  ExpectError("groundtruth.csv", 3, "t_ns", {"repeats"});
  SetUp();
  Replace("cam0/data.csv", T(40) + ",", T(0) + ",");
  ExpectError("cam0/data.csv", 4, "t_ns", {"backwards"});
  // Features may repeat a timestamp (several tracks per image), not go backwards.
  SetUp();
  Replace("features.csv", T(20) + ",0,1,", T(0) + ",0,3,");
  EXPECT_EQ(ReadSequence(dir_).features.size(), 3u);
  Replace("features.csv", T(0) + ",0,3,", T(0) + ",0,1,");
  ExpectError("features.csv", 4, "track_id", {"observed twice", "duplicate"});
}

TEST_F(SequenceTest, CrlfAndTrailingEmptyLinesAreAccepted) {
  for (const char* name : {"imu.csv", "joints.csv", "contacts.csv", "groundtruth.csv"}) {
    std::string text = ReadFile(File(name));
    std::string crlf;
    for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    WriteFile(File(name), crlf + "\r\n\n  \n");
  }
  const Sequence s = ReadSequence(dir_);
  EXPECT_EQ(s.imu.size(), 40u);
  EXPECT_EQ(s.imu[39].accel.z(), 9.81);
  EXPECT_EQ(s.joints.samples.size(), 10u);
  EXPECT_EQ(s.joints.names.back(), "L_HAA");  // no '\r' in the last column name
  EXPECT_EQ(s.groundtruth.size(), 10u);
}

TEST_F(SequenceTest, EmptyLineInsideTheDataIsRejected) {
  Replace("imu.csv", "\n" + T(7) + ",", "\n\n" + T(7) + ",");
  ExpectError("imu.csv", 9, "", {"empty line inside the data"});
}

// ---- URDF names ----

TEST_F(SequenceTest, UnknownJointIsRejected) {
  Replace("joints.csv", ",dq_L_HAA", ",dq_L_HAX");
  Replace("joints.csv", ",q_L_HAA", ",q_L_HAX");
  ExpectError("joints.csv", 1, "q_L_HAX", {"unknown joint", "L_HAX", "mini.urdf"});
  ReadOptions lax;
  lax.check_urdf_names = false;
  EXPECT_EQ(ReadSequence(dir_, lax).joints.names.back(), "L_HAX");
}

TEST_F(SequenceTest, MissingChainJointIsRejectedButOtherJointsMayBeAbsentOrPresent) {
  // Drop L_KFE (a chain joint) from q_ and dq_.
  std::string text = ReadFile(File("joints.csv"));
  std::vector<std::string> lines;
  for (size_t b = 0, e; b < text.size(); b = e + 1) {
    e = text.find('\n', b);
    lines.push_back(text.substr(b, e - b));
  }
  const auto drop = [](const std::string& line, std::vector<int> columns) {
    std::vector<std::string> cells;
    for (size_t b = 0, e;; b = e + 1) {
      e = line.find(',', b);
      cells.push_back(line.substr(b, e == std::string::npos ? e : e - b));
      if (e == std::string::npos) break;
    }
    std::string out;
    for (size_t i = 0; i < cells.size(); ++i) {
      if (std::find(columns.begin(), columns.end(), static_cast<int>(i)) != columns.end()) {
        continue;
      }
      out += (out.empty() ? "" : ",") + cells[i];
    }
    return out;
  };
  // Header: t_ns, dq_L_HAA, dq_L_HFE, dq_L_KFE(3), ..., q_R_KFE(7), q_R_HFE, q_R_HAA, q_L_KFE(10)
  std::string broken;
  for (const std::string& line : lines) broken += drop(line, {3, 10}) + "\n";
  WriteFile(File("joints.csv"), broken);
  ExpectError("joints.csv", 1, "q_L_KFE", {"missing column", "chain"});
  // arm_joint is in the URDF but on no leg chain: allowed as an extra column.
  SetUp();
  Replace("joints.csv", "#t_ns,", "#t_ns,q_arm_joint,dq_arm_joint,");
  std::string text2 = ReadFile(File("joints.csv"));
  std::string fixed;
  bool header = true;
  for (size_t b = 0, e; b < text2.size(); b = e + 1) {
    e = text2.find('\n', b);
    std::string line = text2.substr(b, e - b);
    if (!header && !line.empty()) {
      const size_t comma = line.find(',');
      line = line.substr(0, comma) + ",0.25,0.5" + line.substr(comma);
    }
    header = false;
    fixed += line + "\n";
  }
  WriteFile(File("joints.csv"), fixed);
  const Sequence s = ReadSequence(dir_);
  ASSERT_EQ(s.joints.names.size(), 7u);
  EXPECT_EQ(s.joints.names[0], "arm_joint");
  EXPECT_EQ(s.joints.samples[3].q[0], 0.25);
}

TEST_F(SequenceTest, JointGroupsMustNameTheSameJoints) {
  Replace("joints.csv", ",dq_L_HAA", ",dq_R_XXX");
  ExpectError("joints.csv", 1, "dq_R_XXX", {"without a matching 'q_R_XXX'"});
}

TEST_F(SequenceTest, TorqueColumnsAndNoVelocity) {
  std::string joints =
      "#t_ns,q_L_HAA,q_L_HFE,q_L_KFE,q_R_HAA,q_R_HFE,q_R_KFE,tau_L_HAA,"
      "tau_L_HFE,tau_L_KFE,tau_R_HAA,tau_R_HFE,tau_R_KFE\n";
  joints += T(0) + ",1,2,3,4,5,6,-1,-2,-3,-4,-5,-6\n";
  WriteFile(File("joints.csv"), joints);
  const Sequence s = ReadSequence(dir_);
  EXPECT_FALSE(s.joints.has_velocity);
  EXPECT_TRUE(s.joints.has_torque);
  EXPECT_EQ(s.joints.samples[0].dq.size(), 0);
  EXPECT_EQ(s.joints.samples[0].tau[2], -3.0);
  Replace("joints.csv", ",tau_R_KFE", ",tau_R_KFX");
  ExpectError("joints.csv", 1, "tau_R_KFX", {"matching"});
}

TEST_F(SequenceTest, UnknownOrMissingFootIsRejected) {
  Replace("contacts.csv", "#t_ns,L_FOOT,R_FOOT", "#t_ns,L_FOOT,RR_FOOT");
  ExpectError("contacts.csv", 1, "RR_FOOT", {"unknown foot", "L_FOOT, R_FOOT"});
  SetUp();
  WriteFile(File("contacts.csv"), "#t_ns,L_FOOT\n" + T(0) + ",0.5\n");
  ExpectError("contacts.csv", 1, "R_FOOT", {"every configured foot"});
}

TEST_F(SequenceTest, ContactValues) {
  Replace("contacts.csv", T(4) + ",0.9,0.1", T(4) + ",1.2,0.1");
  ExpectError("contacts.csv", 3, "L_FOOT", {"probability in [0, 1]", "1.2"});
  SetUp();
  Replace("contacts.csv", T(4) + ",0.9,0.1", T(4) + ",0.9,-0.01");
  ExpectError("contacts.csv", 3, "R_FOOT", {"probability in [0, 1]"});
  // Force contacts: any finite value, negative included (estimated forces are noisy near 0).
  SetUp();
  Replace("calibration.yaml", "contacts: {type: probability, threshold: 0.5}",
          "contacts: {type: force, threshold_n: 50, hysteresis_n: 20}");
  Replace("contacts.csv", T(4) + ",0.9,0.1", T(4) + ",312.5,-1.75");
  const Sequence s = ReadSequence(dir_);
  EXPECT_EQ(s.contacts.samples[1].values, Eigen::Vector2d(312.5, -1.75));
}

TEST_F(SequenceTest, FeaturesMustUseConfiguredCamerasInsideTheImage) {
  Replace("features.csv", ",0,2,300,100", ",1,2,300,100");
  ExpectError("features.csv", 3, "camera_id", {"unknown camera"});
  SetUp();
  Replace("features.csv", ",0,2,300,100", ",0,2,300,700");
  ExpectError("features.csv", 3, "u", {"inside the 640x480 image"});
}

// ---- IMU gaps ----

TEST_F(SequenceTest, ImuGapsLongerThanTheLimitAreRejected) {
  // Remove rows 10..29: a gap of 21 * 2.5 ms = 52.5 ms after line 11.
  std::string text = ReadFile(File("imu.csv"));
  const size_t b = text.find("\n" + T(10) + ",") + 1;
  const size_t e = text.find("\n" + T(30) + ",") + 1;
  text.erase(b, e - b);
  WriteFile(File("imu.csv"), text);
  ReadOptions options;
  options.max_imu_gap_s = 0.05;
  ExpectError("imu.csv", 12, "t_ns", {"IMU gap of 0.05", "line 11", "max_imu_gap_s = 0.05"},
              options);
  options.max_imu_gap_s = 0.06;
  EXPECT_EQ(ReadSequence(dir_, options).imu.size(), 20u);
  options.max_imu_gap_s = -1.0;
  ExpectError("ReadOptions", 0, "", {"max_imu_gap_s"}, options);
}

TEST_F(SequenceTest, TooFewImuSamples) {
  WriteFile(File("imu.csv"), "#t_ns,wx,wy,wz,ax,ay,az\n" + T(0) + ",0,0,0,0,0,9.81\n");
  ExpectError("imu.csv", 0, "", {"at least 2 IMU samples, got 1"});
}

// ---- ground-truth quaternions ----

TEST_F(SequenceTest, QuaternionNormTolerance) {
  // Slightly off (|q| = 1.0005): normalized.
  Replace("groundtruth.csv", T(4) + ",1,0.010000,0.5,1,0,0,0", T(4) + ",1,0.01,0.5,1.0005,0,0,0");
  Sequence s = ReadSequence(dir_);
  EXPECT_NEAR(s.groundtruth[1].q_W.w(), 1.0, 1e-15);
  EXPECT_NEAR(s.groundtruth[1].q_W.norm(), 1.0, 1e-15);
  // Far off (|q| = 0.5): rejected.
  Replace("groundtruth.csv", T(4) + ",1,0.01,0.5,1.0005,0,0,0", T(4) + ",1,0.01,0.5,0.5,0,0,0");
  ExpectError("groundtruth.csv", 3, "qw", {"unit quaternion", "|q| = 0.5"});
  Replace("groundtruth.csv", T(4) + ",1,0.01,0.5,0.5,0,0,0", T(4) + ",1,0.01,0.5,0,0,0,0");
  ExpectError("groundtruth.csv", 3, "qw", {"|q| = 0"});
}

// ---- sequence.yaml ----

TEST_F(SequenceTest, SequenceYamlFields) {
  Replace("sequence.yaml", "name: mini\n", "");
  ExpectError("sequence.yaml", 1, "name", {"required field is missing"});
  SetUp();
  Replace("sequence.yaml", "duration_s: 0.1", "duration_s: -3");
  ExpectError("sequence.yaml", 3, "duration_s", {">= 0"});
  SetUp();
  Replace("sequence.yaml", "tags: [test, flat]", "tags: [test, flat");
  ExpectError("sequence.yaml", -1, "", {"malformed YAML"});
  // A calibration in another place is found relative to the sequence folder.
  SetUp();
  fs::create_directories(File("calib"));
  fs::rename(File("calibration.yaml"), File("calib/robot.yaml"));
  Replace("calib/robot.yaml", "urdf: robot/mini.urdf", "urdf: ../robot/mini.urdf");
  Replace("sequence.yaml", "calibration: calibration.yaml", "calibration: calib/robot.yaml");
  EXPECT_EQ(ReadSequence(dir_).calibration.path,
            fs::path(File("calib/robot.yaml")).lexically_normal().string());
}

TEST_F(SequenceTest, JointsWithoutRobotAreRejected) {
  WriteFile(File("calibration.yaml"),
            "imu:\n  T_B_I: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n  rate_hz: 400\n"
            "  gyroscope_noise_density: 1\n  gyroscope_random_walk: 1\n"
            "  accelerometer_noise_density: 1\n  accelerometer_random_walk: 1\n"
            "cameras:\n  - {id: 0, model: pinhole-radtan, resolution: [640, 480], "
            "intrinsics: [400, 400, 320, 240], T_B_C: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}\n");
  ExpectError("joints.csv", 0, "", {"robot section"});
  fs::remove(File("joints.csv"));
  ExpectError("contacts.csv", 0, "", {"robot section"});
  fs::remove(File("contacts.csv"));
  EXPECT_EQ(ReadSequence(dir_).imu.size(), 40u);
}

// ---- simulator outputs ----

TEST_F(SequenceTest, TerrainAndEvents) {
  WriteFile(File("terrain.csv"), "#t_start_ns,t_end_ns,terrain\n" + T(0) + "," + T(10) +
                                     ",rigid\n" + T(10) + "," + T(40) + ",slippery\n");
  WriteFile(File("events.csv"), "#t_start_ns,t_end_ns,foot,type,magnitude\n" + T(2) + "," + T(6) +
                                    ",L_FOOT,slip,0.3\n" + T(5) + "," + T(9) +
                                    ",R_FOOT,sink,0.02\n" + T(8) + "," + T(12) +
                                    ",all,board_slip,0.2\n");
  const Sequence s = ReadSequence(dir_);
  ASSERT_EQ(s.terrain.size(), 2u);
  EXPECT_EQ(s.terrain[1].terrain, "slippery");
  EXPECT_EQ(s.terrain[1].t_end_ns, kT0 + 40 * kDt);
  ASSERT_EQ(s.events.size(), 3u);
  EXPECT_EQ(s.events[1].foot, "R_FOOT");
  EXPECT_EQ(s.events[1].type, "sink");
  EXPECT_EQ(s.events[1].magnitude, 0.02);
  EXPECT_EQ(s.events[2].foot, "all");
  EXPECT_EQ(s.events[2].type, "board_slip");
  // A board slip moves every foot ("all"), and only a board slip does.
  Replace("events.csv", "all,board_slip", "L_FOOT,board_slip");
  ExpectError("events.csv", 4, "foot", {"'all' exactly for type board_slip"});
  Replace("events.csv", "L_FOOT,board_slip", "all,slip");
  ExpectError("events.csv", 4, "foot", {"'all' exactly for type board_slip"});
  Replace("events.csv", "all,slip", "all,board_slip");
  Replace("events.csv", "R_FOOT,sink", "R_FOOT,jump");
  ExpectError("events.csv", 3, "type", {"'slip', 'sink' or 'board_slip'"});
  Replace("events.csv", "R_FOOT,jump", "X_FOOT,sink");
  ExpectError("events.csv", 3, "foot", {"unknown foot"});
  Replace("events.csv", "X_FOOT,sink,0.02", "R_FOOT,sink,-0.02");
  ExpectError("events.csv", 3, "magnitude", {">= 0"});
  Replace("terrain.csv", T(10) + "," + T(40), T(10) + "," + T(10));
  ExpectError("terrain.csv", 3, "t_end_ns", {"t_end_ns > t_start_ns"});
}

// ---- round trips ----

Sequence RandomSequence(const std::string& image_dir) {
  std::mt19937 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Sequence s;
  s.info.name = "round trip";
  s.info.description = "line one\nline \"two\", with: punctuation";
  s.info.duration_s = 1.0 / 3.0;
  s.info.tags = {"sim", "slippery"};
  s.calibration.imu.T_B_I.linear() = so3::Exp(Eigen::Vector3d(0.3, -0.1, 2.0));
  s.calibration.imu.T_B_I.translation() << n(rng), n(rng), n(rng);
  s.calibration.imu.rate_hz = 400;
  CameraCalibration cam;
  cam.id = 2;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 400.0 + n(rng);
  cam.cx = 320.0 + n(rng);
  cam.cy = 240.0 + n(rng);
  cam.T_B_C.translation() << n(rng), n(rng), n(rng);
  s.calibration.cameras.push_back(cam);
  s.calibration.has_groundtruth = true;
  s.calibration.groundtruth.frame = "imu";
  s.calibration.T_B_G = s.calibration.imu.T_B_I;
  for (int i = 0; i < 500; ++i) {
    ImuSample m;
    m.t_ns = kT0 + i * kDt + (i % 3);
    m.gyro << n(rng), n(rng), 1e-300 * n(rng);
    m.accel << n(rng), n(rng), 9.81 + n(rng);
    s.imu.push_back(m);
  }
  for (int i = 0; i < 50; ++i) {
    GroundTruthState g;
    g.t_ns = kT0 + i * 10 * kDt;
    g.p_W << n(rng), n(rng), n(rng);
    g.q_W = Eigen::Quaterniond(so3::Exp(Eigen::Vector3d(n(rng), n(rng), n(rng))));
    g.has_velocity = g.has_biases = true;
    g.v_W << n(rng), n(rng), n(rng);
    g.b_g << n(rng), n(rng), n(rng);
    g.b_a << n(rng), n(rng), n(rng);
    s.groundtruth.push_back(g);
  }
  for (int i = 0; i < 30; ++i) {
    for (int track = 0; track < 4; ++track) {
      FeatureObservation f;
      f.t_ns = kT0 + i * 20 * kDt;
      f.camera_id = 2;
      f.track_id = 1000000000000LL + track;
      f.uv << 640.0 * u(rng), 480.0 * u(rng);
      s.features.push_back(f);
    }
  }
  for (int i = 0; i < 3; ++i) {
    CameraFrame f;
    f.t_ns = kT0 + i * 20 * kDt;
    f.camera_id = 2;
    f.image_path = image_dir + "/img" + std::to_string(i) + ".png";
    WriteFile(f.image_path, "pixels " + std::to_string(i));
    s.images.push_back(f);
  }
  s.terrain = {{kT0, kT0 + 100 * kDt, "rigid"}, {kT0 + 100 * kDt, kT0 + 500 * kDt, "soft"}};
  return s;
}

void ExpectSameStreams(const Sequence& a, const Sequence& b) {
  EXPECT_EQ(a.info.name, b.info.name);
  EXPECT_EQ(a.info.description, b.info.description);
  EXPECT_EQ(a.info.duration_s, b.info.duration_s);
  EXPECT_EQ(a.info.tags, b.info.tags);
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    ASSERT_EQ(a.imu[i].t_ns, b.imu[i].t_ns);
    ASSERT_EQ(a.imu[i].gyro, b.imu[i].gyro);
    ASSERT_EQ(a.imu[i].accel, b.imu[i].accel);
  }
  ASSERT_EQ(a.groundtruth.size(), b.groundtruth.size());
  for (size_t i = 0; i < a.groundtruth.size(); ++i) {
    const GroundTruthState& x = a.groundtruth[i];
    const GroundTruthState& y = b.groundtruth[i];
    ASSERT_EQ(x.t_ns, y.t_ns);
    ASSERT_EQ(x.p_W, y.p_W);
    ASSERT_EQ(x.q_W.coeffs(), y.q_W.coeffs());
    ASSERT_EQ(x.has_velocity, y.has_velocity);
    ASSERT_EQ(x.v_W, y.v_W);
    ASSERT_EQ(x.has_biases, y.has_biases);
    ASSERT_EQ(x.b_g, y.b_g);
    ASSERT_EQ(x.b_a, y.b_a);
  }
  EXPECT_EQ(a.joints.names, b.joints.names);
  EXPECT_EQ(a.joints.has_velocity, b.joints.has_velocity);
  EXPECT_EQ(a.joints.has_torque, b.joints.has_torque);
  ASSERT_EQ(a.joints.samples.size(), b.joints.samples.size());
  for (size_t i = 0; i < a.joints.samples.size(); ++i) {
    ASSERT_EQ(a.joints.samples[i].t_ns, b.joints.samples[i].t_ns);
    ASSERT_EQ(a.joints.samples[i].q, b.joints.samples[i].q);
    ASSERT_EQ(a.joints.samples[i].dq, b.joints.samples[i].dq);
    ASSERT_EQ(a.joints.samples[i].tau, b.joints.samples[i].tau);
  }
  EXPECT_EQ(a.contacts.feet, b.contacts.feet);
  ASSERT_EQ(a.contacts.samples.size(), b.contacts.samples.size());
  for (size_t i = 0; i < a.contacts.samples.size(); ++i) {
    ASSERT_EQ(a.contacts.samples[i].t_ns, b.contacts.samples[i].t_ns);
    ASSERT_EQ(a.contacts.samples[i].values, b.contacts.samples[i].values);
  }
  ASSERT_EQ(a.features.size(), b.features.size());
  for (size_t i = 0; i < a.features.size(); ++i) {
    ASSERT_EQ(a.features[i].t_ns, b.features[i].t_ns);
    ASSERT_EQ(a.features[i].camera_id, b.features[i].camera_id);
    ASSERT_EQ(a.features[i].track_id, b.features[i].track_id);
    ASSERT_EQ(a.features[i].uv, b.features[i].uv);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].t_ns, b.images[i].t_ns);
    EXPECT_EQ(a.images[i].camera_id, b.images[i].camera_id);
    EXPECT_EQ(fs::path(a.images[i].image_path).filename(),
              fs::path(b.images[i].image_path).filename());
    EXPECT_EQ(ReadFile(a.images[i].image_path), ReadFile(b.images[i].image_path));
  }
  ASSERT_EQ(a.terrain.size(), b.terrain.size());
  for (size_t i = 0; i < a.terrain.size(); ++i) {
    EXPECT_EQ(a.terrain[i].t_start_ns, b.terrain[i].t_start_ns);
    EXPECT_EQ(a.terrain[i].t_end_ns, b.terrain[i].t_end_ns);
    EXPECT_EQ(a.terrain[i].terrain, b.terrain[i].terrain);
  }
  ASSERT_EQ(a.events.size(), b.events.size());
  for (size_t i = 0; i < a.events.size(); ++i) {
    EXPECT_EQ(a.events[i].t_start_ns, b.events[i].t_start_ns);
    EXPECT_EQ(a.events[i].t_end_ns, b.events[i].t_end_ns);
    EXPECT_EQ(a.events[i].foot, b.events[i].foot);
    EXPECT_EQ(a.events[i].type, b.events[i].type);
    EXPECT_EQ(a.events[i].magnitude, b.events[i].magnitude);
  }
}

TEST_F(SequenceTest, SingleFileWritersRoundTrip) {
  const Sequence s = RandomSequence(File("images"));
  WriteImuCsv(s.imu, File("rt_imu.csv"));
  WriteGroundTruthCsv(s.groundtruth, File("rt_gt.csv"));
  WriteFeaturesCsv(s.features, File("rt_features.csv"));
  WriteTerrainCsv(s.terrain, File("rt_terrain.csv"));
  Sequence back = s;
  back.imu = ReadImuCsv(File("rt_imu.csv"));
  back.groundtruth = ReadGroundTruthCsv(File("rt_gt.csv"));
  back.features = ReadFeaturesCsv(File("rt_features.csv"));
  back.terrain = ReadTerrainCsv(File("rt_terrain.csv"));
  ExpectSameStreams(s, back);
  // Ground truth without the optional groups.
  std::vector<GroundTruthState> pose_only = s.groundtruth;
  for (GroundTruthState& g : pose_only) g.has_velocity = g.has_biases = false;
  WriteGroundTruthCsv(pose_only, File("rt_gt_pose.csv"));
  EXPECT_THAT(ReadFile(File("rt_gt_pose.csv")),
              ::testing::StartsWith("#t_ns,px,py,pz,qw,qx,qy,qz\n"));
  const auto gt = ReadGroundTruthCsv(File("rt_gt_pose.csv"));
  EXPECT_FALSE(gt[0].has_velocity || gt[0].has_biases);
  EXPECT_EQ(gt[7].q_W.coeffs(), s.groundtruth[7].q_W.coeffs());
  // Joints with torque, contacts, events, camera list.
  JointTable joints;
  joints.names = {"b", "a", "c"};
  joints.has_velocity = joints.has_torque = true;
  for (int i = 0; i < 20; ++i) {
    JointState j;
    j.t_ns = kT0 + i;
    j.q = Eigen::Vector3d(0.1 * i, -1.0 / (i + 1), 2.0 / 3.0);
    j.dq = Eigen::Vector3d(1e-17 * i, 3, -4);
    j.tau = Eigen::Vector3d(-1e300, 5.5, i);
    joints.samples.push_back(j);
  }
  WriteJointsCsv(joints, File("rt_joints.csv"));
  ContactTable contacts;
  contacts.feet = {"LF", "RF", "LH"};
  for (int i = 0; i < 20; ++i) {
    contacts.samples.push_back({kT0 + 5 * i, Eigen::Vector3d(0.1 * i, -2.5, 1.0 / 7.0)});
  }
  WriteContactsCsv(contacts, File("rt_contacts.csv"));
  std::vector<FootEvent> events = {{kT0, kT0 + 10, "LF", "slip", 0.7},
                                   {kT0 + 5, kT0 + 9, "RF", "sink", 1.0 / 3.0}};
  WriteEventsCsv(events, File("rt_events.csv"));
  fs::create_directories(File("rt_cam/data"));
  WriteCameraCsv(s.images, File("rt_cam/data.csv"));
  for (const CameraFrame& f : s.images) {
    fs::copy_file(f.image_path,
                  File("rt_cam/data") + "/" + fs::path(f.image_path).filename().string());
  }
  Sequence a, b;
  a.joints = joints;
  a.contacts = contacts;
  a.events = events;
  a.images = s.images;
  // tau = -1e300 tests the round trip of extreme magnitudes; the default plausibility range
  // rejects it (docs/robustness.md), so read with a wider one.
  PlausibleRanges wide;
  wide.max_abs_joint_torque = 1e308;
  b.joints = ReadJointsCsv(File("rt_joints.csv"), wide);
  b.contacts = ReadContactsCsv(File("rt_contacts.csv"));
  b.events = ReadEventsCsv(File("rt_events.csv"));
  b.images = ReadCameraCsv(File("rt_cam/data.csv"), 2);
  ExpectSameStreams(a, b);
  // sequence.yaml.
  WriteSequenceYaml(s.info, File("rt_sequence.yaml"));
  const SequenceInfo info = ReadSequenceYaml(File("rt_sequence.yaml"));
  EXPECT_EQ(info.description, s.info.description);
  EXPECT_EQ(info.duration_s, s.info.duration_s);
  EXPECT_EQ(info.tags, s.info.tags);
  EXPECT_EQ(info.calibration, "calibration.yaml");
}

TEST_F(SequenceTest, FullSequenceRoundTripWithoutRobot) {
  const Sequence s = RandomSequence(File("images"));
  const std::string out = File("written");
  WriteSequence(s, out);
  const Sequence back = ReadSequence(out);
  ExpectSameStreams(s, back);
  EXPECT_EQ(back.calibration.imu.T_B_I.matrix(), s.calibration.imu.T_B_I.matrix());
  EXPECT_EQ(back.calibration.T_B_G.matrix(), s.calibration.T_B_G.matrix());
  ASSERT_EQ(back.calibration.cameras.size(), 1u);
  EXPECT_EQ(back.calibration.cameras[0].id, 2);
  EXPECT_EQ(back.calibration.cameras[0].cx, s.calibration.cameras[0].cx);
  EXPECT_FALSE(fs::exists(out + "/joints.csv"));  // empty tables are not written
  EXPECT_FALSE(fs::exists(out + "/events.csv"));
  EXPECT_TRUE(fs::exists(out + "/cam2/data/img1.png"));
  // Writing over an existing sequence (images already in place) works too.
  WriteSequence(back, out);
  ExpectSameStreams(s, ReadSequence(out));
}

TEST_F(SequenceTest, FullSequenceRoundTripWithRobot) {
  WriteFile(File("events.csv"), "#t_start_ns,t_end_ns,foot,type,magnitude\n" + T(2) + "," + T(6) +
                                    ",L_FOOT,slip,0.3\n");
  const Sequence s = ReadSequence(dir_);
  const std::string out = vikd::testing::TempDir("sequence_written") + "/nested/copy";
  WriteSequence(s, out);
  const Sequence back = ReadSequence(out);
  ExpectSameStreams(s, back);
  EXPECT_EQ(back.calibration.robot.urdf, s.calibration.robot.urdf);
  EXPECT_EQ(back.calibration.imu.frame, "imu_link");
  EXPECT_EQ(back.calibration.imu.T_B_I.matrix(), s.calibration.imu.T_B_I.matrix());
  EXPECT_EQ(back.calibration.cameras[0].frame, "camera_link");
  ASSERT_EQ(back.events.size(), 1u);
}

TEST_F(SequenceTest, WritersRefuseNonFiniteValuesAndBadText) {
  Sequence s = ReadSequence(dir_);
  s.imu[3].accel.y() = std::nan("");
  ExpectInputError([&] { WriteImuCsv(s.imu, File("w_imu.csv")); }, "w_imu.csv", 5, "",
                   {"non-finite"});
  s.joints.samples[1].dq[2] = INFINITY;
  ExpectInputError([&] { WriteJointsCsv(s.joints, File("w_joints.csv")); }, "w_joints.csv", 3, "",
                   {"non-finite"});
  s.groundtruth[0].v_W.x() = -INFINITY;
  ExpectInputError([&] { WriteGroundTruthCsv(s.groundtruth, File("w_gt.csv")); }, "w_gt.csv", 2, "",
                   {"non-finite"});
  s.terrain = {{kT0, kT0 + 1, "rigid,soft"}};
  ExpectInputError([&] { WriteTerrainCsv(s.terrain, File("w_terrain.csv")); }, "w_terrain.csv", 0,
                   "terrain", {"without ','"});
  s.calibration.imu.rate_hz = 0.0;
  ExpectInputError([&] { WriteCalibration(s.calibration, File("w_calibration.yaml")); },
                   "w_calibration.yaml", 0, "", {"invalid calibration", "rate_hz"});
}

// ---- real data (../shared) ----

TEST(RealSequence, EurocV102) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/imu.csv");
  const Sequence s = ReadSequence(vikd::testing::SharedPath("data/euroc_v1_02"));
  EXPECT_EQ(s.info.name, "euroc_v1_02");
  EXPECT_EQ(s.info.duration_s, 83.505);
  ASSERT_EQ(s.imu.size(), 16701u);
  ASSERT_EQ(s.groundtruth.size(), 16702u);
  EXPECT_EQ(s.imu.front().t_ns, 1403715524912143104LL);
  EXPECT_EQ(s.imu.front().gyro.x(), 0.043982297150257102);
  EXPECT_EQ(s.imu.front().accel.x(), 9.3244897083333331);
  EXPECT_EQ(s.groundtruth.front().t_ns, 1403715524907143168LL);
  EXPECT_EQ(s.groundtruth.back().t_ns, 1403715608412143104LL);
  const GroundTruthState& g = s.groundtruth.front();
  EXPECT_TRUE(g.has_velocity);
  EXPECT_TRUE(g.has_biases);
  EXPECT_EQ(g.p_W, Eigen::Vector3d(0.515356, 1.996773, 0.971104));
  EXPECT_NEAR(g.q_W.w(), 0.161996, 1e-4);  // normalized from |q| = 1 +- 1.5e-4
  EXPECT_NEAR(g.q_W.x(), 0.789985, 1e-4);
  EXPECT_NEAR(g.q_W.norm(), 1.0, 1e-15);
  EXPECT_EQ(g.v_W.x(), -0.002276);
  EXPECT_EQ(g.b_g.z(), 0.075806);
  EXPECT_EQ(g.b_a.y(), 0.103464);
  EXPECT_FALSE(s.HasJoints());
  EXPECT_TRUE(s.images.empty());
}

TEST(RealSequence, EurocMicroWithImages) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_01_micro/cam0/data.csv");
  const Sequence s = ReadSequence(vikd::testing::SharedPath("data/euroc_v1_01_micro"));
  EXPECT_EQ(s.imu.size(), 29120u);
  ASSERT_EQ(s.images.size(), 95u);
  EXPECT_EQ(s.images.front().t_ns, 1403715273262142976LL);
  EXPECT_EQ(s.images.back().t_ns, 1403715277962142976LL);
  EXPECT_EQ(s.images.front().t_ns, s.imu.front().t_ns);
  EXPECT_TRUE(fs::is_regular_file(s.images[50].image_path));
  ASSERT_EQ(s.calibration.cameras.size(), 1u);
  EXPECT_EQ(s.calibration.cameras[0].width, 752);
  EXPECT_EQ(s.calibration.cameras[0].height, 480);
  EXPECT_NEAR(s.calibration.cameras[0].T_B_C(2, 3), 0.00981073058949, 1e-15);
  EXPECT_FALSE(s.HasGroundTruth());
}

TEST(RealSequence, IcubWalking) {
  struct Expected {
    std::string name;
    size_t imu, joints, contacts, gt;
  };
  for (const Expected& x : {Expected{"icub_walking", 8798, 8851, 8848, 4043},
                            Expected{"icub_walking_short", 1127, 1184, 1167, 1188}}) {
    VIKD_REQUIRE_SHARED("data/" + x.name + "/joints.csv");
    VIKD_REQUIRE_SHARED("robots/icub/iCubGenova04.urdf");
    const Sequence s = ReadSequence(vikd::testing::SharedPath("data/" + x.name));
    EXPECT_EQ(s.info.name, x.name);
    EXPECT_EQ(s.info.tags, (std::vector<std::string>{"real", "biped", "rigid-floor"}));
    EXPECT_EQ(s.imu.size(), x.imu);
    EXPECT_EQ(s.joints.samples.size(), x.joints);
    EXPECT_EQ(s.contacts.samples.size(), x.contacts);
    EXPECT_EQ(s.groundtruth.size(), x.gt);
    ASSERT_EQ(s.joints.names.size(), 26u);
    EXPECT_EQ(s.joints.names.front(), "neck_pitch");
    EXPECT_EQ(s.joints.names.back(), "r_ankle_roll");
    EXPECT_TRUE(s.joints.has_velocity);
    EXPECT_FALSE(s.joints.has_torque);
    EXPECT_EQ(s.contacts.feet, (std::vector<std::string>{"l_sole", "r_sole"}));
    EXPECT_EQ(s.calibration.contacts.type, ContactCalibration::Type::kForce);
    EXPECT_EQ(s.calibration.imu.frame, "root_link_imu_frame");
    EXPECT_TRUE(fs::path(s.calibration.robot.urdf).is_absolute());
    EXPECT_FALSE(s.groundtruth.front().has_velocity);
  }
  VIKD_REQUIRE_SHARED("data/icub_walking/joints.csv");
  const Sequence s = ReadSequence(vikd::testing::SharedPath("data/icub_walking"));
  EXPECT_EQ(s.imu.front().t_ns, 1629990466036103000LL);
  EXPECT_EQ(s.imu.front().gyro.x(), -0.00218855753);
  EXPECT_EQ(s.joints.samples.front().q[0], 0.00191748067);
  EXPECT_EQ(s.joints.samples.front().q[s.joints.IndexOf("l_hip_pitch")], 0.0235850122);
  EXPECT_EQ(s.contacts.samples.front().values, Eigen::Vector2d(142.093517, 191.172759));
  EXPECT_EQ(s.groundtruth.front().p_W.z(), 0.601125946);
}

}  // namespace
}  // namespace vikd
