// Helpers for the io tests: a tiny two-legged URDF and a small valid sequence written as text,
// so that each bad-input test can break exactly one thing.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/io/sequence.h"

namespace vikd::testing {

/// The mini sequence's first IMU time and IMU period (400 Hz).
inline constexpr int64_t kT0 = 1000000000000LL;
inline constexpr int64_t kDt = 2500000;

inline void WriteFile(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Replaces the first occurrence of `from` in the file (fails the test when absent).
inline void ReplaceInFile(const std::string& path, const std::string& from, const std::string& to) {
  std::string text = ReadFile(path);
  const size_t pos = text.find(from);
  ASSERT_NE(pos, std::string::npos) << "'" << from << "' not in " << path;
  text.replace(pos, from.size(), to);
  WriteFile(path, text);
}

/// Two legs (L, R: HAA, HFE, KFE each, then a fixed foot), a fixed IMU link and camera link, and
/// an arm joint that is on no leg chain, with a camera on the arm (moves with a joint).
inline std::string MiniUrdf() {
  std::string leg;
  for (const std::string side : {"L", "R"}) {
    const std::string y = side == "L" ? "0.1" : "-0.1";
    leg += "<link name='" + side + "_HIP'/><link name='" + side + "_THIGH'/><link name='" + side +
           "_SHANK'/><link name='" + side + "_FOOT'/>\n";
    leg += "<joint name='" + side + "_HAA' type='revolute'><parent link='base'/><child link='" +
           side + "_HIP'/><origin xyz='0.2 " + y +
           " 0'/><axis xyz='1 0 0'/><limit lower='-1' upper='1' effort='10' "
           "velocity='10'/></joint>\n";
    leg += "<joint name='" + side + "_HFE' type='revolute'><parent link='" + side +
           "_HIP'/><child link='" + side +
           "_THIGH'/><origin xyz='0 0 0'/><axis xyz='0 1 0'/><limit lower='-2' upper='2' "
           "effort='10' velocity='10'/></joint>\n";
    leg += "<joint name='" + side + "_KFE' type='revolute'><parent link='" + side +
           "_THIGH'/><child link='" + side +
           "_SHANK'/><origin xyz='0 0 -0.25'/><axis xyz='0 1 0'/><limit lower='-2.5' "
           "upper='2.5' effort='10' velocity='10'/></joint>\n";
    leg += "<joint name='" + side + "_FOOT_FIXED' type='fixed'><parent link='" + side +
           "_SHANK'/><child link='" + side + "_FOOT'/><origin xyz='0 0 -0.25'/></joint>\n";
  }
  return "<?xml version='1.0'?>\n<robot name='mini'>\n<link name='base'/>\n"
         "<link name='imu_link'/>\n"
         "<joint name='imu_fixed' type='fixed'><parent link='base'/><child link='imu_link'/>"
         "<origin xyz='0.1 0.02 0.05' rpy='0 0 1.5707963267948966'/></joint>\n"
         "<link name='camera_link'/>\n"
         "<joint name='camera_fixed' type='fixed'><parent link='base'/><child link='camera_link'/>"
         "<origin xyz='0.3 0 0.1' rpy='-1.5707963267948966 0 -1.5707963267948966'/></joint>\n"
         "<link name='arm'/><link name='arm_camera'/>\n"
         "<joint name='arm_joint' type='revolute'><parent link='base'/><child link='arm'/>"
         "<origin xyz='0 0 0.2'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' "
         "velocity='1'/></joint>\n"
         "<joint name='arm_camera_fixed' type='fixed'><parent link='arm'/>"
         "<child link='arm_camera'/><origin xyz='0.1 0 0'/></joint>\n" +
         leg + "</robot>\n";
}

inline const char* kLegJoints[] = {"L_HAA", "L_HFE", "L_KFE", "R_HAA", "R_HFE", "R_KFE"};

/// calibration.yaml of the mini robot; `urdf` relative to the sequence folder.
inline std::string MiniCalibrationYaml(const std::string& urdf = "robot/mini.urdf") {
  return "robot:\n"
         "  urdf: " +
         urdf +
         "\n"
         "  base_frame: base\n"
         "  feet: [L_FOOT, R_FOOT]\n"
         "imu:\n"
         "  frame: imu_link\n"
         "  rate_hz: 400\n"
         "  gyroscope_noise_density: 2.0e-4\n"
         "  gyroscope_random_walk: 4.0e-6\n"
         "  accelerometer_noise_density: 1.2e-3\n"
         "  accelerometer_random_walk: 1.0e-4\n"
         "joints: {position_noise: 1.0e-3, velocity_noise: 2.0e-2}\n"
         "contacts: {type: probability, threshold: 0.5}\n"
         "cameras:\n"
         "  - {id: 0, model: pinhole-radtan, resolution: [640, 480], intrinsics: [400, 401, 320, "
         "240],\n"
         "     distortion: [0.01, -0.02, 0.001, 0.002], frame: camera_link, pixel_noise: 1.5}\n"
         "groundtruth: {frame: base}\n";
}

/// Writes a small valid sequence: 400 Hz IMU (`imu_rows` rows from t0), joints, contacts,
/// ground truth, features and one camera with 3 (empty) image files.
inline void WriteMiniSequence(const std::string& dir, int imu_rows = 40) {
  namespace fs = std::filesystem;
  const int64_t t0 = kT0;
  const int64_t dt = kDt;
  WriteFile(dir + "/robot/mini.urdf", MiniUrdf());
  WriteFile(dir + "/sequence.yaml",
            "name: mini\ndescription: a small test sequence\nduration_s: 0.1\n"
            "tags: [test, flat]\ncalibration: calibration.yaml\n");
  WriteFile(dir + "/calibration.yaml", MiniCalibrationYaml());
  std::string imu = "#t_ns,wx,wy,wz,ax,ay,az\n";
  for (int i = 0; i < imu_rows; ++i) {
    imu += std::to_string(t0 + i * dt) + "," + std::to_string(0.01 * i) + ",0.02,-0.03,0.1,0.2," +
           "9.81\n";
  }
  WriteFile(dir + "/imu.csv", imu);
  // Joints: columns in a scrambled order (dq first, legs interleaved) on purpose.
  std::string joints = "#t_ns";
  for (const char* j : kLegJoints) joints += std::string(",dq_") + j;
  for (int k = 5; k >= 0; --k) joints += std::string(",q_") + kLegJoints[k];
  joints += "\n";
  for (int i = 0; i < 10; ++i) {
    joints += std::to_string(t0 + i * 4 * dt);
    for (int k = 0; k < 6; ++k) joints += "," + std::to_string(0.1 * k);          // dq
    for (int k = 5; k >= 0; --k) joints += "," + std::to_string(0.5 + 0.01 * k);  // q
    joints += "\n";
  }
  WriteFile(dir + "/joints.csv", joints);
  std::string contacts = "#t_ns,L_FOOT,R_FOOT\n";
  for (int i = 0; i < 10; ++i) contacts += std::to_string(t0 + i * 4 * dt) + ",0.9,0.1\n";
  WriteFile(dir + "/contacts.csv", contacts);
  std::string gt = "#t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz\n";
  for (int i = 0; i < 10; ++i) {
    gt += std::to_string(t0 + i * 4 * dt) + ",1," + std::to_string(0.01 * i) + ",0.5,1,0,0,0," +
          "0.1,0,0\n";
  }
  WriteFile(dir + "/groundtruth.csv", gt);
  WriteFile(dir + "/features.csv", "#t_ns,camera_id,track_id,u,v\n" + std::to_string(t0) +
                                       ",0,1,100.5,200.25\n" + std::to_string(t0) +
                                       ",0,2,300,100\n" + std::to_string(t0 + 20 * dt) +
                                       ",0,1,101.5,201.25\n");
  std::string cam = "#t_ns,filename\n";
  for (int i = 0; i < 3; ++i) {
    const std::string name = std::to_string(t0 + i * 20 * dt) + ".png";
    cam += std::to_string(t0 + i * 20 * dt) + "," + name + "\n";
    WriteFile(dir + "/cam0/data/" + name, "not really a png " + std::to_string(i));
  }
  WriteFile(dir + "/cam0/data.csv", cam);
}

/// Runs `fn`, expects an InputError whose file ends with `file_suffix`, with the given line
/// (-1: any) and field (nullptr: any), and whose message contains every string of `parts`.
inline void ExpectInputError(const std::function<void()>& fn, const std::string& file_suffix,
                             int line, const char* field,
                             const std::vector<std::string>& parts = {}) {
  try {
    fn();
  } catch (const InputError& e) {
    const std::string file = e.file();
    EXPECT_TRUE(file.size() >= file_suffix.size() &&
                file.compare(file.size() - file_suffix.size(), file_suffix.size(), file_suffix) ==
                    0)
        << "file '" << file << "' does not end with '" << file_suffix << "': " << e.what();
    if (line >= 0) {
      EXPECT_EQ(e.line(), line) << e.what();
    }
    if (field != nullptr) {
      EXPECT_EQ(e.field(), field) << e.what();
    }
    for (const std::string& part : parts) {
      EXPECT_THAT(std::string(e.what()), ::testing::HasSubstr(part));
    }
    return;
  }
  ADD_FAILURE() << "expected an InputError from " << file_suffix;
}

/// A fresh mini sequence (WriteMiniSequence) in its own directory, with helpers to corrupt one
/// of its files and to expect the reader's error. Its IMU runs at 400 Hz from kT0.
class MiniSequenceTest : public ::testing::Test {
 protected:
  explicit MiniSequenceTest(const std::string& name) : name_(name) {}
  void SetUp() override {
    dir_ = TempDir(name_);
    WriteMiniSequence(dir_);
  }
  std::string File(const std::string& name) const { return dir_ + "/" + name; }
  void Replace(const std::string& name, const std::string& from, const std::string& to) {
    ReplaceInFile(File(name), from, to);
  }
  void ExpectError(const std::string& file, int line, const char* field,
                   const std::vector<std::string>& parts, const ReadOptions& options = {}) {
    ExpectInputError([&] { ReadSequence(dir_, options); }, file, line, field, parts);
  }
  static std::string T(int i) { return std::to_string(kT0 + i * kDt); }

  std::string name_;
  std::string dir_;
};

}  // namespace vikd::testing
