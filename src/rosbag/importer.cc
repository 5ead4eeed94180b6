#include "vikd/rosbag/importer.h"

#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "bag_set.h"
#include "calibration_skeleton.h"
#include "collectors.h"
#include "vikd/core/error.h"
#include "vikd/io/calibration.h"
#include "vikd/io/sequence.h"
#include "vikd/robot/robot_model.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using rosbag_internal::BagMessage;
using rosbag_internal::TopicUse;

const std::vector<std::string> kGroundTruthTypes = {
    "geometry_msgs/PoseStamped", "geometry_msgs/PoseWithCovarianceStamped",
    "geometry_msgs/TransformStamped", "nav_msgs/Odometry", "tf2_msgs/TFMessage"};

std::vector<TopicUse> TopicUses(const RosbagTopicConfig& c) {
  std::vector<TopicUse> uses = {{c.imu.topic, "imu.topic", {"sensor_msgs/Imu"}}};
  if (!c.joints.topic.empty()) {
    uses.push_back({c.joints.topic, "joints.topic", {"sensor_msgs/JointState"}});
  }
  if (c.contacts.kind == ContactsTopicConfig::Kind::kProbability) {
    uses.push_back({c.contacts.topic, "contacts.topic", {"std_msgs/Float64MultiArray"}});
  }
  if (c.contacts.kind == ContactsTopicConfig::Kind::kForce) {
    for (const auto& [foot, topic] : c.contacts.force_topics) {
      uses.push_back({topic, "contacts.topics." + foot, {"geometry_msgs/WrenchStamped"}});
    }
  }
  if (!c.groundtruth.topic.empty()) {
    uses.push_back({c.groundtruth.topic, "groundtruth.topic", kGroundTruthTypes});
  }
  for (size_t i = 0; i < c.cameras.size(); ++i) {
    uses.push_back({c.cameras[i].topic,
                    "cameras[" + std::to_string(i) + "].topic",
                    {"sensor_msgs/Image", "sensor_msgs/CompressedImage"}});
  }
  return uses;
}

// Settings that depend on the topic's type in the bag.
void CheckGroundTruthType(const RosbagTopicConfig& c, const rosbag_internal::BagSet& bags) {
  if (c.groundtruth.topic.empty()) return;
  const std::string type = bags.TypeOf(c.groundtruth.topic);
  const std::string name = "topic '" + c.groundtruth.topic + "' (groundtruth.topic, " + type + ")";
  if (type == "tf2_msgs/TFMessage" && c.groundtruth.parent_frame.empty()) {
    throw InputError(c.path, 0, "groundtruth.parent_frame",
                     name + ": a TF topic needs parent_frame and child_frame");
  }
  if (c.groundtruth.velocity && type != "nav_msgs/Odometry") {
    throw InputError(c.path, 0, "groundtruth.velocity",
                     name + ": velocity is only available from nav_msgs/Odometry");
  }
}

void PrepareOutDir(const std::string& out_dir, bool overwrite) {
  std::error_code ec;
  if (fs::exists(out_dir) && !fs::is_directory(out_dir)) {
    throw InputError(out_dir, 0, "", "output path exists and is not a folder");
  }
  if (fs::is_directory(out_dir) && !fs::is_empty(out_dir) && !overwrite) {
    throw InputError(out_dir, 0, "",
                     "output folder is not empty (allow it with overwrite / --overwrite)");
  }
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(out_dir, 0, "", "cannot create the output folder: " + ec.message());
}

std::optional<RobotModel> MakeRobot(const RosbagTopicConfig& c) {
  if (!c.has_robot) return std::nullopt;
  try {
    return RobotModel::FromUrdfFile(c.robot.urdf, c.robot.base_frame, c.robot.feet);
  } catch (const InputError& e) {
    throw InputError(c.path, 0, "robot", std::string("cannot build the robot model: ") + e.what());
  }
}

std::string SequenceName(const RosbagTopicConfig& c, const std::string& out_dir) {
  if (!c.name.empty()) return c.name;
  const fs::path p = fs::absolute(out_dir).lexically_normal();
  const std::string name = p.filename().string();
  return name.empty() ? p.parent_path().filename().string() : name;
}

// The collectors of one import and the dispatch of messages to them.
struct Collectors {
  std::unique_ptr<rosbag_internal::ImuCollector> imu;
  std::unique_ptr<rosbag_internal::JointsCollector> joints;
  std::unique_ptr<rosbag_internal::ContactArrayCollector> contact_array;
  std::unique_ptr<rosbag_internal::FootForceCollector> foot_forces;
  std::unique_ptr<rosbag_internal::GroundTruthCollector> groundtruth;
  std::vector<std::unique_ptr<rosbag_internal::ImageCollector>> cameras;
  std::map<std::string, std::vector<std::function<void(const BagMessage&)>>> handlers;

  template <typename C>
  void On(const std::string& topic, C* collector) {
    handlers[topic].push_back([collector](const BagMessage& m) { collector->Add(m); });
  }
};

void MakeCollectors(const RosbagTopicConfig& c, const std::string& out_dir, Collectors* k) {
  using namespace rosbag_internal;
  k->imu = std::make_unique<ImuCollector>(c.imu, c.TimeOf(c.imu.time));
  k->On(c.imu.topic, k->imu.get());
  if (!c.joints.topic.empty()) {
    k->joints = std::make_unique<JointsCollector>(c.joints, c.TimeOf(c.joints.time));
    k->On(c.joints.topic, k->joints.get());
  }
  const BagStamp contact_time = c.TimeOf(c.contacts.time);
  if (c.contacts.kind == ContactsTopicConfig::Kind::kProbability) {
    const std::vector<std::string> feet =
        c.contacts.order.empty() ? c.robot.feet : c.contacts.order;
    k->contact_array = std::make_unique<ContactArrayCollector>(c.contacts, feet, contact_time);
    k->On(c.contacts.topic, k->contact_array.get());
  } else if (c.contacts.kind == ContactsTopicConfig::Kind::kForce) {
    k->foot_forces = std::make_unique<FootForceCollector>(c.contacts, contact_time);
    for (const auto& [foot, topic] : c.contacts.force_topics) k->On(topic, k->foot_forces.get());
  }
  if (!c.groundtruth.topic.empty()) {
    k->groundtruth =
        std::make_unique<GroundTruthCollector>(c.groundtruth, c.TimeOf(c.groundtruth.time));
    k->On(c.groundtruth.topic, k->groundtruth.get());
  }
  for (const CameraTopicConfig& cam : c.cameras) {
    k->cameras.push_back(std::make_unique<ImageCollector>(cam, c.TimeOf(cam.time), out_dir));
    k->On(cam.topic, k->cameras.back().get());
  }
}

RosbagStreamReport StreamReport(const std::string& stream, const std::string& topics) {
  RosbagStreamReport r;
  r.stream = stream;
  r.topics = topics;
  return r;
}

// Collects every stream into `seq` (images are written while reading) and reports on them.
void FinishStreams(const RosbagTopicConfig& c, const std::string& bags, const RobotModel* robot,
                   Collectors* k, Sequence* seq, RosbagImportReport* report) {
  RosbagStreamReport imu = StreamReport("imu", c.imu.topic);
  seq->imu = k->imu->Finish(&imu, &report->warnings);
  report->streams.push_back(imu);
  if (k->joints) {
    RosbagStreamReport r = StreamReport("joints", c.joints.topic);
    seq->joints = k->joints->Finish(robot, &r);
    report->streams.push_back(r);
  }
  if (k->contact_array) {
    RosbagStreamReport r = StreamReport("contacts", c.contacts.topic);
    seq->contacts = k->contact_array->Finish(&r);
    report->streams.push_back(r);
  }
  if (k->foot_forces) {
    std::string topics;
    for (const auto& [foot, topic] : c.contacts.force_topics) {
      topics += (topics.empty() ? "" : ", ") + topic;
    }
    RosbagStreamReport r = StreamReport("contacts", topics);
    seq->contacts = k->foot_forces->Finish(bags, &r);
    report->streams.push_back(r);
  }
  if (k->groundtruth) {
    RosbagStreamReport r = StreamReport("groundtruth", c.groundtruth.topic);
    seq->groundtruth = k->groundtruth->Finish(bags, &r);
    report->streams.push_back(r);
  }
  for (size_t i = 0; i < k->cameras.size(); ++i) {
    RosbagStreamReport r =
        StreamReport("cam" + std::to_string(c.cameras[i].id), c.cameras[i].topic);
    const std::vector<CameraFrame> frames = k->cameras[i]->Finish(&r);
    seq->images.insert(seq->images.end(), frames.begin(), frames.end());
    report->streams.push_back(r);
  }
}

void WriteStreams(const Sequence& seq, const std::vector<CameraTopicConfig>& cameras,
                  const fs::path& out) {
  WriteImuCsv(seq.imu, (out / "imu.csv").string());
  if (seq.HasJoints()) WriteJointsCsv(seq.joints, (out / "joints.csv").string());
  if (seq.HasContacts()) WriteContactsCsv(seq.contacts, (out / "contacts.csv").string());
  if (seq.HasGroundTruth())
    WriteGroundTruthCsv(seq.groundtruth, (out / "groundtruth.csv").string());
  for (const CameraTopicConfig& cam : cameras) {
    std::vector<CameraFrame> frames;
    for (const CameraFrame& f : seq.images) {
      if (f.camera_id == cam.id) frames.push_back(f);
    }
    const fs::path dir = out / ("cam" + std::to_string(cam.id));
    WriteCameraCsv(frames, (dir / "data.csv").string());
  }
}

void WriteMetadata(const RosbagTopicConfig& c, const std::vector<std::string>& bag_paths,
                   const Sequence& seq, const std::vector<rosbag_internal::CameraSize>& sizes,
                   const std::string& out_dir, RosbagImportReport* report) {
  std::string bags;
  for (const std::string& b : bag_paths) bags += (bags.empty() ? "" : ", ") + b;
  const rosbag_internal::CalibrationSkeleton skeleton =
      rosbag_internal::MakeCalibrationSkeleton(c, seq.imu, sizes);
  std::string header = "# Imported from the ROS bag(s) " + bags + " with the topic config " +
                       (c.path.empty() ? std::string("built in code") : c.path) + ".\n";
  if (!skeleton.fill_in.empty()) {
    header +=
        "# Fields marked FILL IN are placeholders (the bag does not hold them): replace them\n"
        "# with the sensor's values before trusting an estimate.\n";
  }
  rosbag_internal::WriteCalibrationSkeleton(skeleton, header,
                                            (fs::path(out_dir) / "calibration.yaml").string());
  report->fill_in = skeleton.fill_in;
  SequenceInfo info;
  info.name = SequenceName(c, out_dir);
  info.description = c.description.empty() ? "Imported from the ROS bag(s) " + bags : c.description;
  info.tags = c.tags.empty() ? std::vector<std::string>{"rosbag"} : c.tags;
  // Division, not DeltaSeconds' multiplication by 1e-9: whole seconds stay whole.
  info.duration_s = static_cast<double>(seq.imu.back().t_ns - seq.imu.front().t_ns) / 1e9;
  WriteSequenceYaml(info, (fs::path(out_dir) / "sequence.yaml").string());
}

}  // namespace

bool RosbagImportOptions::IsValid(std::string* /*why*/) const { return true; }

RosbagImportReport ImportRosbag(const std::vector<std::string>& bags,
                                const RosbagTopicConfig& config, const std::string& out_dir,
                                const RosbagImportOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(out_dir, 0, "", why);
  if (!config.IsValid(&why)) throw InputError(config.path, 0, "", why);
  const rosbag_internal::BagSet bag_set(bags);
  bag_set.CheckTopics(TopicUses(config));
  CheckGroundTruthType(config, bag_set);
  const std::optional<RobotModel> robot = MakeRobot(config);
  PrepareOutDir(out_dir, options.overwrite);

  Collectors collectors;
  MakeCollectors(config, out_dir, &collectors);
  std::set<std::string> topics;
  for (const auto& entry : collectors.handlers) topics.insert(entry.first);
  bag_set.ForEach(
      topics,
      [&collectors](const BagMessage& m) {
        for (const auto& handle : collectors.handlers.at(m.instance->getTopic())) handle(m);
      },
      options.progress);

  RosbagImportReport report;
  report.out_dir = out_dir;
  Sequence seq;
  FinishStreams(config, bag_set.PathList(), robot ? &*robot : nullptr, &collectors, &seq, &report);
  if (seq.imu.size() < 2) {
    throw InputError(bag_set.PathList(), 0, "",
                     "topic '" + config.imu.topic + "' (imu.topic): fewer than 2 IMU samples");
  }
  WriteStreams(seq, config.cameras, out_dir);
  std::vector<rosbag_internal::CameraSize> sizes;
  for (size_t i = 0; i < collectors.cameras.size(); ++i) {
    sizes.push_back(
        {config.cameras[i].id, collectors.cameras[i]->width(), collectors.cameras[i]->height()});
  }
  WriteMetadata(config, bags, seq, sizes, out_dir, &report);
  if (options.verify) {
    try {
      ReadSequence(out_dir);
    } catch (const InputError& e) {
      throw InputError(
          out_dir, 0, "",
          std::string("imported, but the result is not a valid sequence: ") + e.what());
    }
  }
  return report;
}

std::string RosbagImportReport::Text() const {
  std::string s = "imported into " + out_dir + "\n";
  char line[512];
  std::snprintf(line, sizeof(line), "  %-12s %10s %10s %10s %8s %10s  %s\n", "stream", "messages",
                "rows", "duplicates", "dropped", "span_s", "topics");
  s += line;
  for (const RosbagStreamReport& r : streams) {
    std::snprintf(line, sizeof(line), "  %-12s %10lld %10lld %10lld %8lld %10.3f  %s\n",
                  r.stream.c_str(), static_cast<long long>(r.messages),
                  static_cast<long long>(r.samples), static_cast<long long>(r.duplicates),
                  static_cast<long long>(r.dropped), DeltaSeconds(r.t_first_ns, r.t_last_ns),
                  r.topics.c_str());
    s += line;
  }
  if (!fill_in.empty()) {
    s += "  calibration.yaml placeholders to fill in:";
    for (const std::string& f : fill_in) s += " " + f;
    s += "\n";
  }
  for (const std::string& w : warnings) s += "  warning: " + w + "\n";
  return s;
}

}  // namespace vikd
