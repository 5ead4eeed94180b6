#include "vikd/io/calibration.h"

#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "vikd/core/error.h"
#include "vikd/io/csv.h"
#include "vikd/io/yaml_utils.h"
#include "vikd/robot/robot_model.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

// T_B_L of a URDF link that is rigidly attached to the base. `key` is the field naming it.
Eigen::Isometry3d ResolveLink(const YamlMap& map, const std::string& key, const std::string& link,
                              const RobotModel* model, const std::string& urdf,
                              const std::string& alternative) {
  if (model == nullptr) {
    map.Fail(key, "the URDF link '" + link +
                      "' cannot be resolved without a robot section (robot.urdf); give " +
                      alternative + " instead");
  }
  if (!model->HasLink(link)) {
    map.Fail(key, "expected a link of the URDF " + urdf + ", got '" + link + "' (unknown frame)");
  }
  bool moves = false;
  const Eigen::Isometry3d T = model->LinkPoseAtZero(link, &moves);
  if (moves) {
    map.Fail(key, "expected a link rigidly attached to the base frame '" + model->base_frame() +
                      "', got '" + link + "', which moves with joints; give " + alternative +
                      " instead");
  }
  return T;
}

// Reads `frame` (URDF link) or `transform_key` (16 numbers); exactly one must be present.
void ReadExtrinsic(const YamlMap& map, const std::string& transform_key, const RobotModel* model,
                   const std::string& urdf, std::string* frame, Eigen::Isometry3d* T) {
  const bool has_frame = map.Has("frame");
  const bool has_T = map.Has(transform_key);
  if (has_frame && has_T) {
    map.Fail(transform_key,
             "give either 'frame' (a URDF link) or '" + transform_key + "' (16 numbers), not both");
  }
  if (!has_frame && !has_T) {
    map.FailMissing("frame", "a URDF link, or " + transform_key + ": 16 numbers, row-major");
  }
  if (has_frame) {
    *frame = map.Required<std::string>("frame");
    if (frame->empty()) map.Fail("frame", "expected a URDF link name, got an empty string");
    *T = ResolveLink(map, "frame", *frame, model, urdf, transform_key + " (16 numbers, row-major)");
  } else {
    frame->clear();
    *T = map.RequiredRigidTransform(transform_key);
  }
}

// The robot section (optional): URDF, base frame and feet, and the model built from them.
std::optional<RobotModel> ReadRobotSection(const YamlMap& top, const fs::path& dir,
                                           const std::string& path, Calibration* calibration) {
  std::optional<RobotModel> model;
  const auto robot = top.OptionalMap("robot");
  if (!robot) return model;
  robot->RejectUnknownKeys({"urdf", "base_frame", "feet"});
  calibration->has_robot = true;
  RobotCalibration& r = calibration->robot;
  const std::string urdf = robot->Required<std::string>("urdf");
  if (urdf.empty()) robot->Fail("urdf", "expected a path to a URDF file, got an empty string");
  fs::path urdf_path(urdf);
  if (urdf_path.is_relative()) urdf_path = dir / urdf_path;
  // The error_code overloads: a path the OS refuses (too long, a loop of links) is bad input
  // like a missing file, not a std::filesystem_error escaping the reader.
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(urdf_path, ec);
  r.urdf = ec ? urdf_path.lexically_normal().string() : canonical.string();
  if (!fs::is_regular_file(r.urdf, ec)) {
    robot->Fail("urdf", "URDF file does not exist: " + r.urdf +
                            " (relative paths are relative to the calibration file's folder)" +
                            (ec ? " (" + ec.message() + ")" : std::string()));
  }
  r.base_frame = robot->Required<std::string>("base_frame");
  if (r.base_frame.empty()) {
    robot->Fail("base_frame", "expected a URDF link name, got an empty string");
  }
  r.feet = robot->Required<std::vector<std::string>>("feet");
  std::string why;
  if (!r.IsValid(&why)) robot->Fail("feet", why);
  try {
    model.emplace(RobotModel::FromUrdfFile(r.urdf, r.base_frame, r.feet));
  } catch (const InputError& e) {
    throw InputError(path, robot->Line("urdf"), robot->path(),
                     std::string("cannot build the robot model: ") + e.what());
  }
  return model;
}

// imu (required): extrinsic, rate and the four Kalibr noise parameters have no defaults.
void ReadImuSection(const YamlMap& top, const RobotModel* model, const std::string& urdf,
                    ImuCalibration* c) {
  const YamlMap imu = top.RequiredMap("imu");
  imu.RejectUnknownKeys({"frame", "T_B_I", "rate_hz", "gyroscope_noise_density",
                         "gyroscope_random_walk", "accelerometer_noise_density",
                         "accelerometer_random_walk"});
  ReadExtrinsic(imu, "T_B_I", model, urdf, &c->frame, &c->T_B_I);
  c->rate_hz = imu.RequiredPositive("rate_hz");
  c->gyroscope_noise_density = imu.RequiredPositive("gyroscope_noise_density");
  c->gyroscope_random_walk = imu.RequiredPositive("gyroscope_random_walk");
  c->accelerometer_noise_density = imu.RequiredPositive("accelerometer_noise_density");
  c->accelerometer_random_walk = imu.RequiredPositive("accelerometer_random_walk");
}

// joints (optional, documented defaults).
void ReadJointsSection(const YamlMap& top, JointNoiseCalibration* c) {
  const auto joints = top.OptionalMap("joints");
  if (!joints) return;
  joints->RejectUnknownKeys({"position_noise", "velocity_noise"});
  c->position_noise = joints->OptionalPositive("position_noise", c->position_noise);
  c->velocity_noise = joints->OptionalPositive("velocity_noise", c->velocity_noise);
}

// contacts (optional; when present the type is required, force thresholds too).
void ReadContactsSection(const YamlMap& top, ContactCalibration* c) {
  const auto contacts = top.OptionalMap("contacts");
  if (!contacts) return;
  const std::string type = contacts->Required<std::string>("type");
  if (type == "probability") {
    contacts->RejectUnknownKeys({"type", "threshold"});
    c->type = ContactCalibration::Type::kProbability;
    c->threshold = contacts->Optional<double>("threshold", c->threshold);
    if (!(c->threshold > 0.0 && c->threshold < 1.0)) {
      contacts->Fail("threshold",
                     "expected a probability in (0, 1), got " + FormatDouble(c->threshold));
    }
  } else if (type == "force") {
    contacts->RejectUnknownKeys({"type", "threshold_n", "hysteresis_n"});
    c->type = ContactCalibration::Type::kForce;
    c->threshold_n = contacts->RequiredPositive("threshold_n");
    c->hysteresis_n = contacts->Required<double>("hysteresis_n");
    if (!(c->hysteresis_n >= 0.0)) {
      contacts->Fail("hysteresis_n",
                     "expected a number >= 0 [N], got " + FormatDouble(c->hysteresis_n));
    }
  } else {
    contacts->Fail("type", "expected 'probability' or 'force', got '" + type + "'");
  }
}

// One element of the cameras list; `ids` holds the ids seen so far (each must be unique).
CameraCalibration ReadCamera(const YamlMap& cam, const RobotModel* model, const std::string& urdf,
                             std::set<int>* ids) {
  cam.RejectUnknownKeys(
      {"id", "model", "resolution", "intrinsics", "distortion", "frame", "T_B_C", "pixel_noise"});
  CameraCalibration c;
  c.id = cam.Required<int>("id");
  if (c.id < 0) cam.Fail("id", "expected an integer >= 0, got " + std::to_string(c.id));
  if (!ids->insert(c.id).second) {
    cam.Fail("id", "camera id " + std::to_string(c.id) + " appears twice");
  }
  c.model = cam.Required<std::string>("model");
  if (c.model != "pinhole-radtan") {
    cam.Fail("model", "expected 'pinhole-radtan', got '" + c.model + "'");
  }
  const std::vector<int> resolution = cam.RequiredFixedList<int>("resolution", 2);
  c.width = resolution[0];
  c.height = resolution[1];
  if (c.width <= 0 || c.height <= 0) {
    cam.Fail("resolution", "expected [width, height] > 0 [px]");
  }
  const std::vector<double> k = cam.RequiredFixedList<double>("intrinsics", 4);
  c.fx = k[0];
  c.fy = k[1];
  c.cx = k[2];
  c.cy = k[3];
  if (!(c.fx > 0.0 && c.fy > 0.0)) {
    cam.Fail("intrinsics", "expected [fx, fy, cx, cy] with fx, fy > 0 [px]");
  }
  const std::vector<double> d =
      cam.OptionalFixedList<double>("distortion", 4, {0.0, 0.0, 0.0, 0.0});
  c.distortion = Eigen::Vector4d(d[0], d[1], d[2], d[3]);
  ReadExtrinsic(cam, "T_B_C", model, urdf, &c.frame, &c.T_B_C);
  c.pixel_noise = cam.OptionalPositive("pixel_noise", c.pixel_noise);
  return c;
}

// groundtruth (optional): which frame groundtruth.csv describes; sets T_B_G (identity if absent).
void ReadGroundTruthSection(const YamlMap& top, const RobotModel* model, Calibration* calibration) {
  calibration->T_B_G.setIdentity();
  const auto gt = top.OptionalMap("groundtruth");
  if (!gt) return;
  gt->RejectUnknownKeys({"frame"});
  calibration->has_groundtruth = true;
  const std::string frame = gt->Required<std::string>("frame");
  calibration->groundtruth.frame = frame;
  if (frame.empty()) {
    gt->Fail("frame", "expected 'base', 'imu' or a URDF link, got an empty string");
  } else if (frame == "base" ||
             (calibration->has_robot && frame == calibration->robot.base_frame)) {
    calibration->T_B_G.setIdentity();
  } else if (frame == "imu") {
    calibration->T_B_G = calibration->imu.T_B_I;
  } else {
    calibration->T_B_G =
        ResolveLink(*gt, "frame", frame, model, calibration->robot.urdf, "'base' or 'imu'");
  }
}

}  // namespace

Calibration LoadCalibration(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap top(root, path);
  top.RejectUnknownKeys({"robot", "imu", "joints", "contacts", "cameras", "groundtruth"});

  Calibration calibration;
  const fs::path absolute = fs::absolute(path);
  calibration.path = absolute.lexically_normal().string();
  const fs::path dir = absolute.parent_path();

  const std::optional<RobotModel> model = ReadRobotSection(top, dir, path, &calibration);
  const RobotModel* robot_model = model ? &*model : nullptr;
  const std::string& urdf = calibration.robot.urdf;

  ReadImuSection(top, robot_model, urdf, &calibration.imu);
  ReadJointsSection(top, &calibration.joints);
  ReadContactsSection(top, &calibration.contacts);

  // cameras (optional list).
  if (top.Has("cameras") && !top.node()["cameras"].IsNull()) {
    std::set<int> ids;
    for (const YamlMap& cam : top.RequiredMapList("cameras")) {
      calibration.cameras.push_back(ReadCamera(cam, robot_model, urdf, &ids));
    }
  }

  ReadGroundTruthSection(top, robot_model, &calibration);

  std::string why;
  if (!calibration.IsValid(&why)) throw InputError(path, 0, "", why);
  return calibration;
}

void WriteCalibration(const Calibration& calibration, const std::string& path) {
  std::string why;
  if (!calibration.IsValid(&why)) {
    throw InputError(path, 0, "", "refusing to write an invalid calibration: " + why);
  }
  const fs::path out_dir = fs::absolute(path).parent_path();
  std::string y = "# vikd calibration (docs/formats.md), written by vikd::WriteCalibration\n";
  if (calibration.has_robot) {
    const RobotCalibration& r = calibration.robot;
    std::string urdf = r.urdf;
    std::error_code ec;
    const fs::path relative = fs::relative(fs::absolute(r.urdf), out_dir, ec);
    if (!ec && !relative.empty()) urdf = relative.generic_string();
    y += "robot:\n";
    y += "  urdf: " + YamlQuoted(urdf) + "\n";
    y += "  base_frame: " + YamlQuoted(r.base_frame) + "\n";
    y += "  feet: " + YamlFlowList(r.feet) + "\n";
  }
  const ImuCalibration& imu = calibration.imu;
  y += "imu:\n";
  if (!imu.frame.empty()) {
    y += "  frame: " + YamlQuoted(imu.frame) + "\n";
  } else {
    y += "  T_B_I: " + YamlFlowList(RowMajor(imu.T_B_I)) + "\n";
  }
  y += "  rate_hz: " + FormatDouble(imu.rate_hz) + "\n";
  y += "  gyroscope_noise_density: " + FormatDouble(imu.gyroscope_noise_density) + "\n";
  y += "  gyroscope_random_walk: " + FormatDouble(imu.gyroscope_random_walk) + "\n";
  y += "  accelerometer_noise_density: " + FormatDouble(imu.accelerometer_noise_density) + "\n";
  y += "  accelerometer_random_walk: " + FormatDouble(imu.accelerometer_random_walk) + "\n";
  y += "joints:\n";
  y += "  position_noise: " + FormatDouble(calibration.joints.position_noise) + "\n";
  y += "  velocity_noise: " + FormatDouble(calibration.joints.velocity_noise) + "\n";
  const ContactCalibration& contacts = calibration.contacts;
  y += "contacts:\n";
  if (contacts.type == ContactCalibration::Type::kProbability) {
    y += "  type: probability\n";
    y += "  threshold: " + FormatDouble(contacts.threshold) + "\n";
  } else {
    y += "  type: force\n";
    y += "  threshold_n: " + FormatDouble(contacts.threshold_n) + "\n";
    y += "  hysteresis_n: " + FormatDouble(contacts.hysteresis_n) + "\n";
  }
  if (!calibration.cameras.empty()) {
    y += "cameras:\n";
    for (const CameraCalibration& c : calibration.cameras) {
      y += "  - id: " + std::to_string(c.id) + "\n";
      y += "    model: " + YamlQuoted(c.model) + "\n";
      y += "    resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
      y += "    intrinsics: " + YamlFlowList(std::vector<double>{c.fx, c.fy, c.cx, c.cy}) + "\n";
      y += "    distortion: " +
           YamlFlowList(std::vector<double>{c.distortion[0], c.distortion[1], c.distortion[2],
                                            c.distortion[3]}) +
           "\n";
      if (!c.frame.empty()) {
        y += "    frame: " + YamlQuoted(c.frame) + "\n";
      } else {
        y += "    T_B_C: " + YamlFlowList(RowMajor(c.T_B_C)) + "\n";
      }
      y += "    pixel_noise: " + FormatDouble(c.pixel_noise) + "\n";
    }
  }
  if (calibration.has_groundtruth) {
    y += "groundtruth:\n";
    y += "  frame: " + YamlQuoted(calibration.groundtruth.frame) + "\n";
  }
  WriteTextFile(path, y);
}

}  // namespace vikd
