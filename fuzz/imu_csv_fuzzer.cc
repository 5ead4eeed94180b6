// imu.csv through ReadSequence: the reader, the plausible ranges, the dropped-sample count and
// the stream checks (at least 2 samples, no gap above max_imu_gap_s). The sequence folder holds
// a fixed sequence.yaml and a calibration without a robot, so only imu.csv varies.
#include <cmath>

#include "fuzz_target.h"
#include "vikd/io/sequence.h"

namespace {

constexpr char kSequenceYaml[] = "name: fuzz\nduration_s: 1\n";
constexpr char kCalibrationYaml[] =
    "imu:\n"
    "  T_B_I: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
    "  rate_hz: 400\n"
    "  gyroscope_noise_density: 2e-04\n"
    "  gyroscope_random_walk: 4e-06\n"
    "  accelerometer_noise_density: 0.0012\n"
    "  accelerometer_random_walk: 1e-04\n";

}  // namespace

VIKD_FUZZ_TARGET(imu_csv) {
  using vikd::fuzz::Expect;
  const std::string dir = vikd::fuzz::ScratchDir() + "/imu_seq";
  vikd::fuzz::WriteScratchFile("imu_seq/sequence.yaml", kSequenceYaml);
  vikd::fuzz::WriteScratchFile("imu_seq/calibration.yaml", kCalibrationYaml);
  vikd::fuzz::WriteInput(data, size, "imu_seq/imu.csv");
  vikd::fuzz::RunReader("imu_csv", [&] {
    const vikd::Sequence seq = vikd::ReadSequence(dir);
    Expect(seq.imu.size() >= 2, "ReadSequence returned fewer than 2 IMU samples");
    const vikd::PlausibleRanges ranges;
    for (size_t i = 0; i < seq.imu.size(); ++i) {
      const vikd::ImuSample& s = seq.imu[i];
      Expect(s.gyro.allFinite() && s.accel.allFinite(), "non-finite IMU sample");
      Expect(s.gyro.cwiseAbs().maxCoeff() <= ranges.max_abs_gyro_rad_s &&
                 s.accel.cwiseAbs().maxCoeff() <= ranges.max_abs_accel_m_s2,
             "IMU sample beyond the plausible ranges passed");
      Expect(i == 0 || s.t_ns > seq.imu[i - 1].t_ns, "IMU timestamps not strictly increasing");
    }
  });
  return 0;
}
