#include "core/curve.h"

#include <gtest/gtest.h>

#include "core/clock.h"

namespace headwarp {
namespace {

TEST(ClockTest, FrameCountsFollowTheConvention) {
  EXPECT_EQ(NumFrames(60.0, 25.0), 1500);
  EXPECT_EQ(NumFrames(60.0 + 1e-12, 25.0), 1500);
  EXPECT_EQ(NumFrames(60.01, 25.0), 1501);
  EXPECT_EQ(NumFrames(0.0, 100.0), 0);
  EXPECT_EQ(NumFrames(-1.0, 100.0), 0);
  EXPECT_EQ(NumFrames(0.001, 100.0), 1);
  EXPECT_EQ(NumFrames(64.097, 100.0), 6410);
  EXPECT_DOUBLE_EQ(FrameTime(3, 100.0), 0.03);
  EXPECT_EQ(NearestFrame(0.0249, 100.0), 2);
  EXPECT_EQ(NearestFrame(0.025, 100.0), 3);
}

RotationCurve Ramp(double rate_hz, int n, double slope_rad_per_s) {
  RotationCurve c;
  c.rate_hz = rate_hz;
  for (int i = 0; i < n; ++i) c.r.push_back(Vec3(0, slope_rad_per_s * i / rate_hz, 0));
  return c;
}

TEST(CurveTest, ResamplingARotationAboutOneAxisIsLinearInAngle) {
  const RotationCurve c30 = Ramp(30.0, 91, 0.3);  // 3 s at 30 fps
  const RotationCurve c100 = Resample(c30, 100.0);
  EXPECT_EQ(c100.size(), NumFrames(91 / 30.0, 100.0));
  for (int64_t j = 0; j < c100.size(); ++j) {
    const double t = std::min(j / 100.0, 90 / 30.0);
    EXPECT_NEAR(c100.r[j].y(), 0.3 * t, 1e-12) << j;
    EXPECT_NEAR(c100.r[j].x(), 0.0, 1e-15);
  }
}

TEST(CurveTest, SampleHoldsBeyondTheEndsAndHitsSamplesExactly) {
  const RotationCurve c = Ramp(100.0, 11, 1.0);
  EXPECT_EQ(c.At(-1.0), c.r.front());
  EXPECT_EQ(c.At(5.0), c.r.back());
  EXPECT_EQ(c.At(0.05), c.r[5]);
}

TEST(CurveTest, SlerpIsUsedNotComponentInterpolation) {
  // Two rotations about different axes: the midpoint by slerp differs from the mean vector.
  RotationCurve c;
  c.rate_hz = 1.0;
  c.r = {Vec3(1.2, 0, 0), Vec3(0, 1.2, 0)};
  const Vec3 mid = c.At(0.5);
  const Vec3 expect = SlerpRotVec(c.r[0], c.r[1], 0.5);
  EXPECT_LT((mid - expect).norm(), 1e-14);
  EXPECT_GT((mid - Vec3(0.6, 0.6, 0)).norm(), 1e-3);
}

TEST(CurveTest, SliceRetimesToZero) {
  const RotationCurve c = Ramp(100.0, 1000, 0.1);
  const RotationCurve s = Slice(c, 2.0, 3.0);
  EXPECT_EQ(s.size(), 300);
  EXPECT_NEAR(s.r[0].y(), 0.2, 1e-12);
  EXPECT_NEAR(s.r[299].y(), 0.1 * 4.99, 1e-12);
}

TEST(CurveTest, ValidateNamesTheBadFrame) {
  RotationCurve c = Ramp(100.0, 10, 0.1);
  EXPECT_TRUE(ValidateCurve(c, "x.csv").ok());
  c.r[7].x() = std::nan("");
  const Status s = ValidateCurve(c, "x.csv");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("frame 7"), std::string::npos) << s.message();
  c.r[7].x() = 0;
  c.rate_hz = 0;
  EXPECT_FALSE(ValidateCurve(c, "x.csv").ok());
}

}  // namespace
}  // namespace headwarp
