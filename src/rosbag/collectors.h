// Per-stream message collectors of the importer (internal): each decodes the messages of its
// topic(s) into vikd samples, then sorts them by time, drops exact duplicates and checks the
// rest (Finish).
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bag_set.h"
#include "vikd/core/types.h"
#include "vikd/io/sequence.h"
#include "vikd/robot/robot_model.h"
#include "vikd/rosbag/importer.h"
#include "vikd/rosbag/topic_config.h"

namespace vikd::rosbag_internal {

/// A sample with the bag it came from (for messages about conflicts).
template <typename T>
struct Item {
  T sample;
  const std::string* bag = nullptr;
};

/// Sorts by t_ns (stable: bag order among equal stamps), drops exact duplicates (`same`) and
/// throws InputError for two different samples with one stamp. Returns the samples.
template <typename T, typename Same>
std::vector<T> SortAndDeduplicate(std::vector<Item<T>> items, const Same& same,
                                  const std::string& topic, RosbagStreamReport* report) {
  std::stable_sort(items.begin(), items.end(), [](const Item<T>& a, const Item<T>& b) {
    return a.sample.t_ns < b.sample.t_ns;
  });
  std::vector<T> out;
  out.reserve(items.size());
  const Item<T>* previous = nullptr;
  for (const Item<T>& item : items) {
    if (previous && previous->sample.t_ns == item.sample.t_ns) {
      if (same(previous->sample, item.sample)) {
        ++report->duplicates;
        continue;
      }
      throw InputError(*item.bag, 0, "",
                       "topic '" + topic + "': two different messages with the stamp " +
                           std::to_string(item.sample.t_ns) + " ns (the other in " +
                           *previous->bag + "); vikd needs one sample per time");
    }
    out.push_back(item.sample);
    previous = &item;
  }
  report->samples = static_cast<int64_t>(out.size());
  if (!out.empty()) {
    report->t_first_ns = out.front().t_ns;
    report->t_last_ns = out.back().t_ns;
  }
  return out;
}

/// The time of a sample: header.stamp or the bag's record time.
Timestamp StampOf(const BagMessage& m, const ros::Time& header_stamp, BagStamp time);
/// A frame id without a leading '/' (tf 1 names), for comparisons.
std::string BareFrame(const std::string& frame);

class ImuCollector {
 public:
  ImuCollector(const ImuTopicConfig& config, BagStamp time) : config_(config), time_(time) {}
  void Add(const BagMessage& m);
  std::vector<ImuSample> Finish(RosbagStreamReport* report, std::vector<std::string>* warnings);

 private:
  ImuTopicConfig config_;
  BagStamp time_;
  std::vector<Item<ImuSample>> items_;
  std::set<std::string> frame_ids_;
};

class JointsCollector {
 public:
  JointsCollector(const JointsTopicConfig& config, BagStamp time);
  void Add(const BagMessage& m);
  /// Checks the columns against the robot (every one a URDF joint, every leg joint present).
  JointTable Finish(const RobotModel* robot, RosbagStreamReport* report);

 private:
  void SetColumns(const BagMessage& m, const std::vector<std::string>& names, size_t velocities,
                  size_t efforts);

  JointsTopicConfig config_;
  BagStamp time_;
  std::map<std::string, std::string> rename_;
  std::set<std::string> ignore_;
  const std::string* first_bag_ = nullptr;
  std::vector<std::string> columns_;      // URDF names
  std::vector<std::string> bag_columns_;  // bag names of the columns
  bool has_velocity_ = false;
  bool has_effort_ = false;
  std::vector<Item<JointState>> items_;
};

/// contacts type probability: std_msgs/Float64MultiArray (no header: record time only).
class ContactArrayCollector {
 public:
  ContactArrayCollector(const ContactsTopicConfig& config, std::vector<std::string> feet,
                        BagStamp time);
  void Add(const BagMessage& m);
  ContactTable Finish(RosbagStreamReport* report);

 private:
  ContactsTopicConfig config_;
  std::vector<std::string> feet_;
  BagStamp time_;
  std::vector<Item<ContactState>> items_;
};

/// contacts type force: one geometry_msgs/WrenchStamped topic per foot, joined on equal stamps.
class FootForceCollector {
 public:
  FootForceCollector(const ContactsTopicConfig& config, BagStamp time);
  void Add(const BagMessage& m);
  ContactTable Finish(const std::string& bags, RosbagStreamReport* report);

 private:
  struct Force {
    Timestamp t_ns = 0;
    double value = 0.0;
  };
  ContactsTopicConfig config_;
  BagStamp time_;
  std::map<std::string, int> foot_of_topic_;
  std::vector<std::vector<Item<Force>>> per_foot_;
};

class GroundTruthCollector {
 public:
  GroundTruthCollector(const GroundTruthTopicConfig& config, BagStamp time)
      : config_(config), time_(time) {}
  void Add(const BagMessage& m);
  std::vector<GroundTruthState> Finish(const std::string& bags, RosbagStreamReport* report);

 private:
  void AddPose(const BagMessage& m, Timestamp t_ns, const std::string& parent,
               const std::string& child, const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
               const Eigen::Vector3d* v_child);

  GroundTruthTopicConfig config_;
  BagStamp time_;
  std::vector<Item<GroundTruthState>> items_;
  std::set<std::string> tf_pairs_seen_;  // "parent -> child", for the message of an empty pair
};

/// Images: written to <out>/cam<id>/data/ while reading (they are not kept in memory).
class ImageCollector {
 public:
  ImageCollector(const CameraTopicConfig& config, BagStamp time, const std::string& out_dir);
  void Add(const BagMessage& m);
  std::vector<CameraFrame> Finish(RosbagStreamReport* report);
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  // False for an exact duplicate (same stamp, same bytes); throws for a conflicting one.
  bool IsNew(const BagMessage& m, Timestamp t_ns, size_t hash);
  void CheckSize(const BagMessage& m, int width, int height);
  void Record(const BagMessage& m, Timestamp t_ns, const std::string& file_name);

  CameraTopicConfig config_;
  BagStamp time_;
  std::string data_dir_;
  int width_ = 0, height_ = 0;
  std::map<Timestamp, size_t> hash_of_stamp_;
  std::vector<Item<CameraFrame>> items_;
  int64_t duplicates_ = 0;
};

}  // namespace vikd::rosbag_internal
