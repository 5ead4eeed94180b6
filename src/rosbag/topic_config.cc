#include "vikd/rosbag/topic_config.h"

#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "vikd/core/error.h"
#include "vikd/io/csv.h"
#include "vikd/io/yaml_utils.h"
#include "vikd/robot/robot_model.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

std::string Join(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& item : items) s += (s.empty() ? "" : ", ") + item;
  return s;
}

std::string RequiredText(const YamlMap& map, const std::string& key) {
  const std::string value = map.Required<std::string>(key);
  if (value.empty()) map.Fail(key, "expected a non-empty string");
  return value;
}

std::optional<BagStamp> OptionalTime(const YamlMap& map) {
  if (!map.Has("time")) return std::nullopt;
  const std::string value = map.Required<std::string>("time");
  if (value == "header") return BagStamp::kHeader;
  if (value == "receive") return BagStamp::kReceive;
  map.Fail("time",
           "expected 'header' (header.stamp) or 'receive' (bag record time), got '" + value + "'");
}

std::optional<double> OptionalPositive(const YamlMap& map, const std::string& key) {
  if (!map.Has(key)) return std::nullopt;
  return map.RequiredPositive(key);
}

std::optional<Eigen::Vector4d> OptionalVector4(const YamlMap& map, const std::string& key) {
  if (!map.Has(key)) return std::nullopt;
  const std::vector<double> v = map.RequiredFixedList<double>(key, 4);
  return Eigen::Vector4d(v[0], v[1], v[2], v[3]);
}

// `frame` (a URDF link) or `transform_key` (16 numbers, row-major): exactly one.
void ReadFrameOrTransform(const YamlMap& map, const std::string& transform_key, std::string* frame,
                          Eigen::Isometry3d* T) {
  const bool has_frame = map.Has("frame");
  if (has_frame == map.Has(transform_key)) {
    map.Fail(has_frame ? transform_key : "frame", "give exactly one of 'frame' (a URDF link) or '" +
                                                      transform_key + "' (16 numbers, row-major)");
  }
  if (has_frame) {
    *frame = RequiredText(map, "frame");
  } else {
    *T = map.RequiredRigidTransform(transform_key);
  }
}

// A YAML map of text to text, in document order.
std::vector<std::pair<std::string, std::string>> TextMap(const YamlMap& parent,
                                                         const std::string& key) {
  std::vector<std::pair<std::string, std::string>> out;
  const YamlMap map = parent.RequiredMap(key);
  std::set<std::string> seen;
  for (const std::string& k : map.Keys()) {
    if (!seen.insert(k).second) map.Fail(k, "duplicate key");
    out.emplace_back(k, RequiredText(map, k));
  }
  return out;
}

void ReadRobot(const YamlMap& top, const fs::path& dir, const TopicConfigLoadOptions& options,
               RosbagTopicConfig* c) {
  const auto robot = top.OptionalMap("robot");
  if (!robot) return;
  robot->RejectUnknownKeys({"urdf", "base_frame", "feet"});
  c->has_robot = true;
  fs::path urdf = options.urdf_override.empty() ? fs::path(RequiredText(*robot, "urdf"))
                                                : fs::path(options.urdf_override);
  if (urdf.is_relative() && options.urdf_override.empty()) urdf = dir / urdf;
  c->robot.urdf = fs::weakly_canonical(urdf).string();
  if (options.check_urdf && !fs::is_regular_file(c->robot.urdf)) {
    robot->Fail("urdf", "URDF file does not exist: " + c->robot.urdf +
                            " (relative paths are relative to the config file's folder)");
  }
  c->robot.base_frame = RequiredText(*robot, "base_frame");
  c->robot.feet = robot->Required<std::vector<std::string>>("feet");
  std::string why;
  if (!c->robot.IsValid(&why)) robot->Fail("feet", why);
}

void ReadImu(const YamlMap& top, ImuTopicConfig* c) {
  const YamlMap imu = top.RequiredMap("imu");
  imu.RejectUnknownKeys({"topic", "time", "frame", "T_B_I", "rate_hz", "gyroscope_noise_density",
                         "gyroscope_random_walk", "accelerometer_noise_density",
                         "accelerometer_random_walk"});
  c->topic = RequiredText(imu, "topic");
  c->time = OptionalTime(imu);
  ReadFrameOrTransform(imu, "T_B_I", &c->frame, &c->T_B_I);
  c->rate_hz = OptionalPositive(imu, "rate_hz");
  c->gyroscope_noise_density = OptionalPositive(imu, "gyroscope_noise_density");
  c->gyroscope_random_walk = OptionalPositive(imu, "gyroscope_random_walk");
  c->accelerometer_noise_density = OptionalPositive(imu, "accelerometer_noise_density");
  c->accelerometer_random_walk = OptionalPositive(imu, "accelerometer_random_walk");
}

void ReadJoints(const YamlMap& top, JointsTopicConfig* c) {
  const auto joints = top.OptionalMap("joints");
  if (!joints) return;
  joints->RejectUnknownKeys(
      {"topic", "time", "names", "ignore", "effort", "position_noise", "velocity_noise"});
  c->topic = RequiredText(*joints, "topic");
  c->time = OptionalTime(*joints);
  if (joints->Has("names")) c->names = TextMap(*joints, "names");
  c->ignore = joints->Optional<std::vector<std::string>>("ignore", {});
  c->effort = joints->Optional<bool>("effort", true);
  c->position_noise = OptionalPositive(*joints, "position_noise");
  c->velocity_noise = OptionalPositive(*joints, "velocity_noise");
}

// normal_axis: x, y, z, -x, -y, -z (the force component along the contact normal).
void ReadNormalAxis(const YamlMap& map, ContactsTopicConfig* c) {
  const std::string axis = map.Optional<std::string>("normal_axis", "z");
  const bool negative = !axis.empty() && axis[0] == '-';
  const std::string name = negative ? axis.substr(1) : axis;
  if (name != "x" && name != "y" && name != "z") {
    map.Fail("normal_axis", "expected one of x, y, z, -x, -y, -z, got '" + axis + "'");
  }
  c->normal_axis = name[0] - 'x';
  c->normal_sign = negative ? -1.0 : 1.0;
}

void ReadContacts(const YamlMap& top, ContactsTopicConfig* c) {
  const auto contacts = top.OptionalMap("contacts");
  if (!contacts) return;
  const std::string type = contacts->Required<std::string>("type");
  if (type == "probability") {
    contacts->RejectUnknownKeys({"type", "time", "topic", "order", "threshold"});
    c->kind = ContactsTopicConfig::Kind::kProbability;
    c->topic = RequiredText(*contacts, "topic");
    c->order = contacts->Optional<std::vector<std::string>>("order", {});
    c->threshold = contacts->Optional<double>("threshold", c->threshold);
    if (!(c->threshold > 0.0 && c->threshold < 1.0)) {
      contacts->Fail("threshold", "expected a probability in (0, 1)");
    }
  } else if (type == "force") {
    contacts->RejectUnknownKeys(
        {"type", "time", "topics", "normal_axis", "threshold_n", "hysteresis_n"});
    c->kind = ContactsTopicConfig::Kind::kForce;
    c->force_topics = TextMap(*contacts, "topics");
    ReadNormalAxis(*contacts, c);
    c->threshold_n = contacts->RequiredPositive("threshold_n");
    c->hysteresis_n = contacts->Required<double>("hysteresis_n");
    if (!(c->hysteresis_n >= 0.0)) contacts->Fail("hysteresis_n", "expected a number >= 0 [N]");
  } else {
    contacts->Fail("type",
                   "expected 'probability' (std_msgs/Float64MultiArray) or 'force' "
                   "(geometry_msgs/WrenchStamped per foot), got '" +
                       type + "'");
  }
  c->time = OptionalTime(*contacts);
}

void ReadGroundTruth(const YamlMap& top, GroundTruthTopicConfig* c) {
  const auto gt = top.OptionalMap("groundtruth");
  if (!gt) return;
  gt->RejectUnknownKeys({"topic", "time", "frame", "parent_frame", "child_frame", "velocity"});
  c->topic = RequiredText(*gt, "topic");
  c->time = OptionalTime(*gt);
  c->frame = gt->Optional<std::string>("frame", c->frame);
  if (c->frame.empty()) gt->Fail("frame", "expected base, imu or a URDF link");
  c->parent_frame = gt->Optional<std::string>("parent_frame", "");
  c->child_frame = gt->Optional<std::string>("child_frame", "");
  if (c->parent_frame.empty() != c->child_frame.empty()) {
    gt->Fail(c->parent_frame.empty() ? "parent_frame" : "child_frame",
             "give both parent_frame and child_frame, or neither");
  }
  c->velocity = gt->Optional<bool>("velocity", false);
}

void ReadCameras(const YamlMap& top, std::vector<CameraTopicConfig>* cameras) {
  if (!top.Has("cameras")) return;
  std::set<int> ids;
  for (const YamlMap& cam : top.RequiredMapList("cameras")) {
    cam.RejectUnknownKeys(
        {"id", "topic", "time", "frame", "T_B_C", "intrinsics", "distortion", "pixel_noise"});
    CameraTopicConfig c;
    c.id = cam.Required<int>("id");
    if (c.id < 0 || !ids.insert(c.id).second) cam.Fail("id", "expected a unique integer >= 0");
    c.topic = RequiredText(cam, "topic");
    c.time = OptionalTime(cam);
    ReadFrameOrTransform(cam, "T_B_C", &c.frame, &c.T_B_C);
    c.intrinsics = OptionalVector4(cam, "intrinsics");
    if (c.intrinsics && !((*c.intrinsics)[0] > 0 && (*c.intrinsics)[1] > 0)) {
      cam.Fail("intrinsics", "expected fx, fy > 0");
    }
    c.distortion = OptionalVector4(cam, "distortion");
    c.pixel_noise = cam.OptionalPositive("pixel_noise", c.pixel_noise);
    cameras->push_back(c);
  }
}

// A frame named in the config must be a URDF link rigidly attached to the base.
void CheckRigidLink(const YamlMap& map, const std::string& key, const std::string& link,
                    const RobotModel& robot, const std::string& urdf) {
  if (!robot.HasLink(link)) {
    map.Fail(key, "expected a link of the URDF " + urdf + ", got '" + link + "' (unknown frame)");
  }
  bool moves = false;
  robot.LinkPoseAtZero(link, &moves);
  if (moves) {
    map.Fail(key, "expected a link rigidly attached to the base '" + robot.base_frame() +
                      "', got '" + link + "', which moves with joints");
  }
}

void CheckFeet(const YamlMap& contacts, const std::string& key,
               const std::vector<std::string>& named, const std::vector<std::string>& feet) {
  const std::set<std::string> configured(feet.begin(), feet.end());
  std::set<std::string> seen;
  for (const std::string& foot : named) {
    if (!configured.count(foot) || !seen.insert(foot).second) {
      contacts.Fail(
          key, "expected each foot of robot.feet (" + Join(feet) + ") once, got '" + foot + "'");
    }
  }
  if (seen.size() != configured.size()) {
    contacts.Fail(key, "expected every foot of robot.feet (" + Join(feet) + "), got " +
                           std::to_string(seen.size()) + " of them");
  }
}

// Frames, joints and feet against the robot section (and the URDF, when it is checked).
void CheckAgainstRobot(const YamlMap& top, const RosbagTopicConfig& c, bool check_urdf) {
  const bool legs = !c.joints.topic.empty() || c.contacts.kind != ContactsTopicConfig::Kind::kNone;
  if (!c.has_robot) {
    if (legs)
      top.Fail("robot", "joints and contacts need a robot section (urdf, base_frame, feet)");
    if (!c.imu.frame.empty())
      top.RequiredMap("imu").Fail("frame",
                                  "a URDF link needs a robot "
                                  "section; give T_B_I instead");
    for (size_t i = 0; i < c.cameras.size(); ++i) {
      if (!c.cameras[i].frame.empty()) top.Fail("cameras", "a URDF link needs a robot section");
    }
    if (!c.groundtruth.topic.empty() && c.groundtruth.frame != "base" &&
        c.groundtruth.frame != "imu") {
      top.RequiredMap("groundtruth").Fail("frame", "without a robot section: base or imu");
    }
    return;
  }
  if (c.contacts.kind != ContactsTopicConfig::Kind::kNone) {
    const YamlMap contacts = top.RequiredMap("contacts");
    if (c.contacts.kind == ContactsTopicConfig::Kind::kForce) {
      std::vector<std::string> feet;
      for (const auto& [foot, topic] : c.contacts.force_topics) feet.push_back(foot);
      CheckFeet(contacts, "topics", feet, c.robot.feet);
    } else if (!c.contacts.order.empty()) {
      CheckFeet(contacts, "order", c.contacts.order, c.robot.feet);
    }
  }
  if (!check_urdf) return;
  const RobotModel robot = [&] {
    try {
      return RobotModel::FromUrdfFile(c.robot.urdf, c.robot.base_frame, c.robot.feet);
    } catch (const InputError& e) {
      top.Fail("robot", std::string("cannot build the robot model: ") + e.what());
    }
  }();
  if (!c.imu.frame.empty())
    CheckRigidLink(top.RequiredMap("imu"), "frame", c.imu.frame, robot, c.robot.urdf);
  const std::vector<YamlMap> cameras =
      top.Has("cameras") ? top.RequiredMapList("cameras") : std::vector<YamlMap>{};
  for (size_t i = 0; i < c.cameras.size(); ++i) {
    if (!c.cameras[i].frame.empty()) {
      CheckRigidLink(cameras[i], "frame", c.cameras[i].frame, robot, c.robot.urdf);
    }
  }
  const std::string& gt = c.groundtruth.frame;
  if (!c.groundtruth.topic.empty() && gt != "base" && gt != "imu") {
    CheckRigidLink(top.RequiredMap("groundtruth"), "frame", gt, robot, c.robot.urdf);
  }
  if (!c.joints.topic.empty()) {
    const YamlMap joints = top.RequiredMap("joints");
    for (const auto& [bag_name, urdf_name] : c.joints.names) {
      if (!robot.HasJoint(urdf_name)) {
        joints.Fail("names", "'" + bag_name + "' maps to '" + urdf_name +
                                 "', which is not a joint of the URDF " + c.robot.urdf);
      }
    }
  }
}

}  // namespace

bool RosbagTopicConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (imu.topic.empty()) return fail("imu.topic: expected a topic");
  if (has_robot && !robot.IsValid(why)) return false;
  const bool legs = !joints.topic.empty() || contacts.kind != ContactsTopicConfig::Kind::kNone;
  if (legs && !has_robot) return fail("joints and contacts need a robot section");
  if (contacts.kind == ContactsTopicConfig::Kind::kProbability && contacts.topic.empty()) {
    return fail("contacts.topic: expected a topic");
  }
  if (contacts.kind == ContactsTopicConfig::Kind::kForce &&
      (contacts.force_topics.empty() || !(contacts.threshold_n > 0.0) ||
       !(contacts.hysteresis_n >= 0.0))) {
    return fail("contacts: force needs topics, threshold_n > 0 and hysteresis_n >= 0");
  }
  if (contacts.normal_axis < 0 || contacts.normal_axis > 2) {
    return fail("contacts.normal_axis: expected 0, 1 or 2");
  }
  if (!groundtruth.topic.empty() && groundtruth.frame.empty()) {
    return fail("groundtruth.frame: expected base, imu or a URDF link");
  }
  std::set<int> ids;
  for (const CameraTopicConfig& cam : cameras) {
    if (cam.topic.empty() || cam.id < 0 || !ids.insert(cam.id).second) {
      return fail("cameras: expected unique ids >= 0, each with a topic");
    }
  }
  return true;
}

bool TopicConfigLoadOptions::IsValid(std::string* why) const {
  if (!check_urdf && !urdf_override.empty()) {
    if (why) *why = "urdf_override needs check_urdf (the override is only used to check)";
    return false;
  }
  return true;
}

RosbagTopicConfig LoadRosbagTopicConfig(const std::string& path,
                                        const TopicConfigLoadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(path, 0, "", why);
  const YamlMap top(LoadYamlFile(path), path);
  top.RejectUnknownKeys({"name", "description", "tags", "time", "robot", "imu", "joints",
                         "contacts", "groundtruth", "cameras"});
  RosbagTopicConfig c;
  c.path = fs::absolute(path).string();
  c.name = top.Optional<std::string>("name", "");
  c.description = top.Optional<std::string>("description", "");
  c.tags = top.Optional<std::vector<std::string>>("tags", {});
  c.time = OptionalTime(top).value_or(BagStamp::kHeader);
  ReadRobot(top, fs::absolute(path).parent_path(), options, &c);
  ReadImu(top, &c.imu);
  ReadJoints(top, &c.joints);
  ReadContacts(top, &c.contacts);
  ReadGroundTruth(top, &c.groundtruth);
  ReadCameras(top, &c.cameras);
  CheckAgainstRobot(top, c, options.check_urdf);
  if (!c.IsValid(&why)) throw InputError(path, 0, "", why);
  return c;
}

}  // namespace vikd
