#include "bag_set.h"

#include <rosbag/exceptions.h>
#include <rosbag/query.h>
#include <rosbag/view.h>

#include <algorithm>
#include <filesystem>

namespace vikd::rosbag_internal {
namespace {

std::string Join(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& item : items) s += (s.empty() ? "" : ", ") + item;
  return s;
}

std::string Join(const std::set<std::string>& items) {
  return Join(std::vector<std::string>(items.begin(), items.end()));
}

}  // namespace

BagSet::BagSet(const std::vector<std::string>& paths) : paths_(paths) {
  if (paths_.empty()) throw InputError("", 0, "", "no ROS bag given");
  for (const std::string& path : paths_) {
    if (!std::filesystem::is_regular_file(path)) {
      throw InputError(path, 0, "", "ROS bag does not exist (missing file)");
    }
    auto bag = std::make_unique<rosbag::Bag>();
    try {
      bag->open(path, rosbag::bagmode::Read);
    } catch (const rosbag::BagException& e) {
      throw InputError(path, 0, "", std::string("cannot open as a ROS 1 bag: ") + e.what());
    }
    std::map<std::string, TopicInBag> topics;
    rosbag::View all(*bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      topics[c->topic].types.insert(c->datatype);
    }
    for (auto& [topic, info] : topics) {
      rosbag::View one(*bag, rosbag::TopicQuery(topic));
      info.messages = one.size();
    }
    bags_.push_back(std::move(bag));
    topics_.push_back(std::move(topics));
  }
}

BagSet::~BagSet() = default;

std::string BagSet::PathList() const { return Join(paths_); }

void BagSet::CheckTopics(const std::vector<TopicUse>& uses) const {
  for (const TopicUse& use : uses) {
    const std::string name = "topic '" + use.topic + "' (" + use.field + ")";
    int64_t messages = 0;
    bool found = false;
    for (size_t b = 0; b < paths_.size(); ++b) {
      const auto it = topics_[b].find(use.topic);
      if (it == topics_[b].end()) continue;
      found = true;
      for (const std::string& type : it->second.types) {
        if (std::find(use.types.begin(), use.types.end(), type) == use.types.end()) {
          throw InputError(paths_[b], 0, "",
                           name + " has message type " + type + ", expected " +
                               (use.types.size() > 1 ? "one of " : "") + Join(use.types));
        }
      }
      messages += it->second.messages;
    }
    if (!found) {
      std::set<std::string> available;
      for (const auto& topics : topics_) {
        for (const auto& entry : topics) available.insert(entry.first);
      }
      throw InputError(PathList(), 0, "",
                       name + " is not in the bag" + (paths_.size() > 1 ? "s" : "") +
                           " (topics there: " + Join(available) + ")");
    }
    if (messages == 0) {
      throw InputError(PathList(), 0, "", name + " has no messages");
    }
  }
}

std::string BagSet::TypeOf(const std::string& topic) const {
  for (const auto& topics : topics_) {
    const auto it = topics.find(topic);
    if (it != topics.end() && !it->second.types.empty()) return *it->second.types.begin();
  }
  return "";
}

void BagSet::ForEach(const std::set<std::string>& topics,
                     const std::function<void(const BagMessage&)>& visit,
                     const std::function<void(double)>& progress) const {
  const std::vector<std::string> topic_list(topics.begin(), topics.end());
  // Progress is bag time: each bag's span, summed over the bags.
  std::vector<Timestamp> begin(bags_.size()), span(bags_.size());
  double total = 0.0;
  for (size_t b = 0; b < bags_.size(); ++b) {
    rosbag::View view(*bags_[b], rosbag::TopicQuery(topic_list));
    if (view.size() == 0) continue;
    begin[b] = ToNanoseconds(view.getBeginTime());
    span[b] = ToNanoseconds(view.getEndTime()) - begin[b];
    total += static_cast<double>(span[b]);
  }
  double done = 0.0;
  for (size_t b = 0; b < bags_.size(); ++b) {
    rosbag::View view(*bags_[b], rosbag::TopicQuery(topic_list));
    for (const rosbag::MessageInstance& instance : view) {
      BagMessage m;
      m.instance = &instance;
      m.bag = &paths_[b];
      m.receive_ns = ToNanoseconds(instance.getTime());
      visit(m);
      if (progress && total > 0.0) {
        progress((done + static_cast<double>(m.receive_ns - begin[b])) / total);
      }
    }
    done += static_cast<double>(span[b]);
  }
  if (progress) progress(1.0);
}

}  // namespace vikd::rosbag_internal
