#include "synth/eval/kinematics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace headwarp::eval {
namespace {

RotationCurve ConstantSpin(const Vec3& start, const Vec3& omega_rad_s, double rate_hz, int n,
                           bool body_frame) {
  RotationCurve c;
  c.rate_hz = rate_hz;
  const Quat q0 = QuatFromRotVec(start);
  for (int i = 0; i < n; ++i) {
    const Quat step = QuatFromRotVec(omega_rad_s * (i / rate_hz));
    c.r.push_back(RotVecFromQuat(body_frame ? q0 * step : step * q0));
  }
  return c;
}

TEST(KinematicsTest, ConstantSpinHasConstantSpeedAndNoAcceleration) {
  const Vec3 omega(0.3, -1.1, 0.5);
  for (bool body : {true, false}) {
    const RotationCurve c = ConstantSpin(Vec3(0.2, 0.9, -0.4), omega, 100.0, 200, body);
    const Kinematics k = ComputeKinematics(c, {.analysis_rate_hz = 0.0});
    ASSERT_EQ(k.speed_rad_s.size(), 199u);
    ASSERT_EQ(k.acceleration_rad_s2.size(), 198u);
    ASSERT_EQ(k.jerk_rad_s3.size(), 197u);
    for (double s : k.speed_rad_s) EXPECT_NEAR(s, omega.norm(), 1e-9);
    if (body) {
      for (double a : k.acceleration_rad_s2) EXPECT_NEAR(a, 0.0, 1e-6);
      for (double j : k.jerk_rad_s3) EXPECT_NEAR(j, 0.0, 1e-3);
    }
  }
}

TEST(KinematicsTest, SpeedIsRightAcrossTheRotationVectorWrap) {
  // About a fixed axis from 3.0 to 3.4 rad: the rotation vector flips sign at pi, the
  // rotation does not, so the speed must stay 2 rad/s.
  RotationCurve c;
  c.rate_hz = 100.0;
  const Vec3 axis = Vec3(1, 2, 2).normalized();
  for (int i = 0; i <= 20; ++i)
    c.r.push_back(RotVecFromQuat(QuatFromRotVec(axis * (3.0 + 0.02 * i))));
  const Kinematics k = ComputeKinematics(c, {.analysis_rate_hz = 0.0});
  for (double s : k.speed_rad_s) EXPECT_NEAR(s, 2.0, 1e-9);
  for (double a : k.acceleration_rad_s2) EXPECT_NEAR(a, 0.0, 1e-6);
}

TEST(KinematicsTest, SinusoidPeaksMatchDerivatives) {
  const double amp = 0.2, f = 1.5, w = 2.0 * kPi * f;
  RotationCurve c;
  c.rate_hz = 100.0;
  for (int i = 0; i < 400; ++i) c.r.push_back(Vec3(0.0, amp * std::sin(w * i / 100.0), 0.0));
  // Analysed at 100 Hz (no resampling) and at 50 Hz (resampled by slerp, exact on this grid).
  for (double rate : {0.0, 50.0}) {
    const Kinematics k = ComputeKinematics(c, {.analysis_rate_hz = rate});
    const double max_speed = *std::max_element(k.speed_rad_s.begin(), k.speed_rad_s.end());
    const double max_acc =
        *std::max_element(k.acceleration_rad_s2.begin(), k.acceleration_rad_s2.end());
    const double max_jerk = *std::max_element(k.jerk_rad_s3.begin(), k.jerk_rad_s3.end());
    EXPECT_NEAR(max_speed, amp * w, 0.01 * amp * w) << rate;
    EXPECT_NEAR(max_acc, amp * w * w, 0.03 * amp * w * w) << rate;
    EXPECT_NEAR(max_jerk, amp * w * w * w, 0.05 * amp * w * w * w) << rate;
  }
  EXPECT_DOUBLE_EQ(ComputeKinematics(c, {.analysis_rate_hz = 50.0}).rate_hz, 50.0);
}

TEST(KinematicsTest, ShortCurves) {
  RotationCurve c;
  EXPECT_TRUE(ComputeKinematics(c).speed_rad_s.empty());
  c.r.push_back(Vec3(0.1, 0, 0));
  EXPECT_TRUE(ComputeKinematics(c).speed_rad_s.empty());
}

TEST(DiversityTest, HandWorked) {
  RotationCurve c;
  c.r = {Vec3(0, 0, 0), Vec3(0.2, -0.4, 0.0)};
  // mean (0.1, -0.2, 0): each frame deviates by 0.1 + 0.2 + 0.
  EXPECT_NEAR(L1Diversity(c), 0.3, 1e-15);
  EXPECT_EQ(L1Diversity(RotationCurve{}), 0.0);
}

}  // namespace
}  // namespace headwarp::eval
