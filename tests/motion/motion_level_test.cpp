#include "synth/motion/motion_level.h"

#include <gtest/gtest.h>

#include <cmath>

namespace headwarp::motion {
namespace {

// A nod and a turn around a rest pose that is not the identity, 100 Hz.
RotationCurve Wobble(double amplitude_deg, double seconds = 4.0) {
  RotationCurve c;
  const Vec3 rest(0.1, -0.3, 0.05);
  const int n = static_cast<int>(seconds * 100);
  for (int i = 0; i < n; ++i) {
    const double t = i / 100.0;
    const Vec3 d(DegToRad(amplitude_deg) * std::sin(2 * kPi * 1.3 * t),
                 DegToRad(amplitude_deg) * 0.7 * std::sin(2 * kPi * 0.4 * t + 1.0),
                 DegToRad(amplitude_deg) * 0.2 * std::cos(2 * kPi * 2.1 * t));
    c.r.push_back(ComposeRotVec(rest, d));
  }
  return c;
}

TEST(MotionLevel, KarcherMeanAndLevelOfTwoPosesWorkedByHand) {
  // Two yaw poses at +-a about a pitch of 0.2 rad: the mean is halfway along the geodesic
  // and every sample lies a from it, so the level is a.
  const double a = DegToRad(5);
  const Vec3 centre(0.2, 0, 0);
  RotationCurve c;
  c.r = {ComposeRotVec(centre, Vec3(0, a, 0)), ComposeRotVec(centre, Vec3(0, -a, 0))};
  const MotionLevel level = MeasureMotionLevel(c);
  EXPECT_NEAR((level.mean - centre).norm(), 0.0, 1e-12);
  EXPECT_NEAR(level.rms_rad, a, 1e-12);
  EXPECT_EQ(MeasureMotionLevel(RotationCurve{}).rms_rad, 0.0);
}

TEST(MotionLevel, ScalingAboutTheMeanScalesTheLevelExactly) {
  const RotationCurve c = Wobble(3.0);
  const MotionLevel before = MeasureMotionLevel(c);
  for (const double k : {0.3, 1.7, 3.5}) {
    const MotionLevel after = MeasureMotionLevel(ScaleAboutMean(c, before.mean, k));
    EXPECT_NEAR(after.rms_rad, k * before.rms_rad, 1e-12) << k;
    EXPECT_NEAR((after.mean - before.mean).norm(), 0.0, 1e-12) << k;
  }
}

TEST(MotionLevel, MatchReachesTheReferenceAndStaysContinuous) {
  RotationCurve c = Wobble(2.0);
  const double reference = DegToRad(3.3);
  double largest_step = 0;
  for (int64_t i = 1; i < c.size(); ++i) {
    largest_step = std::max(largest_step, RelativeRotVec(c.r[i - 1], c.r[i]).norm());
  }
  const LevelMatch m = MatchMotionLevel(c, reference);
  EXPECT_EQ(m.outcome, LevelMatchOutcome::kScaled);
  EXPECT_NEAR(m.result_rad, reference, 1e-12);
  EXPECT_NEAR(MeasureMotionLevel(c).rms_rad, reference, 1e-12);
  EXPECT_NEAR(m.factor, reference / m.system_rad, 1e-12);
  // No jump: a step between neighbours grows at most by the factor (to first order).
  for (int64_t i = 1; i < c.size(); ++i) {
    EXPECT_LT(RelativeRotVec(c.r[i - 1], c.r[i]).norm(), 1.01 * m.factor * largest_step) << i;
  }
}

TEST(MotionLevel, FactorIsClampedAndStillCurvesAreLeftAlone) {
  RotationCurve c = Wobble(1.0);
  const double level = MeasureMotionLevel(c).rms_rad;
  LevelMatch m = MatchMotionLevel(c, 10 * level);
  EXPECT_EQ(m.outcome, LevelMatchOutcome::kClamped);
  EXPECT_EQ(m.factor, 4.0);
  EXPECT_NEAR(m.result_rad, 4 * level, 1e-12);

  RotationCurve still;
  still.r.assign(200, Vec3(0.1, 0.2, 0.0));
  const RotationCurve unchanged = still;
  m = MatchMotionLevel(still, DegToRad(2));
  EXPECT_EQ(m.outcome, LevelMatchOutcome::kSystemStill);
  EXPECT_EQ(m.factor, 1.0);
  EXPECT_EQ(still.r, unchanged.r);

  RotationCurve moving = Wobble(2.0);
  const RotationCurve before = moving;
  m = MatchMotionLevel(moving, 0.0);
  EXPECT_EQ(m.outcome, LevelMatchOutcome::kReferenceStill);
  EXPECT_EQ(m.factor, 1.0);
  EXPECT_EQ(moving.r, before.r);
  EXPECT_EQ(LevelMatchOutcomeName(LevelMatchOutcome::kReferenceStill), "reference_still");
}

}  // namespace
}  // namespace headwarp::motion
