#include "vikd/legs/contact.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

constexpr Timestamp kMs = 1000000;

std::vector<bool> RunSingleLeg(ContactDetector* detector, const std::vector<double>& values,
                               std::vector<bool>* impacts = nullptr) {
  std::vector<bool> out;
  for (size_t i = 0; i < values.size(); ++i) {
    const auto& legs = detector->Update(static_cast<Timestamp>(i + 1) * 10 * kMs,
                                        Eigen::VectorXd::Constant(1, values[i]));
    out.push_back(legs[0].stance);
    if (impacts) impacts->push_back(legs[0].impact);
  }
  return out;
}

TEST(ContactTest, ProbabilityThreshold) {
  ContactOptions o;
  o.probability_threshold = 0.6;
  ContactDetector detector(1, o);
  EXPECT_EQ(RunSingleLeg(&detector, {0.1, 0.59, 0.6, 0.9, 0.3}),
            (std::vector<bool>{false, false, true, true, false}));
}

TEST(ContactTest, ForceHysteresis) {
  ContactOptions o;
  o.source = ContactOptions::Source::kForce;
  o.force_threshold_n = 50.0;
  o.force_hysteresis_n = 20.0;  // stance above 60, swing below 40
  ContactDetector detector(1, o);
  // Starts inside the band above the threshold (stance), dips into the band (kept), leaves
  // below 40 (swing), rises into the band (kept swing), above 60 (stance).
  EXPECT_EQ(RunSingleLeg(&detector, {55, 45, 41, 39, 45, 59, 61, 45, 40, 39.9}),
            (std::vector<bool>{true, true, true, false, false, false, true, true, true, false}));
}

TEST(ContactTest, DebounceAndImpactWindow) {
  ContactOptions o;
  o.touchdown_debounce_s = 0.02;  // two samples at 100 Hz
  o.liftoff_debounce_s = 0.0;
  o.impact_window_s = 0.045;
  ContactDetector detector(1, o);
  std::vector<bool> impacts;
  const std::vector<bool> stance =
      RunSingleLeg(&detector, {0, 1, 0, 1, 1, 1, 1, 1, 1, 1, 0}, &impacts);
  // The single-sample blip at index 1 is filtered; the stance starting at index 3 is declared at
  // index 5 (20 ms later), its touchdown time is index 3's, so the impact window ends after
  // index 7 (40 ms < 45 ms) and not at index 8 (50 ms).
  EXPECT_EQ(stance, (std::vector<bool>{false, false, false, false, false, true, true, true, true,
                                       true, false}));
  EXPECT_EQ(impacts, (std::vector<bool>{false, false, false, false, false, true, true, true, false,
                                        false, false}));
  EXPECT_EQ(detector.legs()[0].touchdown_ns, 40 * kMs);
  EXPECT_EQ(detector.legs()[0].liftoff_ns, 110 * kMs);
}

TEST(ContactTest, InitialStanceHasNoImpactAndNanKeepsState) {
  ContactOptions o;
  ContactDetector detector(2, o);
  auto legs = detector.Update(1, Eigen::Vector2d(1.0, std::nan("")));
  EXPECT_TRUE(legs[0].stance);
  EXPECT_FALSE(legs[0].impact);
  EXPECT_FALSE(legs[1].stance);  // nothing known yet
  legs = detector.Update(2, Eigen::Vector2d(std::nan(""), 0.9));
  EXPECT_TRUE(legs[0].stance);  // kept
  EXPECT_TRUE(legs[1].stance);
  EXPECT_FALSE(legs[1].impact);  // first information: treated like the first sample
}

TEST(ContactTest, TimestampsMustIncrease) {
  ContactDetector detector(1, ContactOptions{});
  detector.Update(10, Eigen::VectorXd::Constant(1, 1.0));
  EXPECT_THROW(detector.Update(10, Eigen::VectorXd::Constant(1, 1.0)), InputError);
  detector.Reset();
  EXPECT_NO_THROW(detector.Update(5, Eigen::VectorXd::Constant(1, 1.0)));
}

TEST(ContactTest, OptionsValidation) {
  ContactOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.probability_threshold = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("probability_threshold"));
  o = ContactOptions();
  o.force_hysteresis_n = -1;
  EXPECT_FALSE(o.IsValid(&why));
  o = ContactOptions();
  o.impact_window_s = -0.1;
  EXPECT_FALSE(o.IsValid(&why));
}

// Joint torques that hold a known ground reaction force give that force back.
TEST(ContactTest, FootForceFromJointTorques) {
  const RobotModel robot =
      RobotModel::FromUrdfFile(testing::SourcePath("data/robots/anymal_c_class.urdf"), "base",
                               {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int leg = 0; leg < 4; ++leg) {
    const Eigen::Vector3d q(u(rng), (leg < 2 ? 0.6 : -0.6) + u(rng),
                            (leg < 2 ? -1.2 : 1.2) + u(rng));
    Eigen::Matrix<double, 3, Eigen::Dynamic> J;
    robot.FootPosition(leg, q, &J);
    const Eigen::Vector3d f(u(rng) * 50, u(rng) * 50, 120.0 + u(rng) * 100);
    const Eigen::VectorXd tau = -J.transpose() * f;  // statics: τ + Jᵀ f = 0
    const Eigen::Vector3d f_est = EstimateFootForce(robot, leg, q, tau, 1e-9);
    EXPECT_LT((f_est - f).norm(), 1e-6) << "leg " << leg;
    // Tilted base: the normal component is along up_B = R_W_Bᵀ e_z.
    const Eigen::Matrix3d R_W_B =
        Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    const Eigen::Vector3d up_B = R_W_B.transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(NormalForce(f_est, 3.0 * up_B), (R_W_B * f).z(), 1e-6);
  }
}

TEST(ContactTest, TorqueSourceUsesForceHysteresis) {
  ContactOptions o;
  o.source = ContactOptions::Source::kTorque;
  o.force_threshold_n = 30.0;
  o.force_hysteresis_n = 10.0;
  ContactDetector detector(1, o);
  EXPECT_EQ(RunSingleLeg(&detector, {10, 34, 36, 27, 24}),
            (std::vector<bool>{false, false, true, true, false}));
}

}  // namespace
}  // namespace vikd
