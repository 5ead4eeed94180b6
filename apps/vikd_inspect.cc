// vikd_inspect: validates a sequence (docs/formats.md, docs/conventions.md "Errors and bad input")
// and prints a readable summary.
//
//   vikd_inspect --sequence=DIR            a vikd sequence directory
//   vikd_inspect --sequence=DIR --euroc    an EuRoC ASL folder (holding mav0/, or mav0 itself)
//
// Prints name, duration, calibration, and per stream: rows, time span, rate, dt statistics and
// gaps. Exit code 0 only when the sequence is valid; on bad input prints the reader's
// "file:line: field 'x': what was expected" message and exits with 1.
#include <gflags/gflags.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <set>
#include <string>
#include <vector>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/io/csv.h"
#include "vikd/io/sequence.h"

DEFINE_string(sequence, "", "Sequence directory (required).");
DEFINE_bool(euroc, false, "Read --sequence as an EuRoC ASL folder instead of a vikd sequence.");
DEFINE_double(max_imu_gap_s, 0.5, "Largest accepted gap between IMU samples [s].");
DEFINE_bool(check_urdf_names, true, "Validate joint and foot names against the URDF.");
DEFINE_bool(images, true, "Load the cam<k>/data.csv image lists (and check the files exist).");

namespace {

using vikd::Timestamp;

std::string Fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

std::string Short(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.4g", v);
  return buffer;
}

std::string Join(const std::vector<std::string>& items, const std::string& sep = ", ") {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? sep : "") + items[i];
  return s;
}

// Statistics of one time-stamped stream.
void PrintStream(const std::string& name, std::vector<Timestamp> t, Timestamp t0) {
  if (t.empty()) {
    std::printf("  %-14s %8s\n", name.c_str(), "absent");
    return;
  }
  const size_t rows = t.size();
  t.erase(std::unique(t.begin(), t.end()), t.end());  // features: one epoch per timestamp
  std::vector<double> dt;
  for (size_t i = 1; i < t.size(); ++i) dt.push_back(vikd::DeltaSeconds(t[i - 1], t[i]));
  const double span = vikd::DeltaSeconds(t.front(), t.back());
  std::string rate = "-", median = "-", max = "-", gaps = "-";
  if (!dt.empty()) {
    std::vector<double> sorted = dt;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double med = sorted[sorted.size() / 2];
    const double mx = *std::max_element(dt.begin(), dt.end());
    const auto n_gaps =
        std::count_if(dt.begin(), dt.end(), [med](double d) { return d > 2 * med; });
    rate = span > 0 ? Fixed(static_cast<double>(dt.size()) / span, 2) : "-";
    median = Fixed(med * 1e3, 3);
    max = Fixed(mx * 1e3, 3);
    gaps = std::to_string(n_gaps);
  }
  std::printf("  %-14s %8zu %10s %10s %10s %10s %10s %10s %8s\n", name.c_str(), rows,
              Fixed(vikd::DeltaSeconds(t0, t.front()), 3).c_str(),
              Fixed(vikd::DeltaSeconds(t0, t.back()), 3).c_str(), Fixed(span, 3).c_str(),
              rate.c_str(), median.c_str(), max.c_str(), gaps.c_str());
}

template <typename T>
std::vector<Timestamp> Times(const std::vector<T>& samples) {
  std::vector<Timestamp> t;
  t.reserve(samples.size());
  for (const T& s : samples) t.push_back(s.t_ns);
  return t;
}

void PrintSummary(const vikd::Sequence& s) {
  const vikd::Calibration& c = s.calibration;
  std::printf("sequence     %s\n", s.dir.c_str());
  std::printf("name         %s\n", s.info.name.c_str());
  std::string description = s.info.description;
  std::replace(description.begin(), description.end(), '\n', ' ');
  if (description.size() > 160) description = description.substr(0, 157) + "...";
  if (!description.empty()) std::printf("description  %s\n", description.c_str());
  std::printf("duration     %s s (sequence.yaml), IMU span %s s\n",
              Fixed(s.info.duration_s, 3).c_str(),
              Fixed(vikd::DeltaSeconds(s.imu.front().t_ns, s.imu.back().t_ns), 3).c_str());
  std::printf("tags         %s\n", s.info.tags.empty() ? "-" : Join(s.info.tags).c_str());
  std::printf("calibration  %s\n", c.path.c_str());
  if (c.has_robot) {
    std::printf("  robot      %s\n             base %s, feet %s\n", c.robot.urdf.c_str(),
                c.robot.base_frame.c_str(), Join(c.robot.feet).c_str());
  } else {
    std::printf("  robot      none\n");
  }
  const Eigen::Vector3d p_B_I = c.imu.T_B_I.translation();
  std::printf("  imu        %s, p_B_I (%s, %s, %s) m, %s Hz nominal\n",
              c.imu.frame.empty() ? "T_B_I given" : ("frame " + c.imu.frame).c_str(),
              Short(p_B_I.x()).c_str(), Short(p_B_I.y()).c_str(), Short(p_B_I.z()).c_str(),
              Short(c.imu.rate_hz).c_str());
  std::printf("             gyro %s rad/s/sqrt(Hz) (rw %s), accel %s m/s^2/sqrt(Hz) (rw %s)\n",
              Short(c.imu.gyroscope_noise_density).c_str(),
              Short(c.imu.gyroscope_random_walk).c_str(),
              Short(c.imu.accelerometer_noise_density).c_str(),
              Short(c.imu.accelerometer_random_walk).c_str());
  if (c.has_robot) {
    std::printf("  joints     position_noise %s rad, velocity_noise %s rad/s\n",
                Short(c.joints.position_noise).c_str(), Short(c.joints.velocity_noise).c_str());
    if (c.contacts.type == vikd::ContactCalibration::Type::kProbability) {
      std::printf("  contacts   probability, threshold %s\n", Short(c.contacts.threshold).c_str());
    } else {
      std::printf("  contacts   force, threshold %s N, hysteresis %s N\n",
                  Short(c.contacts.threshold_n).c_str(), Short(c.contacts.hysteresis_n).c_str());
    }
  }
  if (c.cameras.empty()) std::printf("  cameras    none\n");
  for (const vikd::CameraCalibration& cam : c.cameras) {
    std::printf("  camera %d   %s %dx%d, f (%s, %s), c (%s, %s), %s\n", cam.id, cam.model.c_str(),
                cam.width, cam.height, Short(cam.fx).c_str(), Short(cam.fy).c_str(),
                Short(cam.cx).c_str(), Short(cam.cy).c_str(),
                cam.frame.empty() ? "T_B_C given" : ("frame " + cam.frame).c_str());
  }
  std::printf("  groundtruth frame %s%s\n", c.groundtruth.frame.c_str(),
              c.has_groundtruth ? "" : " (default: no groundtruth section)");

  const Timestamp t0 = s.imu.front().t_ns;
  std::printf("\nstreams (times relative to the first IMU sample, t0 = %lld ns)\n",
              static_cast<long long>(t0));
  std::printf("  %-14s %8s %10s %10s %10s %10s %10s %10s %8s\n", "stream", "rows", "start[s]",
              "end[s]", "span[s]", "rate[Hz]", "dt_med[ms]", "dt_max[ms]", "gaps>2x");
  PrintStream("imu", Times(s.imu), t0);
  PrintStream("joints", Times(s.joints.samples), t0);
  PrintStream("contacts", Times(s.contacts.samples), t0);
  PrintStream("groundtruth", Times(s.groundtruth), t0);
  std::set<int> camera_ids;
  for (const vikd::CameraFrame& f : s.images) camera_ids.insert(f.camera_id);
  for (int id : camera_ids) {
    std::vector<Timestamp> t;
    for (const vikd::CameraFrame& f : s.images) {
      if (f.camera_id == id) t.push_back(f.t_ns);
    }
    PrintStream("cam" + std::to_string(id) + " images", t, t0);
  }
  if (s.HasFeatures()) {
    std::set<int64_t> tracks;
    for (const vikd::FeatureObservation& f : s.features) tracks.insert(f.track_id);
    PrintStream("features", Times(s.features), t0);
    std::printf("  %-14s %zu tracks\n", "", tracks.size());
  }
  if (!s.terrain.empty()) std::printf("  %-14s %8zu intervals\n", "terrain", s.terrain.size());
  if (!s.events.empty()) std::printf("  %-14s %8zu foot events\n", "events", s.events.size());

  if (s.HasJoints()) {
    std::string columns = "q";
    if (s.joints.has_velocity) columns += ", dq";
    if (s.joints.has_torque) columns += ", tau";
    std::printf("\njoints (%zu; %s): %s\n", s.joints.names.size(), columns.c_str(),
                Join(s.joints.names).c_str());
  }
  if (s.HasContacts()) std::printf("feet in contacts.csv: %s\n", Join(s.contacts.feet).c_str());
  if (s.HasGroundTruth()) {
    const vikd::GroundTruthState& g = s.groundtruth.front();
    std::printf("ground truth: pose%s%s of frame '%s'\n", g.has_velocity ? ", velocity" : "",
                g.has_biases ? ", IMU biases" : "", c.groundtruth.frame.c_str());
  }
  std::printf("\nOK: the sequence is valid\n");
}

int Run() {
  if (FLAGS_sequence.empty()) {
    throw vikd::InputError("vikd_inspect", 0, "--sequence",
                           "expected a sequence directory (--sequence=DIR [--euroc])");
  }
  vikd::ReadOptions options;
  options.max_imu_gap_s = FLAGS_max_imu_gap_s;
  options.check_urdf_names = FLAGS_check_urdf_names;
  options.load_images = FLAGS_images;
  const vikd::Sequence s = FLAGS_euroc ? vikd::ReadEurocAsl(FLAGS_sequence, options)
                                       : vikd::ReadSequence(FLAGS_sequence, options);
  PrintSummary(s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "validates a sequence and prints a summary\n"
      "  vikd_inspect --sequence=DIR [--euroc]\n"
      "exit code 0 when valid, 1 with the error message on bad input");
  if (vikd::app::ParseFlags(&argc, &argv, __FILE__)) return 0;
  try {
    return Run();
  } catch (const vikd::InputError& e) {
    std::fprintf(stderr, "vikd_inspect: invalid input: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vikd_inspect: error: %s\n", e.what());
  }
  return 1;
}
