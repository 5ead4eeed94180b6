// SmootherOptions / InitOptions: the per-axis leg-bias accessors and their validation.
#include "vikd/estimation/smoother_options.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace vikd {
namespace {

using ::testing::HasSubstr;

TEST(SmootherOptionsTest, LegBiasZFollowsTheOtherAxesUnlessSet) {
  SmootherOptions o;
  std::string why;
  ASSERT_TRUE(o.IsValid(&why)) << why;
  ASSERT_TRUE(o.init.IsValid(&why)) << why;
  EXPECT_EQ(o.LegBiasRandomWalk(), Eigen::Vector3d::Constant(o.leg_bias_random_walk));
  EXPECT_EQ(o.init.LegBiasSigma(), Eigen::Vector3d::Constant(o.init.leg_bias_sigma));
  o.leg_bias_random_walk = 1e-3;
  o.leg_bias_random_walk_z = 1e-4;
  o.init.leg_bias_sigma = 0.03;
  o.init.leg_bias_sigma_z = 0.001;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  EXPECT_TRUE(o.init.IsValid(&why)) << why;
  EXPECT_EQ(o.LegBiasRandomWalk(), Eigen::Vector3d(1e-3, 1e-3, 1e-4));
  EXPECT_EQ(o.init.LegBiasSigma(), Eigen::Vector3d(0.03, 0.03, 0.001));
}

TEST(SmootherOptionsTest, BadLegBiasZIsNamed) {
  SmootherOptions o;
  std::string why;
  o.leg_bias_random_walk_z = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("leg_bias_random_walk_z"));
  o.leg_bias_random_walk_z = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
  o.init.leg_bias_sigma_z = 0.0;
  EXPECT_FALSE(o.init.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("leg_bias_sigma_z"));
  o.init.leg_bias_sigma_z = INFINITY;
  EXPECT_FALSE(o.init.IsValid(&why));
}

TEST(SmootherOptionsTest, BadLegScaleOptionsAreNamed) {
  SmootherOptions o;
  std::string why;
  EXPECT_FALSE(o.estimate_leg_scale);
  o.estimate_leg_scale = true;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.leg_scale_random_walk = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("leg_scale_random_walk"));
  o.leg_scale_random_walk = INFINITY;
  EXPECT_FALSE(o.IsValid(&why));
  o.init.leg_scale_sigma = -0.1;
  EXPECT_FALSE(o.init.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("sigma"));
}

}  // namespace
}  // namespace vikd
