// euroc trajectory files as vikd_evaluate reads them (ReadTrajectory), then the evaluation of
// the trajectory against itself: a file the reader accepts must evaluate to finite numbers.
#include "fuzz_target.h"
#include "trajectory_check.h"

VIKD_FUZZ_TARGET(trajectory_euroc) {
  const std::string path = vikd::fuzz::WriteInput(data, size, "trajectory.csv");
  vikd::fuzz::RunReader("trajectory_euroc", [&] {
    vikd::fuzz::CheckTrajectoryFile(path, vikd::evaluation::TrajectoryFormat::kEuroc);
  });
  return 0;
}
