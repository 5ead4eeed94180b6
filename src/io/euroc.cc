// Reader for EuRoC MAV ASL folders (mav0/imu0, mav0/cam<k>, mav0/state_groundtruth_estimate0).
#include <algorithm>
#include <filesystem>
#include <utility>

#include "readers_internal.h"
#include "vikd/core/error.h"
#include "vikd/io/csv.h"
#include "vikd/io/sequence.h"
#include "vikd/io/yaml_utils.h"

namespace vikd {
namespace io_internal {

const ImuSchema& EurocImuSchema() {
  static const ImuSchema schema{
      {"timestamp", "w_RS_S_x", "w_RS_S_y", "w_RS_S_z", "a_RS_S_x", "a_RS_S_y", "a_RS_S_z"}, true};
  return schema;
}

const GroundTruthSchema& EurocGroundTruthSchema() {
  static const GroundTruthSchema schema{
      {"timestamp", "p_RS_R_x", "p_RS_R_y", "p_RS_R_z", "q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"},
      {"v_RS_R_x", "v_RS_R_y", "v_RS_R_z"},
      {"b_w_RS_S_x", "b_w_RS_S_y", "b_w_RS_S_z", "b_a_RS_S_x", "b_a_RS_S_y", "b_a_RS_S_z"},
      true};
  return schema;
}

const CameraSchema& EurocCameraSchema() {
  static const CameraSchema schema{{"timestamp", "filename"}, true};
  return schema;
}

}  // namespace io_internal

namespace {

namespace fs = std::filesystem;

// T_BS of an EuRoC sensor.yaml: {cols: 4, rows: 4, data: [16 numbers, row-major]}.
Eigen::Isometry3d ReadTBS(const YamlMap& sensor) {
  const YamlMap tbs = sensor.RequiredMap("T_BS");
  if (tbs.Optional<int>("rows", 4) != 4 || tbs.Optional<int>("cols", 4) != 4) {
    tbs.Fail("rows", "expected a 4x4 matrix (rows: 4, cols: 4)");
  }
  return tbs.RequiredRigidTransform("data");
}

// The mav0/ folder of an ASL dataset given either the dataset folder or mav0/ itself.
fs::path EurocMav0(const std::string& dir) {
  std::error_code ec;
  if (fs::is_directory(fs::path(dir) / "mav0", ec)) return fs::path(dir) / "mav0";
  if (fs::is_directory(fs::path(dir) / "imu0", ec)) return fs::path(dir);
  throw InputError(dir, 0, "",
                   "expected an EuRoC ASL folder (holding mav0/, or mav0/ itself with imu0/); "
                   "missing");
}

// IMU: data and sensor.yaml (T_BS, rate, Kalibr noise) are both required.
void ReadEurocImu(const fs::path& mav0, const ReadOptions& options, Sequence* seq) {
  const std::string imu_csv = (mav0 / "imu0" / "data.csv").string();
  io_internal::ImuRead imu =
      io_internal::ReadImu(imu_csv, io_internal::EurocImuSchema(), options.ranges);
  io_internal::CheckImuStream(imu, options.max_imu_gap_s, imu_csv, "timestamp");
  seq->imu = std::move(imu.samples);
  seq->dropped_imu_samples = imu.dropped;
  const std::string path = (mav0 / "imu0" / "sensor.yaml").string();
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap sensor(root, path);
  ImuCalibration& calib = seq->calibration.imu;
  calib.T_B_I = ReadTBS(sensor);
  calib.rate_hz = sensor.RequiredPositive("rate_hz");
  calib.gyroscope_noise_density = sensor.RequiredPositive("gyroscope_noise_density");
  calib.gyroscope_random_walk = sensor.RequiredPositive("gyroscope_random_walk");
  calib.accelerometer_noise_density = sensor.RequiredPositive("accelerometer_noise_density");
  calib.accelerometer_random_walk = sensor.RequiredPositive("accelerometer_random_walk");
  seq->calibration.path = fs::absolute(path).lexically_normal().string();
}

// One camera's sensor.yaml: pinhole with radial-tangential distortion.
CameraCalibration ReadEurocCameraSensor(const fs::path& cam_dir, int id) {
  const std::string path = (cam_dir / "sensor.yaml").string();
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap sensor(root, path);
  CameraCalibration c;
  c.id = id;
  const std::string model = sensor.Required<std::string>("camera_model");
  if (model != "pinhole") sensor.Fail("camera_model", "expected 'pinhole', got '" + model + "'");
  const std::string distortion_model = sensor.Required<std::string>("distortion_model");
  if (distortion_model != "radial-tangential" && distortion_model != "radtan") {
    sensor.Fail("distortion_model", "expected 'radial-tangential', got '" + distortion_model + "'");
  }
  const std::vector<int> resolution = sensor.RequiredFixedList<int>("resolution", 2);
  c.width = resolution[0];
  c.height = resolution[1];
  if (c.width <= 0 || c.height <= 0) sensor.Fail("resolution", "expected [width, height] > 0");
  const std::vector<double> intrinsics = sensor.RequiredFixedList<double>("intrinsics", 4);
  c.fx = intrinsics[0];
  c.fy = intrinsics[1];
  c.cx = intrinsics[2];
  c.cy = intrinsics[3];
  if (!(c.fx > 0.0 && c.fy > 0.0)) sensor.Fail("intrinsics", "expected fu, fv > 0");
  const std::vector<double> d = sensor.RequiredFixedList<double>("distortion_coefficients", 4);
  c.distortion = Eigen::Vector4d(d[0], d[1], d[2], d[3]);
  c.T_B_C = ReadTBS(sensor);
  return c;
}

// Cameras cam0, cam1, ... (consecutive) with their sensor.yaml, frames in time order.
void ReadEurocCameras(const fs::path& mav0, const ReadOptions& options, Sequence* seq) {
  std::error_code ec;
  for (int k = 0; fs::is_directory(mav0 / ("cam" + std::to_string(k)), ec); ++k) {
    const fs::path cam_dir = mav0 / ("cam" + std::to_string(k));
    seq->calibration.cameras.push_back(ReadEurocCameraSensor(cam_dir, k));
    if (options.load_images) {
      std::vector<CameraFrame> frames = io_internal::ReadCamera(
          (cam_dir / "data.csv").string(), k, io_internal::EurocCameraSchema(), true);
      seq->images.insert(seq->images.end(), frames.begin(), frames.end());
    }
  }
  std::stable_sort(seq->images.begin(), seq->images.end(),
                   [](const CameraFrame& a, const CameraFrame& b) {
                     return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.camera_id < b.camera_id;
                   });
}

}  // namespace

Sequence ReadEurocAsl(const std::string& dir, const ReadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("ReadOptions", 0, "", why);
  const fs::path mav0 = EurocMav0(dir);
  Sequence seq;
  seq.dir = fs::absolute(dir).lexically_normal().string();
  Calibration& calib = seq.calibration;
  ReadEurocImu(mav0, options, &seq);
  ReadEurocCameras(mav0, options, &seq);

  // Ground truth: the state of the IMU (S) in the world R.
  std::error_code ec;
  const fs::path gt_csv = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (fs::exists(gt_csv, ec)) {
    seq.groundtruth = io_internal::ReadGroundTruth(
        gt_csv.string(), io_internal::EurocGroundTruthSchema(), options.ranges);
    calib.has_groundtruth = true;
    calib.groundtruth.frame = "imu";
    calib.T_B_G = calib.imu.T_B_I;
  }

  if (!calib.IsValid(&why)) throw InputError(calib.path, 0, "", why);

  fs::path name_dir = fs::absolute(mav0).lexically_normal();
  if (!name_dir.has_filename()) name_dir = name_dir.parent_path();
  seq.info.name = name_dir.parent_path().filename().string();
  if (seq.info.name.empty()) seq.info.name = "euroc";
  seq.info.description = "EuRoC ASL folder " + seq.dir;
  seq.info.duration_s = DeltaSeconds(seq.imu.front().t_ns, seq.imu.back().t_ns);
  seq.info.tags = {"euroc"};
  return seq;
}

}  // namespace vikd
