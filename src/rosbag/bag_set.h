// The bags of one recording (internal to the rosbag module): opening, the topic checks of the
// importer (missing, wrong type, empty), and iteration over the messages of some topics.
#pragma once

#include <rosbag/bag.h>
#include <rosbag/message_instance.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "vikd/core/error.h"
#include "vikd/core/types.h"

namespace vikd::rosbag_internal {

/// One configured topic: the config key naming it and the ROS types the importer decodes.
struct TopicUse {
  std::string topic;
  std::string field;               // e.g. "imu.topic"
  std::vector<std::string> types;  // e.g. {"sensor_msgs/Imu"}
};

/// What the importer needs of one message besides its contents.
struct BagMessage {
  const rosbag::MessageInstance* instance = nullptr;
  const std::string* bag = nullptr;  // path of the bag it came from
  Timestamp receive_ns = 0;          // the bag's record time
};

class BagSet {
 public:
  /// Opens every bag for reading. Throws InputError naming a bag that does not open.
  explicit BagSet(const std::vector<std::string>& paths);
  ~BagSet();
  BagSet(const BagSet&) = delete;
  BagSet& operator=(const BagSet&) = delete;

  /// Every topic must be in at least one bag, with an accepted type in every bag that has it,
  /// and have at least one message. Throws InputError naming the topic, its config key and the
  /// bag(s).
  void CheckTopics(const std::vector<TopicUse>& uses) const;
  /// The ROS type of a topic (after CheckTopics: the same in every bag that has it).
  std::string TypeOf(const std::string& topic) const;
  const std::vector<std::string>& paths() const { return paths_; }
  /// All bag paths, comma-separated, for messages.
  std::string PathList() const;

  /// Calls `visit` for each message of `topics`, bag by bag, in record-time order within a bag.
  /// `progress` (optional) gets the fraction of the bags' total time span processed.
  void ForEach(const std::set<std::string>& topics,
               const std::function<void(const BagMessage&)>& visit,
               const std::function<void(double)>& progress) const;

 private:
  struct TopicInBag {
    std::set<std::string> types;
    int64_t messages = 0;
  };
  std::vector<std::string> paths_;
  std::vector<std::unique_ptr<rosbag::Bag>> bags_;
  std::vector<std::map<std::string, TopicInBag>> topics_;  // per bag
};

/// ros::Time as int64 nanoseconds (exact).
inline Timestamp ToNanoseconds(const ros::Time& t) {
  return static_cast<Timestamp>(t.sec) * 1000000000LL + static_cast<Timestamp>(t.nsec);
}

/// Decodes a message as T. Throws InputError when the bag's definition of the type does not
/// match the one compiled in (other MD5 sum).
template <typename T>
boost::shared_ptr<T> Decode(const BagMessage& m) {
  boost::shared_ptr<T> msg = m.instance->instantiate<T>();
  if (!msg) {
    throw InputError(*m.bag, 0, "",
                     "topic '" + m.instance->getTopic() + "': cannot decode a message of type " +
                         m.instance->getDataType() + " (MD5 " + m.instance->getMD5Sum() +
                         "): its definition differs from the one this build knows");
  }
  return msg;
}

}  // namespace vikd::rosbag_internal
