#include "synth/eval/beats.h"

#include <gtest/gtest.h>

#include <cmath>

namespace headwarp::eval {
namespace {

TEST(ScoreBeatsTest, HandWorked) {
  const std::vector<double> onsets = {1.0, 2.0};
  const std::vector<double> beats = {1.3, 2.0, 5.0};
  const BeatConsistency bc = ScoreBeats(onsets, beats, 0.3);
  EXPECT_NEAR(bc.score, 0.5 * (std::exp(-0.09 / 0.18) + 1.0), 1e-12);
  EXPECT_NEAR(bc.mean_abs_dt_s, 0.15, 1e-12);
  EXPECT_EQ(bc.num_audio_onsets, 2);
  EXPECT_EQ(bc.num_motion_beats, 3);
  EXPECT_EQ(ScoreBeats(onsets, std::vector<double>{}).score, 0.0);
  EXPECT_TRUE(std::isnan(ScoreBeats(std::vector<double>{}, beats).score));
}

TEST(SpeedMinimaTest, ProminenceDropsRipple) {
  // Two deep minima (indices 2 and 8) and one shallow ripple (index 5).
  const std::vector<double> s = {5, 3, 0.5, 3, 5, 4.9, 5, 3, 0.2, 3, 5};
  const auto deep = SpeedMinimaTimes(s, 10.0, 0.1, BeatRule::kProminence);
  ASSERT_EQ(deep.size(), 2u);
  EXPECT_DOUBLE_EQ(deep[0], 0.25);
  EXPECT_DOUBLE_EQ(deep[1], 0.85);
  // Literal rule: minima whose value exceeds 0.1 x mean speed (0.1 x 3.41 = 0.34): the 0.5
  // minimum and the ripple survive, the 0.2 minimum does not.
  const auto literal = SpeedMinimaTimes(s, 10.0, 0.1, BeatRule::kMinimumAboveFraction);
  ASSERT_EQ(literal.size(), 2u);
  EXPECT_DOUBLE_EQ(literal[0], 0.25);
  EXPECT_DOUBLE_EQ(literal[1], 0.55);
}

TEST(MotionBeatsTest, SinusoidBeatsAtTheTurningPoints) {
  // yaw = A sin(2 pi f t): the speed is zero at t = (2k + 1) / (4 f).
  const double f = 1.0;
  RotationCurve c;
  c.rate_hz = 100.0;
  for (int i = 0; i < 500; ++i) c.r.push_back(Vec3(0, 0.2 * std::sin(2 * kPi * f * i / 100.0), 0));
  const std::vector<double> beats = MotionBeatTimes(c);
  ASSERT_GE(beats.size(), 9u);
  for (double t : beats) {
    const double k = (t * 4.0 * f - 1.0) / 2.0;
    EXPECT_NEAR(k, std::round(k), 0.07) << t;  // within ~1 frame at 30 Hz
  }
  // A still head has no beats.
  RotationCurve still;
  still.r.assign(300, Vec3(0.1, 0.2, 0.0));
  EXPECT_TRUE(MotionBeatTimes(still).empty());
}

TEST(OnsetsTest, LoudnessStepsGiveOnsets) {
  features::FeatureTrack track;
  track.loudness.assign(600, 0.05);
  track.f0_hz.assign(600, 0.0);
  // Syllable-like bursts starting at frames 100, 250 and 400.
  for (int start : {100, 250, 400}) {
    for (int i = 0; i < 20; ++i) track.loudness[start + i] = 1.0 + 0.01 * (i % 3);
  }
  const std::vector<double> onsets = AudioOnsetTimes(track);
  ASSERT_EQ(onsets.size(), 3u);
  EXPECT_DOUBLE_EQ(onsets[0], 1.0);
  EXPECT_DOUBLE_EQ(onsets[1], 2.5);
  EXPECT_DOUBLE_EQ(onsets[2], 4.0);
  features::FeatureTrack silence;
  silence.loudness.assign(300, 0.0);
  EXPECT_TRUE(AudioOnsetTimes(silence).empty());
}

TEST(BeatConsistencyTest, AlignedMotionScoresHigherThanShifted) {
  // Onsets every 0.5 s; motion with speed minima exactly there vs a quarter period later.
  features::FeatureTrack track;
  track.loudness.assign(1000, 0.05);
  for (int start = 50; start + 10 < 1000; start += 50) {
    for (int i = 0; i < 10; ++i) track.loudness[start + i] = 1.0;
  }
  const std::vector<double> onsets = AudioOnsetTimes(track);
  ASSERT_GE(onsets.size(), 15u);
  auto curve_with_phase = [](double phase_s) {
    RotationCurve c;
    c.rate_hz = 100.0;
    // Speed of sin(2 pi t) is zero at t = 0.25 + k/2, so shift by -0.25 + phase.
    for (int i = 0; i < 1000; ++i) {
      c.r.push_back(Vec3(0.1 * std::sin(2 * kPi * (i / 100.0 + 0.25 - phase_s)), 0, 0));
    }
    return c;
  };
  const double aligned = ScoreBeats(onsets, MotionBeatTimes(curve_with_phase(0.0))).score;
  const double shifted = ScoreBeats(onsets, MotionBeatTimes(curve_with_phase(0.25))).score;
  EXPECT_GT(aligned, 0.95);
  EXPECT_LT(shifted, aligned - 0.2);
}

}  // namespace
}  // namespace headwarp::eval
