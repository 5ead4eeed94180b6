// calibration.yaml (LoadCalibration): YAML parsing, typed fields, extrinsics (16 numbers or URDF
// links of the scratch folder's robot.urdf, a copy of the shipped robot), cameras.
#include "fuzz_target.h"
#include "vikd/io/calibration.h"

VIKD_FUZZ_TARGET(calibration_yaml) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "calibration.yaml");
  vikd::fuzz::RunReader("calibration_yaml", [&] {
    const vikd::Calibration c = vikd::LoadCalibration(path);
    std::string why;
    Expect(c.IsValid(&why), "LoadCalibration returned an invalid calibration: " + why);
    Expect(c.imu.T_B_I.matrix().allFinite() && c.T_B_G.matrix().allFinite(),
           "non-finite extrinsic");
    for (const vikd::CameraCalibration& cam : c.cameras) {
      Expect(cam.T_B_C.matrix().allFinite() && cam.distortion.allFinite(), "non-finite camera");
    }
  });
  return 0;
}
