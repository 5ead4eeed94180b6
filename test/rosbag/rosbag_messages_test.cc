// Message types of the importer on small hand-made bags: foot forces (WrenchStamped per foot),
// every ground-truth type, images (raw and compressed).
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bag_test_util.h"
#include "vikd/io/calibration.h"
#include "vikd/io/sequence.h"
#include "vikd/rosbag/importer.h"
#include "vikd/rosbag/topic_config.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::Header;
using testing::RosTime;

constexpr Timestamp kT0 = 1700000000123456789LL;
constexpr int kSamples = 40;
const std::vector<std::string> kFeet = {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"};

void WriteImu(rosbag::Bag* bag) {
  for (const ImuSample& s : testing::SomeImu(kT0, kSamples)) {
    bag->write("/imu", RosTime(s.t_ns + 1000), testing::ImuMessage(s, "imu_link"));
  }
}

GroundTruthState Pose(int k) {
  GroundTruthState s;
  s.t_ns = kT0 + k * 20000000LL;
  s.p_W = Eigen::Vector3d(0.1 * k, -0.3, 0.5 + 1.0 / (k + 3));
  s.q_W =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * k + 0.1, Eigen::Vector3d(1, 2, 3).normalized()));
  return s;
}

class RosbagMessages : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::TempDir("rosbag_messages"); }
  void TearDown() override { fs::remove_all(dir_); }
  RosbagImportReport Import(const std::string& yaml, const std::string& out) {
    const std::string config = testing::WriteConfig(dir_, out + ".yaml", yaml);
    return ImportRosbag({dir_ + "/in.bag"}, LoadRosbagTopicConfig(config), dir_ + "/" + out);
  }
  std::string dir_;
};

TEST_F(RosbagMessages, FootForcesJoinOnStampsWithTheConfiguredAxisAndThresholds) {
  std::vector<std::vector<double>> fz(kSamples, std::vector<double>(4));
  {
    rosbag::Bag bag(dir_ + "/in.bag", rosbag::bagmode::Write);
    WriteImu(&bag);
    for (int k = 0; k < kSamples; ++k) {
      const Timestamp t = kT0 + k * 10000000LL;
      for (int f = 0; f < 4; ++f) {
        fz[k][f] = (k + f) % 5 == 0 ? -1.9 : 150.0 + 7.3 * k - f;  // noisy negative in swing
        if (k == 17 && f == 2) continue;  // one foot misses a stamp: that row is dropped
        bag.write("/force/" + kFeet[f], RosTime(t + 2000), testing::Wrench(t, -fz[k][f], kFeet[f]));
      }
    }
  }
  const RosbagImportReport report = Import(
      testing::RobotAndImuYaml("/imu", "  rate_hz: 100\n") +
          "contacts:\n  type: force\n  normal_axis: -z\n  threshold_n: 60\n  hysteresis_n: 25\n"
          "  topics: {LF_FOOT: /force/LF_FOOT, RF_FOOT: /force/RF_FOOT, LH_FOOT: /force/LH_FOOT, "
          "RH_FOOT: /force/RH_FOOT}\n",
      "forces");
  const Sequence seq = ReadSequence(dir_ + "/forces");
  ASSERT_EQ(seq.contacts.samples.size(), static_cast<size_t>(kSamples - 1));
  EXPECT_EQ(seq.contacts.feet, kFeet);
  for (size_t r = 0; r < seq.contacts.samples.size(); ++r) {
    const int k = static_cast<int>(r) + (r >= 17 ? 1 : 0);
    EXPECT_EQ(seq.contacts.samples[r].t_ns, kT0 + k * 10000000LL);
    for (int f = 0; f < 4; ++f) EXPECT_EQ(seq.contacts.samples[r].values[f], fz[k][f]);
  }
  EXPECT_EQ(seq.calibration.contacts.type, ContactCalibration::Type::kForce);
  EXPECT_EQ(seq.calibration.contacts.threshold_n, 60.0);
  EXPECT_EQ(seq.calibration.contacts.hysteresis_n, 25.0);
  ASSERT_EQ(report.streams.size(), 2u);
  EXPECT_EQ(report.streams[1].dropped, 3);  // the other three feet of the incomplete stamp
  EXPECT_EQ(seq.calibration.imu.rate_hz, 100.0);
}

// Writes the same poses as `type` on /gt, with unrelated transforms mixed into the TF messages.
void WriteGroundTruth(rosbag::Bag* bag, const std::string& type) {
  for (int k = 0; k < 20; ++k) {
    const GroundTruthState s = Pose(k);
    const ros::Time rt = RosTime(s.t_ns + 3000);
    const geometry_msgs::Pose pose = testing::PoseOf(s);
    geometry_msgs::TransformStamped t;
    t.header = Header(s.t_ns, "/world");  // tf 1 style leading slash
    t.child_frame_id = "base";
    t.transform.translation.x = pose.position.x;
    t.transform.translation.y = pose.position.y;
    t.transform.translation.z = pose.position.z;
    t.transform.rotation = pose.orientation;
    if (type == "pose") {
      geometry_msgs::PoseWithCovarianceStamped m;
      m.header = Header(s.t_ns, "world");
      m.pose.pose = pose;
      bag->write("/gt", rt, m);
    } else if (type == "transform") {
      bag->write("/gt", rt, t);
    } else if (type == "odometry") {
      nav_msgs::Odometry m;
      m.header = Header(s.t_ns, "world");
      m.child_frame_id = "base";
      m.pose.pose = pose;
      m.twist.twist.linear.x = 0.5;  // in the child frame
      bag->write("/gt", rt, m);
    } else {
      tf2_msgs::TFMessage m;
      geometry_msgs::TransformStamped other = t;
      other.header.frame_id = "odom";
      m.transforms = {other, t};
      bag->write("/gt", rt, m);
    }
  }
}

TEST_F(RosbagMessages, EveryGroundTruthTypeGivesThePoses) {
  for (const std::string type : {"pose", "transform", "odometry", "tf"}) {
    SCOPED_TRACE(type);
    {
      rosbag::Bag bag(dir_ + "/in.bag", rosbag::bagmode::Write);
      WriteImu(&bag);
      WriteGroundTruth(&bag, type);
    }
    const std::string velocity = type == "odometry" ? ", velocity: true" : "";
    Import(testing::RobotAndImuYaml("/imu", "  rate_hz: 100\n") +
               "groundtruth: {topic: /gt, parent_frame: world, child_frame: base, frame: imu" +
               velocity + "}\n",
           type);
    const Sequence seq = ReadSequence(dir_ + "/" + type);
    ASSERT_EQ(seq.groundtruth.size(), 20u);
    EXPECT_EQ(seq.calibration.groundtruth.frame, "imu");
    for (int k = 0; k < 20; ++k) {
      const GroundTruthState& g = seq.groundtruth[k];
      EXPECT_EQ(g.t_ns, Pose(k).t_ns);
      EXPECT_EQ(g.p_W, Pose(k).p_W);
      EXPECT_EQ(g.q_W.coeffs(), Pose(k).q_W.coeffs());
      EXPECT_EQ(g.has_velocity, type == "odometry");
      if (g.has_velocity) {  // v_W = R_W_G v_G: one rotation, so within rounding
        EXPECT_LT((g.v_W - Pose(k).q_W * Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-12);
      }
    }
    fs::remove(dir_ + "/in.bag");
  }
}

sensor_msgs::Image RawImage(Timestamp t, const std::string& encoding, const cv::Mat& m) {
  sensor_msgs::Image img;
  img.header = Header(t, "cam");
  img.width = m.cols;
  img.height = m.rows;
  img.encoding = encoding;
  img.step = m.cols * m.channels() + 4;  // padded rows
  img.data.assign(img.step * m.rows, 0);
  for (int r = 0; r < m.rows; ++r) {
    std::memcpy(&img.data[r * img.step], m.ptr(r), m.cols * m.channels());
  }
  return img;
}

TEST_F(RosbagMessages, ImagesBecomePngsAndCompressedImagesKeepTheirBytes) {
  cv::Mat rgb(6, 8, CV_8UC3), gray(6, 8, CV_8UC1);
  cv::randu(rgb, 0, 255);
  cv::randu(gray, 0, 255);
  std::vector<uint8_t> png;
  cv::imencode(".png", gray, png);
  {
    rosbag::Bag bag(dir_ + "/in.bag", rosbag::bagmode::Write);
    WriteImu(&bag);
    for (int k = 0; k < 3; ++k) {
      const Timestamp t = kT0 + k * 50000000LL;
      bag.write("/cam0", RosTime(t + 5), RawImage(t, k == 1 ? "bgr8" : "rgb8", rgb));
      sensor_msgs::CompressedImage c;
      c.header = Header(t, "cam");
      c.format = "mono8; png compressed";
      c.data = png;
      bag.write("/cam1/compressed", RosTime(t + 5), c);
    }
  }
  const RosbagImportReport report = Import(
      testing::RobotAndImuYaml("/imu", "  rate_hz: 100\n") +
          "cameras:\n  - {id: 0, topic: /cam0, frame: depth_camera_front_color_optical_frame}\n"
          "  - {id: 1, topic: /cam1/compressed, T_B_C: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],\n"
          "     intrinsics: [10, 10, 4, 3]}\n",
      "images");
  const Sequence seq = ReadSequence(dir_ + "/images");
  ASSERT_EQ(seq.images.size(), 6u);
  for (const CameraFrame& f : seq.images) {
    const cv::Mat read = cv::imread(f.image_path, cv::IMREAD_UNCHANGED);
    const int k = static_cast<int>((f.t_ns - kT0) / 50000000LL);
    if (f.camera_id == 1) {
      EXPECT_EQ(testing::ReadFile(f.image_path), std::string(png.begin(), png.end()));
      continue;
    }
    cv::Mat expected;  // PNGs hold BGR: rgb8 is swapped, bgr8 kept
    if (k == 1) {
      expected = rgb;
    } else {
      cv::cvtColor(rgb, expected, cv::COLOR_RGB2BGR);
    }
    ASSERT_EQ(read.type(), CV_8UC3);
    EXPECT_EQ(cv::norm(read, expected, cv::NORM_INF), 0.0) << f.image_path;
  }
  ASSERT_EQ(seq.calibration.cameras.size(), 2u);
  EXPECT_EQ(seq.calibration.cameras[0].width, 8);
  EXPECT_EQ(seq.calibration.cameras[1].height, 6);
  EXPECT_EQ(seq.calibration.cameras[1].fx, 10.0);
  EXPECT_THAT(report.fill_in, ::testing::Contains("cameras[0].intrinsics"));
  EXPECT_THAT(testing::ReadFile(dir_ + "/images/calibration.yaml"),
              HasSubstr("intrinsics: [4, 4, 3.5, 2.5]  # FILL IN"));
}

}  // namespace
}  // namespace vikd
