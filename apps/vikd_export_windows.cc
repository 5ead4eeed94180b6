// vikd_export_windows: exports sequences as training data for the displacement network
// (apps/train, docs/learning.md).
//
//   vikd_export_windows --sequence=DIR[,DIR...] --out=OUT [--write_windows]
//
// Each --sequence entry is a vikd sequence directory with groundtruth.csv, or a folder whose
// sub-directories are sequences. For every sequence, OUT/<name>/ receives:
//   meta.yaml     format: vikd-training-sequence, name, tags, source, t0_ns, T_B_I, T_G_I, ...
//   samples.npy   float64 [M, 20], one row per IMU sample inside the ground-truth time span:
//                 t_rel_ns (t − t0_ns), wx, wy, wz, ax, ay, az (raw IMU in I),
//                 px, py, pz, qx, qy, qz, qw (p_W_I, q_W_I), bgx, bgy, bgz, bax, bay, baz
// The ground truth (pose of groundtruth.frame G in W, and biases when present, else zeros) is
// interpolated at each IMU time (linear for position and biases, slerp for orientation) and
// carried to the IMU frame through the calibration: T_W_I = T_W_G · T_B_G⁻¹ · T_B_I.
// IMU samples whose ground-truth bracket is longer than --max_gt_gap_s are left out.
//
// --write_windows also writes the network inputs the C++ ImuWindowBuffer builds from the same
// data (ground-truth orientation, ground-truth biases at t_j held constant over the window),
// at --stride_hz, for cross-checking the Python dataset:
//   windows.npy            float32 [W, 6, samples]
//   window_targets.npy     float64 [W, 3]   H_iᵀ (p_W_I(t_j) − p_W_I(t_i))
//   window_end_rel_ns.npy  int64 [W]        t_j − t0_ns
// Window ends lie on the grid t0 + m·window_s/samples, m = samples + k·stride, as in dataset.py.
//
// Exit code 0 only on success; bad input prints the reader's "file:line: ..." message.
#include <gflags/gflags.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"
#include "vikd/core/types.h"
#include "vikd/io/sequence.h"
#include "vikd/learning/imu_window_buffer.h"

DEFINE_string(sequence, "", "Sequence directories, comma separated (required).");
DEFINE_string(out, "", "Output directory (required).");
DEFINE_bool(write_windows, false, "Also write the C++-built network inputs (large).");
DEFINE_double(window_s, 1.0, "Window length [s] (with --write_windows).");
DEFINE_int32(samples, 400, "Samples per window (with --write_windows).");
DEFINE_double(context_s, 0.0,
              "IMU history before each window in the input [s] (with "
              "--write_windows; docs/learning.md §17).");
DEFINE_double(stride_hz, 20.0, "Window rate [Hz] (with --write_windows).");
DEFINE_double(max_gt_gap_s, 0.1, "Largest ground-truth gap to interpolate across [s].");
DEFINE_double(max_imu_gap_s, 0.5, "Largest accepted IMU gap when reading [s].");

namespace {

namespace fs = std::filesystem;
using vikd::Timestamp;

// Writes a C-order array in NumPy's .npy format (version 1.0).
void WriteNpy(const std::string& path, const std::string& descr, const std::vector<int64_t>& shape,
              const void* data, size_t bytes) {
  std::string dims;
  for (size_t i = 0; i < shape.size(); ++i) dims += std::to_string(shape[i]) + ", ";
  if (shape.size() > 1) dims.erase(dims.size() - 2);  // (M, N) ; (M,) keeps its comma
  if (shape.size() == 1) dims.erase(dims.size() - 1);
  std::string header =
      "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  if (!out) throw vikd::InputError(path, 0, "", "cannot write");
  const char magic[8] = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0};
  out.write(magic, 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  const char len_le[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
  out.write(len_le, 2);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
  if (!out) throw vikd::InputError(path, 0, "", "write failed");
}

std::vector<double> RowMajor(const Eigen::Isometry3d& T) {
  std::vector<double> v;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) v.push_back(T.matrix()(r, c));
  }
  return v;
}

// Sequence directories named by --sequence (a folder of sequences is expanded).
std::vector<std::string> SequenceDirs(const std::string& list) {
  std::vector<std::string> dirs;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = list.find(',', start);
    const std::string item =
        list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    start = comma == std::string::npos ? list.size() + 1 : comma + 1;
    if (item.empty()) continue;
    if (fs::exists(fs::path(item) / "sequence.yaml") || !fs::is_directory(item)) {
      dirs.push_back(item);
      continue;
    }
    std::set<std::string> children;
    for (const auto& e : fs::directory_iterator(item)) {
      if (fs::exists(e.path() / "sequence.yaml")) children.insert(e.path().string());
    }
    if (children.empty()) {
      throw vikd::InputError(item, 0, "",
                             "neither a sequence (sequence.yaml) nor a folder of "
                             "sequences");
    }
    dirs.insert(dirs.end(), children.begin(), children.end());
  }
  return dirs;
}

struct Exported {
  std::vector<Timestamp> t_ns;
  std::vector<vikd::ImuSample> imu;
  std::vector<Eigen::Vector3d> p_W_I, b_g, b_a;
  std::vector<Eigen::Quaterniond> q_W_I;
};

// Interpolates the ground truth at every IMU time and moves it to the IMU frame.
Exported Export(const vikd::Sequence& seq, const Eigen::Isometry3d& T_G_I, size_t* dropped) {
  Exported ex;
  const auto& gt = seq.groundtruth;
  const Timestamp max_gap = vikd::FromSeconds(FLAGS_max_gt_gap_s);
  size_t g = 0;
  *dropped = 0;
  for (const vikd::ImuSample& s : seq.imu) {
    if (s.t_ns < gt.front().t_ns || s.t_ns > gt.back().t_ns) {
      ++*dropped;
      continue;
    }
    while (g + 1 < gt.size() && gt[g + 1].t_ns <= s.t_ns) ++g;
    const vikd::GroundTruthState& a = gt[g];
    const vikd::GroundTruthState& b = g + 1 < gt.size() ? gt[g + 1] : gt[g];
    if (b.t_ns - a.t_ns > max_gap) {
      ++*dropped;
      continue;
    }
    const double alpha = b.t_ns > a.t_ns ? static_cast<double>(s.t_ns - a.t_ns) /
                                               static_cast<double>(b.t_ns - a.t_ns)
                                         : 0.0;
    const Eigen::Vector3d p_W_G = (1 - alpha) * a.p_W + alpha * b.p_W;
    const Eigen::Quaterniond q_W_G = a.q_W.normalized().slerp(alpha, b.q_W.normalized());
    const Eigen::Quaterniond q_G_I(T_G_I.linear());
    ex.t_ns.push_back(s.t_ns);
    ex.imu.push_back(s);
    ex.p_W_I.push_back(p_W_G + q_W_G * T_G_I.translation());
    ex.q_W_I.push_back((q_W_G * q_G_I).normalized());
    ex.b_g.push_back(a.has_biases ? Eigen::Vector3d((1 - alpha) * a.b_g + alpha * b.b_g)
                                  : Eigen::Vector3d::Zero());
    ex.b_a.push_back(a.has_biases ? Eigen::Vector3d((1 - alpha) * a.b_a + alpha * b.b_a)
                                  : Eigen::Vector3d::Zero());
  }
  return ex;
}

void WriteWindows(const Exported& ex, const std::string& out_dir) {
  vikd::ImuWindowOptions o;
  o.window_s = FLAGS_window_s;
  o.samples = FLAGS_samples;
  o.context_s = FLAGS_context_s;
  o.buffer_s = 1e7;
  vikd::ImuWindowBuffer buffer(o);
  for (size_t k = 0; k < ex.imu.size(); ++k) buffer.AddSample(ex.imu[k], ex.q_W_I[k]);
  const Timestamp t0 = ex.t_ns.front();
  const double dt_ns = static_cast<double>(buffer.window_ns()) / o.samples;
  const int stride =
      std::max(1, static_cast<int>(std::lround(o.samples / o.window_s / FLAGS_stride_hz)));
  std::vector<float> windows;
  std::vector<double> targets;
  std::vector<int64_t> ends;
  for (int64_t m = o.samples + o.context_samples();; m += stride) {
    const Timestamp t_j = t0 + std::llround(static_cast<double>(m) * dt_ns);
    if (t_j > ex.t_ns.back()) break;
    // Ground-truth biases and positions at t_j and t_i (linear between IMU rows).
    auto lerp_at = [&](Timestamp t, const std::vector<Eigen::Vector3d>& v) {
      auto it = std::upper_bound(ex.t_ns.begin(), ex.t_ns.end(), t);
      const size_t i = static_cast<size_t>(std::distance(ex.t_ns.begin(), it)) - 1;
      if (i + 1 >= ex.t_ns.size()) return v[i];
      const double a =
          static_cast<double>(t - ex.t_ns[i]) / static_cast<double>(ex.t_ns[i + 1] - ex.t_ns[i]);
      return Eigen::Vector3d((1 - a) * v[i] + a * v[i + 1]);
    };
    vikd::ImuWindow w;
    if (!buffer.BuildWindow(t_j, lerp_at(t_j, ex.b_g), lerp_at(t_j, ex.b_a), &w)) continue;
    const Eigen::Vector3d d =
        w.H.transpose() * (lerp_at(t_j, ex.p_W_I) - lerp_at(w.t_start_ns, ex.p_W_I));
    windows.insert(windows.end(), w.data.begin(), w.data.end());
    targets.insert(targets.end(), d.data(), d.data() + 3);
    ends.push_back(t_j - t0);
  }
  const auto n = static_cast<int64_t>(ends.size());
  WriteNpy(out_dir + "/windows.npy", "<f4", {n, 6, o.samples + o.context_samples()}, windows.data(),
           windows.size() * sizeof(float));
  WriteNpy(out_dir + "/window_targets.npy", "<f8", {n, 3}, targets.data(),
           targets.size() * sizeof(double));
  WriteNpy(out_dir + "/window_end_rel_ns.npy", "<i8", {n}, ends.data(), ends.size() * 8);
  std::printf("  %lld windows written (C++ ImuWindowBuffer)\n", static_cast<long long>(n));
}

int Run() {
  if (FLAGS_sequence.empty() || FLAGS_out.empty()) {
    std::fprintf(stderr, "vikd_export_windows: --sequence and --out are required\n");
    return 2;
  }
  vikd::ReadOptions read;
  read.max_imu_gap_s = FLAGS_max_imu_gap_s;
  read.load_images = false;
  fs::create_directories(FLAGS_out);
  std::set<std::string> used;
  for (const std::string& dir : SequenceDirs(FLAGS_sequence)) {
    const vikd::Sequence seq = vikd::ReadSequence(dir, read);
    if (!seq.HasGroundTruth()) {
      throw vikd::InputError(dir, 0, "", "groundtruth.csv is required for training data");
    }
    const std::string base =
        seq.info.name.empty() ? fs::path(dir).filename().string() : seq.info.name;
    std::string name = base;
    for (int k = 2; used.count(name); ++k) name = base + "_" + std::to_string(k);
    used.insert(name);
    const Eigen::Isometry3d T_G_I = seq.calibration.T_B_G.inverse() * seq.calibration.imu.T_B_I;
    size_t dropped = 0;
    const Exported ex = Export(seq, T_G_I, &dropped);
    if (ex.imu.size() < 2) {
      throw vikd::InputError(dir, 0, "", "fewer than 2 IMU samples inside the ground-truth span");
    }
    const std::string out_dir = (fs::path(FLAGS_out) / name).string();
    fs::create_directories(out_dir);
    const Timestamp t0 = ex.t_ns.front();
    std::vector<double> rows;
    rows.reserve(ex.imu.size() * 20);
    for (size_t k = 0; k < ex.imu.size(); ++k) {
      rows.push_back(static_cast<double>(ex.t_ns[k] - t0));
      for (int c = 0; c < 3; ++c) rows.push_back(ex.imu[k].gyro[c]);
      for (int c = 0; c < 3; ++c) rows.push_back(ex.imu[k].accel[c]);
      for (int c = 0; c < 3; ++c) rows.push_back(ex.p_W_I[k][c]);
      for (int c = 0; c < 4; ++c) rows.push_back(ex.q_W_I[k].coeffs()[c]);
      for (int c = 0; c < 3; ++c) rows.push_back(ex.b_g[k][c]);
      for (int c = 0; c < 3; ++c) rows.push_back(ex.b_a[k][c]);
    }
    WriteNpy(out_dir + "/samples.npy", "<f8", {static_cast<int64_t>(ex.imu.size()), 20},
             rows.data(), rows.size() * sizeof(double));

    YAML::Emitter y;
    y << YAML::BeginMap;
    y << YAML::Key << "format" << YAML::Value << "vikd-training-sequence";
    y << YAML::Key << "version" << YAML::Value << 1;
    y << YAML::Key << "name" << YAML::Value << name;
    y << YAML::Key << "tags" << YAML::Value << YAML::Flow << seq.info.tags;
    y << YAML::Key << "source" << YAML::Value << fs::absolute(dir).string();
    y << YAML::Key << "t0_ns" << YAML::Value << static_cast<long long>(t0);
    y << YAML::Key << "imu_rate_hz" << YAML::Value << seq.calibration.imu.rate_hz;
    y << YAML::Key << "samples" << YAML::Value << ex.imu.size();
    y << YAML::Key << "dropped_imu_samples" << YAML::Value << dropped;
    y << YAML::Key << "has_biases" << YAML::Value << seq.groundtruth.front().has_biases;
    y << YAML::Key << "groundtruth_frame" << YAML::Value << seq.calibration.groundtruth.frame;
    y << YAML::Key << "T_B_I" << YAML::Value << YAML::Flow << RowMajor(seq.calibration.imu.T_B_I);
    y << YAML::Key << "T_G_I" << YAML::Value << YAML::Flow << RowMajor(T_G_I);
    y << YAML::Key << "columns" << YAML::Value << YAML::Flow
      << std::vector<std::string>{"t_rel_ns", "wx",  "wy",  "wz",  "ax",  "ay", "az",
                                  "px",       "py",  "pz",  "qx",  "qy",  "qz", "qw",
                                  "bgx",      "bgy", "bgz", "bax", "bay", "baz"};
    y << YAML::EndMap;
    std::ofstream meta(out_dir + "/meta.yaml");
    meta << "# Training data for apps/train (written by vikd_export_windows)\n"
         << y.c_str() << "\n";
    if (!meta) throw vikd::InputError(out_dir + "/meta.yaml", 0, "", "write failed");
    std::printf("%s: %zu IMU samples (%.1f s), %zu outside the ground truth -> %s\n", name.c_str(),
                ex.imu.size(), vikd::DeltaSeconds(t0, ex.t_ns.back()), dropped, out_dir.c_str());
    if (FLAGS_write_windows) WriteWindows(ex, out_dir);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "vikd_export_windows --sequence=DIR[,DIR...] --out=DIR [--write_windows]");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vikd_export_windows: %s\n", e.what());
    return 1;
  }
}
