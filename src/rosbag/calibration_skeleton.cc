#include "calibration_skeleton.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "vikd/core/error.h"
#include "vikd/io/calibration.h"
#include "vikd/io/csv.h"

namespace vikd::rosbag_internal {
namespace {

// Median sample interval as a rate [Hz], to 0.1 Hz (a nominal rate, not a clock estimate).
double MeasuredRateHz(const std::vector<ImuSample>& imu) {
  std::vector<Timestamp> dt;
  for (size_t i = 1; i < imu.size(); ++i) dt.push_back(imu[i].t_ns - imu[i - 1].t_ns);
  if (dt.empty()) return 0.0;
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  const double rate = 1e9 / static_cast<double>(dt[dt.size() / 2]);
  return std::round(rate * 10.0) / 10.0;
}

// Takes `value` when given, else the default and records the field in `list`.
void Take(const std::optional<double>& value, const std::string& field, double* out,
          std::vector<std::string>* list) {
  if (value) {
    *out = *value;
  } else {
    list->push_back(field);
  }
}

void FillImu(const RosbagTopicConfig& config, const std::vector<ImuSample>& imu,
             CalibrationSkeleton* s) {
  const ImuTopicConfig& c = config.imu;
  ImuCalibration& out = s->calibration.imu;
  out.frame = c.frame;
  out.T_B_I = c.frame.empty() ? c.T_B_I : Eigen::Isometry3d::Identity();
  if (c.rate_hz) {
    out.rate_hz = *c.rate_hz;
  } else {
    out.rate_hz = MeasuredRateHz(imu);
    s->measured.push_back("imu.rate_hz");
  }
  // Noise differs by orders of magnitude between IMUs: no default is safe (docs/formats.md).
  Take(c.gyroscope_noise_density, "imu.gyroscope_noise_density", &out.gyroscope_noise_density,
       &s->fill_in);
  Take(c.gyroscope_random_walk, "imu.gyroscope_random_walk", &out.gyroscope_random_walk,
       &s->fill_in);
  Take(c.accelerometer_noise_density, "imu.accelerometer_noise_density",
       &out.accelerometer_noise_density, &s->fill_in);
  Take(c.accelerometer_random_walk, "imu.accelerometer_random_walk", &out.accelerometer_random_walk,
       &s->fill_in);
}

void FillCameras(const RosbagTopicConfig& config, const std::vector<CameraSize>& sizes,
                 CalibrationSkeleton* s) {
  for (size_t i = 0; i < config.cameras.size(); ++i) {
    const CameraTopicConfig& c = config.cameras[i];
    const std::string field = "cameras[" + std::to_string(i) + "].";
    CameraCalibration cam;
    cam.id = c.id;
    for (const CameraSize& size : sizes) {
      if (size.id == c.id) {
        cam.width = size.width;
        cam.height = size.height;
      }
    }
    if (c.intrinsics) {
      cam.fx = (*c.intrinsics)[0];
      cam.fy = (*c.intrinsics)[1];
      cam.cx = (*c.intrinsics)[2];
      cam.cy = (*c.intrinsics)[3];
    } else {  // a 90° field of view around the image centre: valid, clearly not calibrated
      cam.fx = cam.fy = 0.5 * std::max(cam.width, cam.height);
      cam.cx = 0.5 * (cam.width - 1);
      cam.cy = 0.5 * (cam.height - 1);
      s->fill_in.push_back(field + "intrinsics");
    }
    if (c.distortion) {
      cam.distortion = *c.distortion;
    } else if (!c.intrinsics) {
      s->fill_in.push_back(field + "distortion");
    }
    cam.frame = c.frame;
    cam.T_B_C = c.frame.empty() ? c.T_B_C : Eigen::Isometry3d::Identity();
    cam.pixel_noise = c.pixel_noise;
    s->calibration.cameras.push_back(cam);
  }
}

// The dotted field of a "key: value" line, given the section and camera item it lies in.
std::string FieldOfLine(const std::string& line, const std::string& section, int camera) {
  const size_t indent = line.find_first_not_of(' ');
  const size_t colon = line.find(':');
  if (indent == std::string::npos || colon == std::string::npos || indent == 0) return "";
  std::string key = line.substr(indent, colon - indent);
  if (key.rfind("- ", 0) == 0) key = key.substr(2);
  if (section == "cameras") return "cameras[" + std::to_string(camera) + "]." + key;
  return section + "." + key;
}

}  // namespace

CalibrationSkeleton MakeCalibrationSkeleton(const RosbagTopicConfig& config,
                                            const std::vector<ImuSample>& imu,
                                            const std::vector<CameraSize>& cameras) {
  CalibrationSkeleton s;
  Calibration& c = s.calibration;
  c.has_robot = config.has_robot;
  c.robot = config.robot;
  FillImu(config, imu, &s);
  if (!config.joints.topic.empty()) {
    Take(config.joints.position_noise, "joints.position_noise", &c.joints.position_noise,
         &s.defaulted);
    Take(config.joints.velocity_noise, "joints.velocity_noise", &c.joints.velocity_noise,
         &s.defaulted);
  }
  const ContactsTopicConfig& contacts = config.contacts;
  if (contacts.kind == ContactsTopicConfig::Kind::kForce) {
    c.contacts.type = ContactCalibration::Type::kForce;
    c.contacts.threshold_n = contacts.threshold_n;
    c.contacts.hysteresis_n = contacts.hysteresis_n;
  } else {
    c.contacts.type = ContactCalibration::Type::kProbability;
    c.contacts.threshold = contacts.threshold;
  }
  FillCameras(config, cameras, &s);
  c.has_groundtruth = !config.groundtruth.topic.empty();
  c.groundtruth.frame = config.groundtruth.frame;
  return s;
}

void WriteCalibrationSkeleton(const CalibrationSkeleton& skeleton, const std::string& header,
                              const std::string& path) {
  WriteCalibration(skeleton.calibration, path);
  const std::set<std::string> fill_in(skeleton.fill_in.begin(), skeleton.fill_in.end());
  const std::set<std::string> defaulted(skeleton.defaulted.begin(), skeleton.defaulted.end());
  const std::set<std::string> measured(skeleton.measured.begin(), skeleton.measured.end());
  std::istringstream in(ReadTextFile(path));
  std::string out, line, section;
  int camera = -1;
  bool first = true;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != ' ' && line[0] != '#') section = line.substr(0, line.find(':'));
    if (section == "cameras" && line.rfind("  - ", 0) == 0) ++camera;
    const std::string field = FieldOfLine(line, section, camera);
    if (fill_in.count(field)) {
      line += "  # FILL IN: not in the bag (placeholder value)";
    } else if (defaulted.count(field)) {
      line += "  # default of docs/formats.md (not in the bag)";
    } else if (measured.count(field)) {
      line += "  # measured in the bag (median sample interval)";
    }
    out += line + "\n";
    if (first) out += header;  // after WriteCalibration's own first comment line
    first = false;
  }
  WriteTextFile(path, out);
}

}  // namespace vikd::rosbag_internal
