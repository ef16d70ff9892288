#include "synth/eval/systems.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/csv.h"
#include "tests/common/test_support.h"

namespace headwarp::eval {
namespace {

constexpr int kFrames = 2000;  // 20 s at 100 Hz

// Loudness bursts of 0.3 s starting at 0.5 s + k (k = 0, 1, ...): one audio onset per second.
features::FeatureTrack BurstTrack() {
  features::FeatureTrack t;
  for (int i = 0; i < kFrames; ++i) {
    const double s = i / 100.0;
    const double phase = std::fmod(s + 0.5, 1.0);
    const bool burst = phase < 0.3;
    t.f0_hz.push_back(burst ? 120.0 : 0.0);
    t.loudness.push_back(burst ? 1.0 : 0.05);
  }
  t.loudness_smooth = t.loudness;
  return t;
}

// Yaw = amplitude sin(2 pi f t), 100 Hz.
RotationCurve Nod(double f_hz, double amplitude_rad) {
  RotationCurve c;
  c.rate_hz = 100.0;
  for (int i = 0; i < kFrames; ++i) {
    c.r.push_back(Vec3(0.0, amplitude_rad * std::sin(2 * kPi * f_hz * i / 100.0), 0.0));
  }
  return c;
}

std::vector<ClipSystems> Clips() {
  ClipSystems clip;
  clip.clip = "nod";
  clip.track = BurstTrack();
  clip.curves = {{"natural", Nod(0.5, 0.1)},
                 {"copy", Nod(0.5, 0.1)},
                 {"fast", Nod(1.5, 0.1)},
                 {"still", Nod(0.5, 0.0)}};
  return {clip};
}

TEST(CompareSystemsTest, SameMeasuresForEverySystem) {
  auto r = CompareSystems(Clips(), ComparisonOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->systems.size(), 4u);
  const SystemResult& nat = r->systems[0];
  const SystemResult& copy = r->systems[1];
  const SystemResult& fast = r->systems[2];
  const SystemResult& still = r->systems[3];
  EXPECT_EQ(nat.system, "natural");
  EXPECT_NEAR(r->audio_seconds, 20.0, 1e-9);
  // |d yaw / dt| = A w |cos|: its median over a whole number of periods is A w cos(pi / 4).
  const double median_deg_s = RadToDeg(0.1 * 2 * kPi * 0.5) * std::cos(kPi / 4);
  EXPECT_NEAR(nat.speed.summary.p50, median_deg_s, 0.02 * median_deg_s);
  EXPECT_NEAR(fast.speed.summary.p50 / nat.speed.summary.p50, 3.0, 0.05);
  EXPECT_NEAR(fast.jerk.summary.p50 / nat.jerk.summary.p50, 27.0, 2.0);
  // A system identical to natural motion is at distance zero; others are not.
  EXPECT_EQ(copy.speed.wasserstein, 0.0);
  EXPECT_EQ(copy.jerk.jensen_shannon_bits, 0.0);
  EXPECT_EQ(nat.speed.wasserstein, 0.0);
  EXPECT_GT(fast.speed.wasserstein, 10.0);
  EXPECT_GT(fast.speed.jensen_shannon_bits, 0.3);
  EXPECT_NEAR(still.speed.wasserstein, nat.speed.summary.mean, 1e-6);
  // Templates: half cycles of 1 / (2 f) s, frequency f under the half-cosine definition.
  EXPECT_NEAR(nat.template_frequency.summary.p50, 0.5, 0.03);
  EXPECT_NEAR(fast.template_frequency.summary.p50, 1.5, 0.1);
  EXPECT_NEAR(nat.template_amplitude.summary.p50, RadToDeg(0.2), 0.3);
  EXPECT_EQ(copy.template_frequency.wasserstein, 0.0);
  EXPECT_GT(fast.template_frequency.wasserstein, 0.8);
  EXPECT_EQ(still.template_frequency.summary.count, 0);  // no movement, no template
  // Beats: the turning points of the 0.5 Hz nod fall on the onsets, a still head has none.
  EXPECT_GT(nat.beat_consistency, 0.9);
  EXPECT_EQ(copy.beat_consistency, nat.beat_consistency);
  EXPECT_EQ(still.beat_consistency, 0.0);
  EXPECT_EQ(still.motion_beats, 0);
  EXPECT_NEAR(nat.motion_beats_per_s, 1.0, 0.1);
  EXPECT_NEAR(fast.motion_beats_per_s, 3.0, 0.2);
  EXPECT_GT(nat.l1_diversity_rad, 0.05);
  EXPECT_EQ(still.l1_diversity_rad, 0.0);
  EXPECT_EQ(r->clip_beats.size(), 4u);
  // Template distances per angle and pooled, two measures, for every system with templates
  // but natural (copy and fast; the still head has none).
  EXPECT_EQ(r->template_distances.size(), 2u * 4u * 2u);
}

TEST(CompareSystemsTest, RejectsInconsistentSystems) {
  std::vector<ClipSystems> clips = Clips();
  std::swap(clips[0].curves[0], clips[0].curves[1]);
  EXPECT_FALSE(CompareSystems(clips, {}).ok());
  std::vector<ClipSystems> two = Clips();
  two.push_back(two[0]);
  two[1].clip = "second";
  two[1].curves.pop_back();
  const auto r = CompareSystems(two, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("second"), std::string::npos) << r.status().ToString();
  EXPECT_FALSE(CompareSystems({}, {}).ok());
}

TEST(CompareSystemsTest, WritesTheSideBySideFiles) {
  auto r = CompareSystems(Clips(), ComparisonOptions{});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  headwarp::testing::TempDir tmp;
  // No figure here (a script that does not exist is a warning, not an error).
  ASSERT_TRUE(WriteSystemComparison(*r, tmp.path(), (tmp / "none.py").string()).ok());
  auto table = ReadCsv(tmp / "systems.csv");
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  ASSERT_EQ(table->rows.size(), 4u);
  EXPECT_EQ(table->rows[2][0], "fast");
  for (const char* f : {"systems.json", "samples.csv", "beats.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(tmp / f)) << f;
  }
  const std::string text = FormatSystemTable(*r);
  EXPECT_NE(text.find("natural"), std::string::npos);
  EXPECT_NE(text.find("still"), std::string::npos);
  EXPECT_NE(text.find("beat consistency"), std::string::npos);
}

}  // namespace
}  // namespace headwarp::eval
