#include "collectors.h"

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64MultiArray.h>
#include <tf2_msgs/TFMessage.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string_view>

#include "vikd/io/csv.h"

namespace vikd::rosbag_internal {
namespace {

namespace fs = std::filesystem;

std::string TopicOf(const BagMessage& m) { return m.instance->getTopic(); }

[[noreturn]] void FailMessage(const BagMessage& m, const std::string& what) {
  throw InputError(*m.bag, 0, "",
                   "topic '" + TopicOf(m) + "', message at " + std::to_string(m.receive_ns) +
                       " ns (record time): " + what);
}

Eigen::Vector3d ToVector(const geometry_msgs::Vector3& v) { return {v.x, v.y, v.z}; }
Eigen::Vector3d ToVector(const geometry_msgs::Point& v) { return {v.x, v.y, v.z}; }
Eigen::Quaterniond ToQuaternion(const geometry_msgs::Quaternion& q) {
  return Eigen::Quaterniond(q.w, q.x, q.y, q.z);
}

// Bitwise-equal vectors (NaN-free inputs; sizes may differ).
bool Same(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

size_t HashBytes(const std::vector<uint8_t>& data) {
  return std::hash<std::string_view>()(
      std::string_view(reinterpret_cast<const char*>(data.data()), data.size()));
}

}  // namespace

Timestamp StampOf(const BagMessage& m, const ros::Time& header_stamp, BagStamp time) {
  return time == BagStamp::kHeader ? ToNanoseconds(header_stamp) : m.receive_ns;
}

std::string BareFrame(const std::string& frame) {
  return !frame.empty() && frame[0] == '/' ? frame.substr(1) : frame;
}

// ---------------------------------------------------------------------------------------------
// IMU

void ImuCollector::Add(const BagMessage& m) {
  const auto msg = Decode<sensor_msgs::Imu>(m);
  Item<ImuSample> item;
  item.bag = m.bag;
  item.sample.t_ns = StampOf(m, msg->header.stamp, time_);
  item.sample.gyro = ToVector(msg->angular_velocity);
  item.sample.accel = ToVector(msg->linear_acceleration);
  if (!item.sample.gyro.allFinite() || !item.sample.accel.allFinite()) {
    FailMessage(m, "angular_velocity / linear_acceleration not finite");
  }
  if (frame_ids_.size() < 8) frame_ids_.insert(BareFrame(msg->header.frame_id));
  items_.push_back(std::move(item));
}

std::vector<ImuSample> ImuCollector::Finish(RosbagStreamReport* report,
                                            std::vector<std::string>* warnings) {
  report->messages = static_cast<int64_t>(items_.size());
  // The header's frame is a name in the robot's TF tree, which usually but not always matches
  // the URDF link: a mismatch is worth a warning, not an error.
  for (const std::string& frame : frame_ids_) {
    if (!config_.frame.empty() && !frame.empty() && frame != config_.frame) {
      warnings->push_back("imu: messages of " + config_.topic + " have header.frame_id '" + frame +
                          "', the config names imu.frame '" + config_.frame + "'");
    }
  }
  return SortAndDeduplicate(
      std::move(items_),
      [](const ImuSample& a, const ImuSample& b) { return a.gyro == b.gyro && a.accel == b.accel; },
      config_.topic, report);
}

// ---------------------------------------------------------------------------------------------
// Joints

JointsCollector::JointsCollector(const JointsTopicConfig& config, BagStamp time)
    : config_(config), time_(time), ignore_(config.ignore.begin(), config.ignore.end()) {
  for (const auto& [bag_name, urdf_name] : config.names) rename_[bag_name] = urdf_name;
}

void JointsCollector::SetColumns(const BagMessage& m, const std::vector<std::string>& names,
                                 size_t velocities, size_t efforts) {
  first_bag_ = m.bag;
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (ignore_.count(name)) continue;
    const auto it = rename_.find(name);
    const std::string column = it == rename_.end() ? name : it->second;
    if (!seen.insert(column).second) FailMessage(m, "joint '" + column + "' appears twice");
    bag_columns_.push_back(name);
    columns_.push_back(column);
  }
  if (columns_.empty()) FailMessage(m, "no joints (after joints.ignore)");
  has_velocity_ = velocities == names.size();
  has_effort_ = config_.effort && efforts == names.size();
}

void JointsCollector::Add(const BagMessage& m) {
  const auto msg = Decode<sensor_msgs::JointState>(m);
  const size_t n = msg->name.size();
  if (msg->position.size() != n || (!msg->velocity.empty() && msg->velocity.size() != n) ||
      (!msg->effort.empty() && msg->effort.size() != n)) {
    FailMessage(m,
                "expected position (and velocity, effort when present) with one value per "
                "name, got " +
                    std::to_string(n) + " names, " + std::to_string(msg->position.size()) +
                    " positions, " + std::to_string(msg->velocity.size()) + " velocities, " +
                    std::to_string(msg->effort.size()) + " efforts");
  }
  if (columns_.empty()) SetColumns(m, msg->name, msg->velocity.size(), msg->effort.size());
  if ((has_velocity_ && msg->velocity.empty()) || (has_effort_ && msg->effort.empty())) {
    FailMessage(m, "velocity or effort missing, but the first message had them");
  }
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < n; ++i) index[msg->name[i]] = i;
  Item<JointState> item;
  item.bag = m.bag;
  JointState& s = item.sample;
  s.t_ns = StampOf(m, msg->header.stamp, time_);
  const int k = static_cast<int>(columns_.size());
  s.q.resize(k);
  if (has_velocity_) s.dq.resize(k);
  if (has_effort_) s.tau.resize(k);
  for (int c = 0; c < k; ++c) {
    const auto it = index.find(bag_columns_[c]);
    if (it == index.end()) {
      FailMessage(m, "joint '" + bag_columns_[c] +
                         "' is missing (every message must carry the joints of the first)");
    }
    s.q[c] = msg->position[it->second];
    if (has_velocity_) s.dq[c] = msg->velocity[it->second];
    if (has_effort_) s.tau[c] = msg->effort[it->second];
  }
  if (index.size() != n) FailMessage(m, "a joint name appears twice");
  const auto kept = std::count_if(msg->name.begin(), msg->name.end(),
                                  [this](const std::string& name) { return !ignore_.count(name); });
  if (kept != k) FailMessage(m, "other joints than the first message (add them to joints.ignore)");
  if (!s.q.allFinite() || !s.dq.allFinite() || !s.tau.allFinite()) {
    FailMessage(m, "position, velocity or effort not finite");
  }
  items_.push_back(std::move(item));
}

JointTable JointsCollector::Finish(const RobotModel* robot, RosbagStreamReport* report) {
  report->messages = static_cast<int64_t>(items_.size());
  JointTable table;
  table.names = columns_;
  table.has_velocity = has_velocity_;
  table.has_torque = has_effort_;
  if (robot != nullptr) {
    const std::string where = "topic '" + config_.topic + "' (joints.topic): ";
    for (size_t c = 0; c < columns_.size(); ++c) {
      if (!robot->HasJoint(columns_[c])) {
        throw InputError(*first_bag_, 0, "",
                         where + "joint '" + bag_columns_[c] + "'" +
                             (bag_columns_[c] != columns_[c] ? " (-> '" + columns_[c] + "')" : "") +
                             " is not a joint of the URDF; map it in joints.names or drop it with "
                             "joints.ignore");
      }
    }
    for (const std::string& joint : robot->AllLegJointNames()) {
      if (table.IndexOf(joint) < 0) {
        throw InputError(*first_bag_, 0, "",
                         where + "no joint maps to the leg joint '" + joint +
                             "' of the URDF (joints.names maps bag names to URDF joints)");
      }
    }
  }
  table.samples = SortAndDeduplicate(
      std::move(items_),
      [](const JointState& a, const JointState& b) {
        return Same(a.q, b.q) && Same(a.dq, b.dq) && Same(a.tau, b.tau);
      },
      config_.topic, report);
  return table;
}

// ---------------------------------------------------------------------------------------------
// Contacts

ContactArrayCollector::ContactArrayCollector(const ContactsTopicConfig& config,
                                             std::vector<std::string> feet, BagStamp time)
    : config_(config), feet_(std::move(feet)), time_(time) {}

void ContactArrayCollector::Add(const BagMessage& m) {
  if (time_ != BagStamp::kReceive) {
    FailMessage(m, "std_msgs/Float64MultiArray has no header stamp; set contacts.time: receive");
  }
  const auto msg = Decode<std_msgs::Float64MultiArray>(m);
  const size_t offset = msg->layout.data_offset;
  if (msg->data.size() < offset || msg->data.size() - offset != feet_.size()) {
    FailMessage(m, "expected " + std::to_string(feet_.size()) + " values (one per foot of " +
                       "contacts.order / robot.feet), got " +
                       std::to_string(msg->data.size() - std::min(offset, msg->data.size())));
  }
  Item<ContactState> item;
  item.bag = m.bag;
  item.sample.t_ns = m.receive_ns;
  item.sample.values.resize(static_cast<int>(feet_.size()));
  for (size_t i = 0; i < feet_.size(); ++i) {
    const double p = msg->data[offset + i];
    if (!(p >= 0.0 && p <= 1.0)) {
      FailMessage(
          m, "contact probability of " + feet_[i] + " must be in [0, 1], got " + FormatDouble(p));
    }
    item.sample.values[static_cast<int>(i)] = p;
  }
  items_.push_back(std::move(item));
}

ContactTable ContactArrayCollector::Finish(RosbagStreamReport* report) {
  report->messages = static_cast<int64_t>(items_.size());
  ContactTable table;
  table.feet = feet_;
  table.samples = SortAndDeduplicate(
      std::move(items_),
      [](const ContactState& a, const ContactState& b) { return Same(a.values, b.values); },
      config_.topic, report);
  return table;
}

FootForceCollector::FootForceCollector(const ContactsTopicConfig& config, BagStamp time)
    : config_(config), time_(time), per_foot_(config.force_topics.size()) {
  for (size_t i = 0; i < config.force_topics.size(); ++i) {
    foot_of_topic_[config.force_topics[i].second] = static_cast<int>(i);
  }
}

void FootForceCollector::Add(const BagMessage& m) {
  const auto msg = Decode<geometry_msgs::WrenchStamped>(m);
  const Eigen::Vector3d f = ToVector(msg->wrench.force);
  if (!f.allFinite()) FailMessage(m, "force not finite");
  Item<Force> item;
  item.bag = m.bag;
  item.sample.t_ns = StampOf(m, msg->header.stamp, time_);
  // Negation is exact, so forces survive the round trip bit for bit.
  item.sample.value = config_.normal_sign * f[config_.normal_axis];
  per_foot_[foot_of_topic_.at(TopicOf(m))].push_back(item);
}

ContactTable FootForceCollector::Finish(const std::string& bags, RosbagStreamReport* report) {
  const size_t feet = per_foot_.size();
  std::vector<std::vector<Force>> forces(feet);
  for (size_t i = 0; i < feet; ++i) {
    report->messages += static_cast<int64_t>(per_foot_[i].size());
    RosbagStreamReport foot_report;
    forces[i] = SortAndDeduplicate(
        std::move(per_foot_[i]), [](const Force& a, const Force& b) { return a.value == b.value; },
        config_.force_topics[i].second, &foot_report);
    report->duplicates += foot_report.duplicates;
  }
  // One row per stamp that every foot has: the estimators read all feet at once, and a
  // synchronized state publisher stamps all feet alike. Other stamps are counted as dropped.
  ContactTable table;
  for (const auto& [foot, topic] : config_.force_topics) table.feet.push_back(foot);
  std::vector<size_t> next(feet, 0);
  for (const Force& f0 : forces[0]) {
    ContactState row;
    row.t_ns = f0.t_ns;
    row.values.resize(static_cast<int>(feet));
    row.values[0] = f0.value;
    bool complete = true;
    for (size_t i = 1; i < feet; ++i) {
      while (next[i] < forces[i].size() && forces[i][next[i]].t_ns < f0.t_ns) ++next[i];
      if (next[i] == forces[i].size() || forces[i][next[i]].t_ns != f0.t_ns) {
        complete = false;
        break;
      }
      row.values[static_cast<int>(i)] = forces[i][next[i]].value;
    }
    if (complete) table.samples.push_back(std::move(row));
  }
  int64_t all = 0;
  for (const auto& f : forces) all += static_cast<int64_t>(f.size());
  report->samples = static_cast<int64_t>(table.samples.size());
  report->dropped = all - report->samples * static_cast<int64_t>(feet);
  if (table.samples.empty()) {
    throw InputError(bags, 0, "",
                     "contacts: the foot force topics share no stamp (each row needs "
                     "the same header.stamp on every foot's topic)");
  }
  report->t_first_ns = table.samples.front().t_ns;
  report->t_last_ns = table.samples.back().t_ns;
  return table;
}

// ---------------------------------------------------------------------------------------------
// Ground truth

void GroundTruthCollector::AddPose(const BagMessage& m, Timestamp t_ns, const std::string& parent,
                                   const std::string& child, const Eigen::Vector3d& p,
                                   const Eigen::Quaterniond& q, const Eigen::Vector3d* v_child) {
  if (!config_.parent_frame.empty() &&
      (BareFrame(parent) != BareFrame(config_.parent_frame) ||
       (!child.empty() && BareFrame(child) != BareFrame(config_.child_frame)))) {
    FailMessage(m, "frames '" + parent + "' -> '" + child + "', the config names '" +
                       config_.parent_frame + "' -> '" + config_.child_frame + "'");
  }
  Item<GroundTruthState> item;
  item.bag = m.bag;
  item.sample.t_ns = t_ns;
  item.sample.p_W = p;
  item.sample.q_W = q;
  if (!p.allFinite() || !q.coeffs().allFinite()) FailMessage(m, "pose not finite");
  if (v_child != nullptr && config_.velocity) {
    item.sample.has_velocity = true;
    item.sample.v_W = q.normalized() * *v_child;
  }
  items_.push_back(std::move(item));
}

void GroundTruthCollector::Add(const BagMessage& m) {
  const std::string& type = m.instance->getDataType();
  if (type == "geometry_msgs/PoseStamped") {
    const auto msg = Decode<geometry_msgs::PoseStamped>(m);
    AddPose(m, StampOf(m, msg->header.stamp, time_), msg->header.frame_id, "",
            ToVector(msg->pose.position), ToQuaternion(msg->pose.orientation), nullptr);
  } else if (type == "geometry_msgs/PoseWithCovarianceStamped") {
    const auto msg = Decode<geometry_msgs::PoseWithCovarianceStamped>(m);
    AddPose(m, StampOf(m, msg->header.stamp, time_), msg->header.frame_id, "",
            ToVector(msg->pose.pose.position), ToQuaternion(msg->pose.pose.orientation), nullptr);
  } else if (type == "geometry_msgs/TransformStamped") {
    const auto msg = Decode<geometry_msgs::TransformStamped>(m);
    AddPose(m, StampOf(m, msg->header.stamp, time_), msg->header.frame_id, msg->child_frame_id,
            ToVector(msg->transform.translation), ToQuaternion(msg->transform.rotation), nullptr);
  } else if (type == "nav_msgs/Odometry") {
    const auto msg = Decode<nav_msgs::Odometry>(m);
    const Eigen::Vector3d v_child = ToVector(msg->twist.twist.linear);
    AddPose(m, StampOf(m, msg->header.stamp, time_), msg->header.frame_id, msg->child_frame_id,
            ToVector(msg->pose.pose.position), ToQuaternion(msg->pose.pose.orientation), &v_child);
  } else {  // tf2_msgs/TFMessage: the configured pair only, each transform with its own stamp
    const auto msg = Decode<tf2_msgs::TFMessage>(m);
    for (const geometry_msgs::TransformStamped& t : msg->transforms) {
      const std::string parent = BareFrame(t.header.frame_id);
      const std::string child = BareFrame(t.child_frame_id);
      if (parent != BareFrame(config_.parent_frame) || child != BareFrame(config_.child_frame)) {
        if (tf_pairs_seen_.size() < 32) tf_pairs_seen_.insert(parent + " -> " + child);
        continue;
      }
      AddPose(m, StampOf(m, t.header.stamp, time_), parent, child,
              ToVector(t.transform.translation), ToQuaternion(t.transform.rotation), nullptr);
    }
  }
}

std::vector<GroundTruthState> GroundTruthCollector::Finish(const std::string& bags,
                                                           RosbagStreamReport* report) {
  report->messages = static_cast<int64_t>(items_.size());
  if (items_.empty()) {
    std::string seen;
    for (const std::string& pair : tf_pairs_seen_) seen += (seen.empty() ? "" : ", ") + pair;
    throw InputError(bags, 0, "",
                     "topic '" + config_.topic + "' (groundtruth.topic) is empty for the frames " +
                         config_.parent_frame + " -> " + config_.child_frame +
                         ": no transform between them (transforms there: " + seen + ")");
  }
  return SortAndDeduplicate(
      std::move(items_),
      [](const GroundTruthState& a, const GroundTruthState& b) {
        return a.p_W == b.p_W && a.q_W.coeffs() == b.q_W.coeffs() && a.v_W == b.v_W;
      },
      config_.topic, report);
}

// ---------------------------------------------------------------------------------------------
// Images

ImageCollector::ImageCollector(const CameraTopicConfig& config, BagStamp time,
                               const std::string& out_dir)
    : config_(config),
      time_(time),
      data_dir_((fs::path(out_dir) / ("cam" + std::to_string(config.id)) / "data").string()) {
  std::error_code ec;
  fs::create_directories(data_dir_, ec);
  if (ec) throw InputError(data_dir_, 0, "", "cannot create folder: " + ec.message());
}

bool ImageCollector::IsNew(const BagMessage& m, Timestamp t_ns, size_t hash) {
  const auto [it, inserted] = hash_of_stamp_.emplace(t_ns, hash);
  if (inserted) return true;
  if (it->second != hash)
    FailMessage(m, "two different images with the stamp " + std::to_string(t_ns));
  ++duplicates_;
  return false;
}

void ImageCollector::CheckSize(const BagMessage& m, int width, int height) {
  if (width <= 0 || height <= 0) FailMessage(m, "empty image");
  if (width_ == 0) {
    width_ = width;
    height_ = height;
  } else if (width != width_ || height != height_) {
    FailMessage(m, "image of " + std::to_string(width) + "x" + std::to_string(height) +
                       ", the first was " + std::to_string(width_) + "x" + std::to_string(height_));
  }
}

void ImageCollector::Record(const BagMessage& m, Timestamp t_ns, const std::string& file_name) {
  Item<CameraFrame> item;
  item.bag = m.bag;
  item.sample.t_ns = t_ns;
  item.sample.camera_id = config_.id;
  item.sample.image_path = (fs::path(data_dir_) / file_name).string();
  items_.push_back(std::move(item));
}

void ImageCollector::Add(const BagMessage& m) {
  if (m.instance->getDataType() == "sensor_msgs/CompressedImage") {
    const auto msg = Decode<sensor_msgs::CompressedImage>(m);
    const Timestamp t = StampOf(m, msg->header.stamp, time_);
    std::string format = msg->format;
    std::transform(format.begin(), format.end(), format.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    const bool png = format.find("png") != std::string::npos;
    if (!png && format.find("jpeg") == std::string::npos &&
        format.find("jpg") == std::string::npos) {
      FailMessage(m, "compressed format '" + msg->format + "': expected jpeg or png");
    }
    if (!IsNew(m, t, HashBytes(msg->data))) return;
    if (width_ == 0) {  // the first image gives the resolution; the rest are not decoded
      const cv::Mat image = cv::imdecode(msg->data, cv::IMREAD_UNCHANGED);
      if (image.empty()) FailMessage(m, "the compressed image does not decode");
      CheckSize(m, image.cols, image.rows);
    }
    const std::string name = std::to_string(t) + (png ? ".png" : ".jpg");
    std::ofstream out(fs::path(data_dir_) / name, std::ios::binary);
    out.write(reinterpret_cast<const char*>(msg->data.data()),
              static_cast<std::streamsize>(msg->data.size()));
    if (!out) FailMessage(m, "cannot write " + (fs::path(data_dir_) / name).string());
    Record(m, t, name);
    return;
  }
  const auto msg = Decode<sensor_msgs::Image>(m);
  const Timestamp t = StampOf(m, msg->header.stamp, time_);
  const int w = static_cast<int>(msg->width), h = static_cast<int>(msg->height);
  int type = 0;
  if (msg->encoding == "mono8") {
    type = CV_8UC1;
  } else if (msg->encoding == "bgr8" || msg->encoding == "rgb8") {
    type = CV_8UC3;
  } else {
    FailMessage(m, "image encoding '" + msg->encoding + "': expected mono8, bgr8 or rgb8");
  }
  CheckSize(m, w, h);
  const size_t row = static_cast<size_t>(w) * (type == CV_8UC1 ? 1 : 3);
  if (msg->step < row || msg->data.size() < static_cast<size_t>(msg->step) * (h - 1) + row) {
    FailMessage(m, "image data shorter than height x step");
  }
  if (!IsNew(m, t, HashBytes(msg->data))) return;
  cv::Mat image(h, w, type, const_cast<uint8_t*>(msg->data.data()), msg->step);
  cv::Mat bgr;
  if (msg->encoding == "rgb8") {
    cv::cvtColor(image, bgr, cv::COLOR_RGB2BGR);
  } else {
    bgr = image;
  }
  const std::string name = std::to_string(t) + ".png";
  if (!cv::imwrite((fs::path(data_dir_) / name).string(), bgr)) {
    FailMessage(m, "cannot write " + (fs::path(data_dir_) / name).string());
  }
  Record(m, t, name);
}

std::vector<CameraFrame> ImageCollector::Finish(RosbagStreamReport* report) {
  report->messages = static_cast<int64_t>(items_.size()) + duplicates_;
  // Duplicates were skipped while reading, so only the sort remains.
  std::vector<CameraFrame> frames = SortAndDeduplicate(
      std::move(items_), [](const CameraFrame&, const CameraFrame&) { return true; }, config_.topic,
      report);
  report->duplicates = duplicates_;
  return frames;
}

}  // namespace vikd::rosbag_internal
