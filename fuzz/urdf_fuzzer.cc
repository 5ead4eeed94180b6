// URDF (RobotModel::FromUrdfString) with the shipped robot's base and feet, then forward
// kinematics of every leg at zero: an accepted model must give finite foot positions.
#include "fuzz_target.h"
#include "vikd/robot/robot_model.h"

VIKD_FUZZ_TARGET(urdf) {
  using vikd::fuzz::Expect;
  vikd::fuzz::RunReader("urdf", [&] {
    const vikd::RobotModel robot = vikd::RobotModel::FromUrdfString(
        std::string(reinterpret_cast<const char*>(data), size), "base",
        {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"}, "fuzz.urdf");
    for (int leg = 0; leg < robot.NumLegs(); ++leg) {
      const Eigen::VectorXd q =
          Eigen::VectorXd::Zero(static_cast<Eigen::Index>(robot.LegJointNames(leg).size()));
      Expect(robot.FootPosition(leg, q).allFinite(), "non-finite foot position");
    }
  });
  return 0;
}
