// kitti trajectory files as vikd_evaluate reads them (ReadTrajectory), then the evaluation of
// the trajectory against itself: a file the reader accepts must evaluate to finite numbers.
#include "fuzz_target.h"
#include "trajectory_check.h"

VIKD_FUZZ_TARGET(trajectory_kitti) {
  const std::string path = vikd::fuzz::WriteInput(data, size, "trajectory.kitti");
  vikd::fuzz::RunReader("trajectory_kitti", [&] {
    vikd::fuzz::CheckTrajectoryFile(path, vikd::evaluation::TrajectoryFormat::kKitti);
  });
  return 0;
}
