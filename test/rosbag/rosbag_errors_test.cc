// Bad input of the importer: topics that are missing, of another type or empty, conflicting
// stamps, headerless messages with header time, joints outside the URDF; and the topic config's
// strictness (unknown keys, frames checked against the URDF). The shipped configs parse.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tf2_msgs/TFMessage.h>

#include <filesystem>

#include "bag_test_util.h"
#include "vikd/core/error.h"
#include "vikd/rosbag/importer.h"
#include "vikd/rosbag/topic_config.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::Header;
using testing::RosTime;

constexpr Timestamp kT0 = 1600000000000000000LL;

class RosbagErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("rosbag_errors");
    bag_ = dir_ + "/in.bag";
    rosbag::Bag bag(bag_, rosbag::bagmode::Write);
    for (const ImuSample& s : testing::SomeImu(kT0, 20)) {
      bag.write("/imu", RosTime(s.t_ns), testing::ImuMessage(s, "imu_link"));
      sensor_msgs::JointState j;
      j.header = Header(s.t_ns, "");
      j.name = {"LF_HAA", "not_a_joint"};
      j.position = {0.1, 0.2};
      bag.write("/joints", RosTime(s.t_ns), j);
      std_msgs::Float64MultiArray c;
      c.data = {1, 0, 1, 0};
      bag.write("/contacts", RosTime(s.t_ns), c);
      tf2_msgs::TFMessage tf;
      tf.transforms.resize(1);
      tf.transforms[0].header = Header(s.t_ns, "odom");
      tf.transforms[0].child_frame_id = "base";
      tf.transforms[0].transform.rotation.w = 1.0;
      bag.write("/tf", RosTime(s.t_ns), tf);
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The message of the InputError that importing with this config throws.
  std::string ImportError(const std::string& yaml, std::vector<std::string> bags = {}) {
    if (bags.empty()) bags = {bag_};
    const std::string config = testing::WriteConfig(dir_, "topics.yaml", yaml);
    RosbagImportOptions options;
    options.overwrite = true;
    try {
      ImportRosbag(bags, LoadRosbagTopicConfig(config), dir_ + "/out", options);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  }
  std::string ConfigError(const std::string& yaml) {
    const std::string config = testing::WriteConfig(dir_, "bad.yaml", yaml);
    try {
      LoadRosbagTopicConfig(config);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  }

  std::string dir_, bag_;
};

TEST_F(RosbagErrors, MissingTopicNamesTopicKeyAndBag) {
  EXPECT_THAT(
      ImportError(testing::RobotAndImuYaml("/sensors/imu")),
      AllOf(HasSubstr(bag_), HasSubstr("topic '/sensors/imu' (imu.topic) is not in the bag"),
            HasSubstr("topics there: /contacts, /imu, /joints, /tf")));
}

TEST_F(RosbagErrors, WrongTypeNamesBothTypesAndTheBag) {
  EXPECT_THAT(
      ImportError(testing::RobotAndImuYaml("/joints")),
      AllOf(HasSubstr(bag_), HasSubstr("topic '/joints' (imu.topic) has message type "
                                       "sensor_msgs/JointState, expected sensor_msgs/Imu")));
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") + "groundtruth: {topic: /contacts}\n"),
              HasSubstr("expected one of geometry_msgs/PoseStamped"));
}

TEST_F(RosbagErrors, EmptyTopicForTheConfiguredFramesNamesWhatIsThere) {
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") +
                          "groundtruth: {topic: /tf, parent_frame: world, child_frame: base}\n"),
              AllOf(HasSubstr(bag_),
                    HasSubstr("topic '/tf' (groundtruth.topic) is empty for the frames "
                              "world -> base"),
                    HasSubstr("transforms there: odom -> base")));
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") + "groundtruth: {topic: /tf}\n"),
              HasSubstr("a TF topic needs parent_frame and child_frame"));
}

TEST_F(RosbagErrors, TwoBagsWithDifferentMessagesAtOneStampConflict) {
  const std::string other = dir_ + "/other.bag";
  {
    rosbag::Bag bag(other, rosbag::bagmode::Write);
    ImuSample s = testing::SomeImu(kT0, 3)[2];
    s.gyro.x() += 1e-9;
    bag.write("/imu", RosTime(s.t_ns), testing::ImuMessage(s, "imu_link"));
  }
  EXPECT_THAT(
      ImportError(testing::RobotAndImuYaml("/imu"), {bag_, other}),
      AllOf(HasSubstr("two different messages with the stamp " + std::to_string(kT0 + 20000000LL)),
            HasSubstr(other), HasSubstr(bag_)));
}

TEST_F(RosbagErrors, HeaderlessContactArraysNeedReceiveTime) {
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") +
                          "contacts: {type: probability, topic: /contacts}\n"),
              HasSubstr("has no header stamp; set contacts.time: receive"));
}

TEST_F(RosbagErrors, JointsOutsideTheUrdfAreNamed) {
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") + "joints: {topic: /joints}\n"),
              AllOf(HasSubstr("joint 'not_a_joint' is not a joint of the URDF"),
                    HasSubstr("joints.ignore")));
  EXPECT_THAT(ImportError(testing::RobotAndImuYaml("/imu") +
                          "joints: {topic: /joints, ignore: [not_a_joint]}\n"),
              HasSubstr("no joint maps to the leg joint 'LF_HFE'"));
}

TEST_F(RosbagErrors, ConfigIsReadStrictly) {
  EXPECT_THAT(ConfigError(testing::RobotAndImuYaml("/imu") + "  rate_hz: 400\n  topc: /x\n"),
              AllOf(HasSubstr("bad.yaml:"), HasSubstr("field 'imu.topc': unknown field")));
  EXPECT_THAT(
      ConfigError(testing::RobotAndImuYaml("/imu") + "groundtruth: {topic: /gt, frme: base}\n"),
      HasSubstr("field 'groundtruth.frme': unknown field"));
  EXPECT_THAT(ConfigError(testing::RobotAndImuYaml("/imu") + "time: later\n"),
              HasSubstr("field 'time': expected 'header' (header.stamp) or 'receive'"));
  EXPECT_THAT(ConfigError("imu: {topic: /imu, frame: imu_link}\n"),
              HasSubstr("a URDF link needs a robot section"));
  EXPECT_THAT(ConfigError(testing::RobotAndImuYaml("/imu") +
                          "contacts: {type: force, topics: {LF_FOOT: /a}, threshold_n: 50, "
                          "hysteresis_n: 20}\n"),
              HasSubstr("expected every foot of robot.feet"));
}

TEST_F(RosbagErrors, FramesAreCheckedAgainstTheUrdf) {
  const std::string robot = "robot: {urdf: " + testing::AnymalUrdf() +
                            ", base_frame: base, feet: [LF_FOOT, RF_FOOT, LH_FOOT, RH_FOOT]}\n";
  EXPECT_THAT(ConfigError(robot + "imu: {topic: /imu, frame: imu_lnk}\n"),
              AllOf(HasSubstr("field 'imu.frame'"), HasSubstr("'imu_lnk' (unknown frame)")));
  EXPECT_THAT(ConfigError(robot + "imu: {topic: /imu, frame: LF_SHANK}\n"),
              HasSubstr("which moves with joints"));
  EXPECT_THAT(ConfigError(robot + "imu: {topic: /imu, frame: imu_link}\n"
                                  "groundtruth: {topic: /gt, frame: mocap_marker}\n"),
              AllOf(HasSubstr("field 'groundtruth.frame'"), HasSubstr("unknown frame")));
  EXPECT_THAT(ConfigError(robot + "imu: {topic: /imu, frame: imu_link}\n"
                                  "joints: {topic: /j, names: {a: LF_HAX}}\n"),
              HasSubstr("'a' maps to 'LF_HAX', which is not a joint of the URDF"));
}

TEST(RosbagConfigs, ShippedQuadrupedAndBipedConfigsParse) {
  const RosbagTopicConfig quadruped =
      LoadRosbagTopicConfig(testing::SourcePath("data/config/rosbag_quadruped.yaml"));
  EXPECT_EQ(quadruped.imu.topic, "/sensors/imu");
  EXPECT_EQ(quadruped.contacts.kind, ContactsTopicConfig::Kind::kForce);
  EXPECT_EQ(quadruped.contacts.force_topics.size(), 4u);
  EXPECT_EQ(quadruped.groundtruth.child_frame, "base");
  ASSERT_EQ(quadruped.cameras.size(), 1u);

  // The biped's URDF lives in ../shared: its keys always parse, its frames when it is there.
  TopicConfigLoadOptions keys_only;
  keys_only.check_urdf = false;
  const std::string biped = testing::SourcePath("data/config/rosbag_biped.yaml");
  const RosbagTopicConfig config = LoadRosbagTopicConfig(biped, keys_only);
  EXPECT_EQ(config.robot.feet, (std::vector<std::string>{"l_sole", "r_sole"}));
  EXPECT_FALSE(config.imu.gyroscope_noise_density.has_value());
  const std::string icub = testing::SharedPath("robots/icub/iCubGenova04.urdf");
  if (!fs::exists(icub)) GTEST_SKIP() << "frames not checked: " << icub << " is absent";
  TopicConfigLoadOptions with_urdf;
  with_urdf.urdf_override = icub;
  EXPECT_EQ(LoadRosbagTopicConfig(biped, with_urdf).imu.frame, "root_link_imu_frame");
}

}  // namespace
}  // namespace vikd
