#include "synth/features/contours.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "synth/features/f0_scoring.h"

namespace headwarp::features {
namespace {

TEST(ContoursTest, HtkDeltaOfARampIsItsSlopeWithReplicatedEdges) {
  std::vector<double> c(10);
  for (int i = 0; i < 10; ++i) c[i] = 3.0 * i;
  const std::vector<double> d = HtkDelta(c, 2);
  for (int i = 2; i < 8; ++i) EXPECT_DOUBLE_EQ(d[i], 3.0);
  // Frame 0: (1 (c1 - c0) + 2 (c2 - c0)) / 10 = (3 + 12) / 10.
  EXPECT_DOUBLE_EQ(d[0], 1.5);
}

TEST(ContoursTest, MovingAverages) {
  const std::vector<double> c = {1, 2, 3, 4, 100};
  const std::vector<double> m = MovingAverage(c, 3);
  EXPECT_DOUBLE_EQ(m[0], 1.5);
  EXPECT_DOUBLE_EQ(m[2], 3.0);
  EXPECT_DOUBLE_EQ(m[4], 52.0);
  const std::vector<double> z = MovingAverageNonZero(std::vector<double>{0, 100, 110, 0, 120}, 3);
  EXPECT_EQ(z[0], 0.0);
  EXPECT_DOUBLE_EQ(z[1], 105.0);
  EXPECT_DOUBLE_EQ(z[2], 105.0);
  EXPECT_EQ(z[3], 0.0);
  EXPECT_DOUBLE_EQ(z[4], 120.0);
}

TEST(ContoursTest, LogF0IsInterpolatedThroughGapsAndHeldAtTheEnds) {
  std::vector<double> lf;
  ASSERT_TRUE(InterpolateLogF0(std::vector<double>{0, 100, 0, 0, 200, 0}, 150.0, &lf));
  EXPECT_DOUBLE_EQ(lf[0], std::log(100.0));
  EXPECT_DOUBLE_EQ(lf[1], std::log(100.0));
  EXPECT_NEAR(lf[2], std::log(100.0) + std::log(2.0) / 3.0, 1e-12);
  EXPECT_NEAR(lf[3], std::log(100.0) + 2.0 * std::log(2.0) / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(lf[5], std::log(200.0));
  EXPECT_FALSE(InterpolateLogF0(std::vector<double>{0, 0, 0}, 150.0, &lf));
  for (double v : lf) EXPECT_DOUBLE_EQ(v, std::log(150.0));
}

TEST(ContoursTest, LoudnessAndEnergyDefinitions) {
  const std::vector<float> frame(400, 0.5f);
  EXPECT_NEAR(LogEnergy(frame), std::log(0.25), 1e-12);
  const std::vector<double> w = HammingWindow(400);
  double sum = 0.0;
  for (double v : w) sum += v;
  EXPECT_NEAR(Loudness(frame, w, sum), std::pow(0.25 / 1e-6, 0.3), 1e-9);
  EXPECT_DOUBLE_EQ(LogEnergy(std::vector<float>(400, 0.0f)), std::log(kLogEnergyFloorPower));
}

TEST(F0ScoringTest, CountsVoicingGrossAndFineErrors) {
  // Reference at 15 ms; estimate at 100 Hz. Reference frame i is at 15 i ms, read from the
  // estimate frame round(1.5 i).
  const std::vector<double> ref = {0, 100, 100, 100, 0, 0};
  std::vector<double> est(10, 0.0);
  est[2] = 100.0;  // ref 1 (15 ms -> frame 2): exact
  est[3] = 150.0;  // ref 2 (30 ms -> frame 3): gross (50 %)
  est[5] = 0.0;    // ref 3 (45 ms -> frame 5): voiced as unvoiced
  est[6] = 120.0;  // ref 4 (60 ms -> frame 6): unvoiced as voiced
  F0ScoreOptions o;
  o.slack_frames = 0;
  const F0Score s = ScoreF0(ref, est, o);
  EXPECT_EQ(s.frames, 6);
  EXPECT_EQ(s.voicing_errors, 2);
  EXPECT_EQ(s.voiced_as_unvoiced, 1);
  EXPECT_EQ(s.unvoiced_as_voiced, 1);
  EXPECT_EQ(s.both_voiced, 2);
  EXPECT_EQ(s.gross_errors, 1);
  EXPECT_EQ(s.fine_frames, 1);
  EXPECT_DOUBLE_EQ(s.gpe_percent(), 50.0);
  EXPECT_NEAR(s.vde_percent(), 100.0 / 3.0, 1e-12);
  // A file-wide shift of one reference frame is forgiven with slack 1.
  const std::vector<double> ref2 = {0, 0, 100, 100, 100, 0, 0};
  std::vector<double> est2(11, 0.0);
  // The estimate runs one reference frame late: ref frames 2..4 (30..60 ms) are voiced in
  // it at 45..75 ms, i.e. estimate frames 5, 6 and 8 (round(4.5), 6, round(7.5)).
  for (int j : {5, 6, 8}) est2[j] = 100.0;
  o.slack_frames = 1;
  const F0Score shifted = ScoreF0(ref2, est2, o);
  EXPECT_EQ(shifted.voicing_errors, 0);
  o.slack_frames = 0;
  EXPECT_GT(ScoreF0(ref2, est2, o).voicing_errors, 0);
}

}  // namespace
}  // namespace headwarp::features
