// A simulated sequence written as ROS bags with rosbag's own API (two overlapping bags, renamed
// and reordered joints, record times unlike the stamps) imports back to the same CSV files, bit
// for bit, and gives the same FG-IK estimate.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "bag_test_util.h"
#include "vikd/io/calibration.h"
#include "vikd/io/csv.h"
#include "vikd/io/sequence.h"
#include "vikd/rosbag/importer.h"
#include "vikd/rosbag/topic_config.h"
#include "vikd/runner/estimator_runner.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::Header;
using testing::RosTime;

// ros::Time cannot hold the simulator's t = 0 as a record time (rosbag needs >= 1 ns), so the
// whole sequence is shifted by 1 s; the shifted sequence is the reference.
constexpr Timestamp kShift = 1000000000LL;
constexpr int kOverlap = 10;  // samples of each stream in both bags

// The part of a simulated sequence a bag can carry: no features, terrain, events, GT biases.
Sequence Representable(Sequence seq) {
  for (auto& s : seq.imu) s.t_ns += kShift;
  for (auto& s : seq.joints.samples) s.t_ns += kShift;
  for (auto& s : seq.contacts.samples) s.t_ns += kShift;
  for (auto& s : seq.groundtruth) {
    s.t_ns += kShift;
    s.has_velocity = s.has_biases = false;
  }
  seq.features.clear();
  seq.terrain.clear();
  seq.events.clear();
  seq.images.clear();
  seq.calibration.cameras.clear();
  return seq;
}

// Bag names of the joints: the LF leg renamed (mapped back by joints.names), plus an arm joint
// the config ignores.
std::string BagJointName(const std::string& urdf_name) {
  if (urdf_name.rfind("LF_", 0) == 0) return "lf_" + urdf_name.substr(3);
  return urdf_name;
}

sensor_msgs::JointState JointMessage(const JointTable& table, size_t k) {
  const JointState& s = table.samples[k];
  sensor_msgs::JointState m;
  m.header = Header(s.t_ns, "");
  const int n = static_cast<int>(table.names.size());
  for (int j = 0; j < n; ++j) {
    const int c = k % 2 ? n - 1 - j : j;  // every other message in reverse order
    m.name.push_back(BagJointName(table.names[c]));
    m.position.push_back(s.q[c]);
    m.velocity.push_back(s.dq[c]);
    m.effort.push_back(table.has_torque ? s.tau[c] : 0.25 * c);
  }
  m.name.push_back("arm_joint");
  m.position.push_back(0.5);
  m.velocity.push_back(0.0);
  m.effort.push_back(0.0);
  return m;
}

// Writes the samples with index in [begin, end) of every stream. The stamps are the sample
// times; the record time lags by 0.5-0.56 ms except for the headerless contact arrays.
void WriteBag(const Sequence& seq, const std::string& path, size_t begin, size_t end) {
  rosbag::Bag bag(path, rosbag::bagmode::Write);
  const auto lag = [](Timestamp t, size_t k) {
    return RosTime(t + 500000 + static_cast<Timestamp>(k % 7) * 10000);
  };
  for (size_t k = begin; k < std::min(end, seq.imu.size()); ++k) {
    bag.write("/sensors/imu", lag(seq.imu[k].t_ns, k), testing::ImuMessage(seq.imu[k], "imu_link"));
  }
  for (size_t k = begin; k < std::min(end, seq.joints.samples.size()); ++k) {
    bag.write("/joint_states", lag(seq.joints.samples[k].t_ns, k), JointMessage(seq.joints, k));
  }
  for (size_t k = begin; k < std::min(end, seq.contacts.samples.size()); ++k) {
    const ContactState& c = seq.contacts.samples[k];
    std_msgs::Float64MultiArray m;
    m.data.assign(c.values.data(), c.values.data() + c.values.size());
    bag.write("/contact_probabilities", RosTime(c.t_ns), m);
  }
  for (size_t k = begin; k < std::min(end, seq.groundtruth.size()); ++k) {
    geometry_msgs::PoseStamped m;
    m.header = Header(seq.groundtruth[k].t_ns, "world");
    m.pose = testing::PoseOf(seq.groundtruth[k]);
    bag.write("/ground_truth/pose", lag(seq.groundtruth[k].t_ns, k), m);
  }
}

std::string TopicConfigYaml(const Calibration& calib) {
  std::string names;
  for (const char* j : {"HAA", "HFE", "KFE"}) {
    names += std::string(names.empty() ? "" : ", ") + "lf_" + j + ": LF_" + j;
  }
  const ImuCalibration& imu = calib.imu;
  return "name: roundtrip\n" + testing::RobotAndImuYaml("/sensors/imu") +
         "  rate_hz: " + FormatDouble(imu.rate_hz) +
         "\n  gyroscope_noise_density: " + FormatDouble(imu.gyroscope_noise_density) +
         "\n  gyroscope_random_walk: " + FormatDouble(imu.gyroscope_random_walk) +
         "\n  accelerometer_noise_density: " + FormatDouble(imu.accelerometer_noise_density) +
         "\n  accelerometer_random_walk: " + FormatDouble(imu.accelerometer_random_walk) +
         "\njoints:\n  topic: /joint_states\n  names: {" + names +
         "}\n  ignore: [arm_joint]\n"
         "  effort: false\n"
         "contacts: {type: probability, topic: /contact_probabilities, time: receive}\n"
         "groundtruth: {topic: /ground_truth/pose, parent_frame: world, child_frame: base, "
         "frame: base}\n";
}

class RosbagRoundTrip : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir("rosbag_roundtrip"));
    sim::SimulatorOptions o;
    o.urdf = testing::AnymalUrdf();
    o.scenario.duration_s = 6.0;
    o.keep_sample_truth = false;
    const Sequence seq = Representable(sim::Simulate(o).sequence);
    WriteSequence(seq, *dir_ + "/reference");
    const size_t mid = seq.imu.size() / 2;
    bags_ = new std::vector<std::string>{*dir_ + "/run_0.bag", *dir_ + "/run_1.bag"};
    WriteBag(seq, (*bags_)[0], 0, mid + kOverlap);
    WriteBag(seq, (*bags_)[1], mid, seq.imu.size());
    const std::string config =
        testing::WriteConfig(*dir_, "topics.yaml", TopicConfigYaml(seq.calibration));
    report_ = new RosbagImportReport(
        ImportRosbag(*bags_, LoadRosbagTopicConfig(config), *dir_ + "/imported"));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete bags_;
    delete report_;
  }
  static std::string Reference(const std::string& f) { return *dir_ + "/reference/" + f; }
  static std::string Imported(const std::string& f) { return *dir_ + "/imported/" + f; }

  static std::string* dir_;
  static std::vector<std::string>* bags_;
  static RosbagImportReport* report_;
};
std::string* RosbagRoundTrip::dir_ = nullptr;
std::vector<std::string>* RosbagRoundTrip::bags_ = nullptr;
RosbagImportReport* RosbagRoundTrip::report_ = nullptr;

TEST_F(RosbagRoundTrip, CsvFilesAreBitIdentical) {
  for (const char* f : {"imu.csv", "joints.csv", "contacts.csv", "groundtruth.csv"}) {
    const std::string reference = testing::ReadFile(Reference(f));
    ASSERT_FALSE(reference.empty()) << f;
    EXPECT_TRUE(reference == testing::ReadFile(Imported(f))) << f << " differs";
  }
  const Sequence seq = ReadSequence(*dir_ + "/imported");
  EXPECT_EQ(seq.info.name, "roundtrip");
  EXPECT_FALSE(seq.joints.has_torque);  // effort: false
}

TEST_F(RosbagRoundTrip, OverlapOfTheBagsIsCountedAsDuplicates) {
  ASSERT_EQ(report_->streams.size(), 4u);
  for (const RosbagStreamReport& r : report_->streams) {
    EXPECT_EQ(r.duplicates, kOverlap) << r.stream;
    EXPECT_EQ(r.messages, r.samples + kOverlap) << r.stream;
  }
  EXPECT_TRUE(report_->fill_in.empty());
  EXPECT_THAT(report_->Text(), HasSubstr("duplicates"));
}

TEST_F(RosbagRoundTrip, CalibrationMatchesTheSimulatorsOne) {
  const Calibration a = LoadCalibration(Reference("calibration.yaml"));
  const Calibration b = LoadCalibration(Imported("calibration.yaml"));
  EXPECT_EQ(b.robot.urdf, a.robot.urdf);
  EXPECT_EQ(b.robot.feet, a.robot.feet);
  EXPECT_EQ(b.imu.frame, "imu_link");
  EXPECT_TRUE(b.imu.T_B_I.isApprox(a.imu.T_B_I, 0.0));
  EXPECT_EQ(b.imu.rate_hz, a.imu.rate_hz);
  EXPECT_EQ(b.imu.gyroscope_noise_density, a.imu.gyroscope_noise_density);
  EXPECT_EQ(b.imu.accelerometer_random_walk, a.imu.accelerometer_random_walk);
  EXPECT_EQ(b.contacts.type, ContactCalibration::Type::kProbability);
  EXPECT_EQ(b.groundtruth.frame, "base");
}

TEST_F(RosbagRoundTrip, SameFgIkEstimate) {
  EstimatorConfig config;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &config, &why)) << why;
  const RunResult a = RunEstimator(ReadSequence(*dir_ + "/reference"), config);
  const RunResult b = RunEstimator(ReadSequence(*dir_ + "/imported"), config);
  ASSERT_GT(a.final_I.size(), 100u);
  ASSERT_EQ(a.final_I.size(), b.final_I.size());
  for (size_t k = 0; k < a.final_I.size(); ++k) {
    ASSERT_EQ(a.final_I[k].t_ns, b.final_I[k].t_ns) << k;
    ASSERT_EQ(a.final_I[k].p_W_I, b.final_I[k].p_W_I) << k;
    ASSERT_EQ(a.final_I[k].q_W_I.coeffs(), b.final_I[k].q_W_I.coeffs()) << k;
  }
}

TEST_F(RosbagRoundTrip, ReceiveTimeOptionUsesTheRecordTimes) {
  const std::string config = testing::WriteConfig(
      *dir_, "receive.yaml",
      "time: receive\n" + testing::RobotAndImuYaml("/sensors/imu", "  rate_hz: 400\n"));
  const std::string out = *dir_ + "/receive";
  ImportRosbag(*bags_, LoadRosbagTopicConfig(config), out);
  const std::vector<ImuSample> stamped = ReadImuCsv(Reference("imu.csv"));
  const std::vector<ImuSample> received = ReadImuCsv(out + "/imu.csv");
  ASSERT_EQ(received.size(), stamped.size());
  for (size_t k = 0; k < stamped.size(); k += 97) {
    EXPECT_GE(received[k].t_ns - stamped[k].t_ns, 500000) << k;
    EXPECT_LE(received[k].t_ns - stamped[k].t_ns, 560000) << k;
    EXPECT_EQ(received[k].gyro, stamped[k].gyro) << k;
  }
  // The noise the bag cannot know is marked in calibration.yaml and reported.
  EXPECT_THAT(testing::ReadFile(out + "/calibration.yaml"),
              HasSubstr("gyroscope_noise_density: 2e-04  # FILL IN"));
}

}  // namespace
}  // namespace vikd
