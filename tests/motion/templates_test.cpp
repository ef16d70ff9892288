#include "synth/motion/templates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace headwarp::motion {
namespace {

constexpr double kRate = 100.0;

// A chain of frame-aligned templates from (frames, amplitude) pairs, starting rising at x0.
std::vector<Template> MakeChain(const std::vector<std::pair<int, double>>& spec, double x0) {
  std::vector<Template> out;
  Template first;
  first.start_s = 0;
  first.duration_s = spec[0].first / kRate;
  first.amplitude = spec[0].second;
  first.direction = 1;
  first.start_value = x0;
  first.end_value = x0 + spec[0].second;
  first.offset = first.end_value;
  out.push_back(first);
  for (size_t i = 1; i < spec.size(); ++i) {
    out.push_back(NextTemplate(out.back(), spec[i].first / kRate, spec[i].second));
  }
  return out;
}

int64_t ChainFrames(const std::vector<Template>& chain) {
  return static_cast<int64_t>(
             std::llround((chain.back().start_s + chain.back().duration_s) * kRate)) +
         1;
}

TEST(TemplateShapes, ProfilesMatchTheirFormulas) {
  // Eq. 18 written the paper's way: g = (-1)^(i+1) a cos(2 pi t / (4d)) + c, falling (i odd).
  Template t;
  t.start_s = 0;
  t.duration_s = 0.4;
  t.amplitude = 0.3;
  t.direction = -1;
  t.start_value = 0.5;
  t.end_value = 0.2;
  t.offset = 0.2;
  for (double time : {0.0, 0.05, 0.1, 0.2, 0.33, 0.4}) {
    const double paper = t.amplitude * std::cos(2 * kPi * time / (4 * t.duration_s)) + t.offset;
    EXPECT_NEAR(TemplateValue(t, TemplateShape::kQuarterCosine, time), paper, 1e-15) << time;
    const double half = 0.5 * (t.start_value + t.end_value) +
                        0.5 * t.amplitude * std::cos(kPi * time / t.duration_s);
    EXPECT_NEAR(TemplateValue(t, TemplateShape::kHalfCosine, time), half, 1e-15) << time;
  }
  // Minimum jerk: symmetric about the middle, zero slope at both ends.
  EXPECT_DOUBLE_EQ(ShapeProfile(TemplateShape::kMinimumJerk, 0.5), 0.5);
  const double h = 1e-6;
  for (TemplateShape s : {TemplateShape::kHalfCosine, TemplateShape::kMinimumJerk}) {
    EXPECT_NEAR(ShapeProfile(s, h) / h, 0.0, 1e-5);
    EXPECT_NEAR((1 - ShapeProfile(s, 1 - h)) / h, 0.0, 1e-5);
  }
  // Quarter cosine: zero slope at the start, pi/2 at the end (the velocity jump of Eq. 18).
  EXPECT_NEAR(ShapeProfile(TemplateShape::kQuarterCosine, h) / h, 0.0, 1e-5);
  EXPECT_NEAR((1 - ShapeProfile(TemplateShape::kQuarterCosine, 1 - h)) / h, kPi / 2, 1e-5);
}

TEST(TemplateShapes, FrequencyDefinitions) {
  Template t;
  t.duration_s = 0.25;
  EXPECT_DOUBLE_EQ(TemplateFrequencyHz(t, TemplateShape::kQuarterCosine), 1.0);
  EXPECT_DOUBLE_EQ(TemplateFrequencyHz(t, TemplateShape::kHalfCosine), 2.0);
  EXPECT_DOUBLE_EQ(TemplateFrequencyHz(t, TemplateShape::kMinimumJerk), 2.0);
  for (TemplateShape s : kAllTemplateShapes) {
    EXPECT_DOUBLE_EQ(DurationForFrequencyHz(TemplateFrequencyHz(t, s), s), 0.25);
    auto parsed = ParseTemplateShape(TemplateShapeName(s));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, s);
  }
  EXPECT_FALSE(ParseTemplateShape("cosine").ok());
}

TEST(TemplateShapes, NextTemplateFollowsEq4) {
  Template a;
  a.start_s = 1.0;
  a.duration_s = 0.5;
  a.amplitude = 0.2;
  a.direction = 1;
  a.start_value = -0.1;
  a.end_value = 0.1;
  a.offset = 0.1;
  const Template b = NextTemplate(a, 0.3, 0.05);
  EXPECT_DOUBLE_EQ(b.start_s, 1.5);
  EXPECT_EQ(b.direction, -1);
  EXPECT_DOUBLE_EQ(b.start_value, 0.1);
  EXPECT_DOUBLE_EQ(b.offset, 0.05);  // c_i = c_{i-1} + direction * a
  for (TemplateShape s : kAllTemplateShapes) {
    EXPECT_DOUBLE_EQ(TemplateValue(a, s, a.duration_s), TemplateValue(b, s, 0.0));
  }
}

class ChainTest : public ::testing::TestWithParam<TemplateShape> {};

TEST_P(ChainTest, RecoversExactChainAndReconstructsIt) {
  const TemplateShape shape = GetParam();
  const std::vector<std::pair<int, double>> spec = {{37, 0.10},  {22, 0.06}, {81, 0.15}, {15, 0.03},
                                                    {140, 0.20}, {44, 0.08}, {29, 0.05}};
  const std::vector<Template> chain = MakeChain(spec, -0.02);
  const int64_t n = ChainFrames(chain);
  const std::vector<double> x = Reconstruct(chain, shape, kRate, n);
  ASSERT_EQ(static_cast<int64_t>(x.size()), n);
  EXPECT_DOUBLE_EQ(x.front(), -0.02);
  EXPECT_NEAR(x.back(), chain.back().end_value, 1e-15);

  const std::vector<Template> got = SegmentAngle(x, kRate);
  // The chain starts at a minimum (frame 0) and ends at an extremum (the last frame): every
  // junction is found, so the same number of templates, with the same (d, a, c).
  ASSERT_EQ(got.size(), chain.size());
  for (size_t i = 0; i < chain.size(); ++i) {
    EXPECT_NEAR(got[i].start_s, chain[i].start_s, 1e-12) << i;
    EXPECT_NEAR(got[i].duration_s, chain[i].duration_s, 1e-12) << i;
    EXPECT_NEAR(got[i].amplitude, chain[i].amplitude, 1e-12) << i;
    EXPECT_NEAR(got[i].offset, chain[i].offset, 1e-12) << i;
    EXPECT_EQ(got[i].direction, chain[i].direction) << i;
  }
  EXPECT_TRUE(got.front().boundary);
  EXPECT_TRUE(got.back().boundary);
  EXPECT_FALSE(got[1].boundary);

  // Reconstruction from the recovered templates is exact, and the fit error is zero.
  const std::vector<double> y = Reconstruct(got, shape, kRate, n);
  for (int64_t i = 0; i < n; ++i) ASSERT_NEAR(y[i], x[i], 1e-12) << i;
  const ShapeFit fit = FitShape(x, kRate, got, shape);
  EXPECT_NEAR(fit.reconstruction_rms_deg, 0.0, 1e-9);
  EXPECT_NEAR(fit.normalised_rms, 0.0, 1e-9);
  EXPECT_EQ(fit.segments, static_cast<int64_t>(chain.size()) - 2);
  // A different shape does not fit exactly.
  const TemplateShape other = shape == TemplateShape::kQuarterCosine
                                  ? TemplateShape::kHalfCosine
                                  : TemplateShape::kQuarterCosine;
  EXPECT_GT(FitShape(x, kRate, got, other).normalised_rms, 0.01);
}

INSTANTIATE_TEST_SUITE_P(AllShapes, ChainTest, ::testing::ValuesIn(kAllTemplateShapes),
                         [](const ::testing::TestParamInfo<TemplateShape>& p) {
                           return std::string(TemplateShapeName(p.param));
                         });

TEST(Segmentation, MinimumDurationBeyondTheCurveMergesEverything) {
  // An infinite or huge minimum (analyze-motion --min-duration-s 1e999) was an out-of-range
  // double -> int64 cast (UBSan); it now behaves as a minimum as long as the curve.
  const std::vector<Template> chain = MakeChain({{50, 0.10}, {35, 0.07}, {90, 0.15}}, 0.0);
  const std::vector<double> x =
      Reconstruct(chain, TemplateShape::kHalfCosine, kRate, ChainFrames(chain));
  SegmentationOptions whole;
  whole.min_duration_s = static_cast<double>(x.size()) / kRate;
  const std::vector<Template> expected = SegmentAngle(x, kRate, whole);
  ASSERT_LT(expected.size(), chain.size()) << "a curve-long minimum must merge segments";
  for (double min_s : {std::numeric_limits<double>::infinity(), 1e300, 1e20}) {
    SegmentationOptions options;
    options.min_duration_s = min_s;
    const std::vector<Template> got = SegmentAngle(x, kRate, options);
    ASSERT_EQ(got.size(), expected.size()) << min_s;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].start_s, expected[i].start_s) << min_s;
      EXPECT_EQ(got[i].duration_s, expected[i].duration_s) << min_s;
    }
  }
}

TEST(Segmentation, HysteresisKeepsSegmentationUnderNoise) {
  const std::vector<std::pair<int, double>> spec = {{50, 0.10}, {35, 0.07}, {90, 0.15},
                                                    {40, 0.05}, {120, 0.2}, {60, 0.09}};
  const std::vector<Template> chain = MakeChain(spec, 0.0);
  const int64_t n = ChainFrames(chain);
  std::vector<double> x = Reconstruct(chain, TemplateShape::kHalfCosine, kRate, n);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, DegToRad(0.05));  // tracking jitter
  for (double& v : x) v += noise(rng);

  SegmentationOptions noisy_free;
  noisy_free.min_excursion_rad = 0;
  noisy_free.min_duration_s = 0;
  EXPECT_GT(SegmentAngle(x, kRate, noisy_free).size(), chain.size() * 3)
      << "without hysteresis the noise makes many segments (so this test can fail)";

  const std::vector<Template> got = SegmentAngle(x, kRate);
  // Noise may leave one more tiny boundary template at the end (the last sample need not be
  // the extremum any more); the interior templates are all there.
  ASSERT_GE(got.size(), chain.size());
  ASSERT_LE(got.size(), chain.size() + 1);
  for (size_t i = 1; i + 1 < chain.size(); ++i) {
    // Extrema of a half cosine are flat: noise moves them by a few frames at most.
    EXPECT_NEAR(got[i].start_s, chain[i].start_s, 0.06) << i;
    EXPECT_NEAR(got[i].duration_s, chain[i].duration_s, 0.10) << i;
    EXPECT_NEAR(got[i].amplitude, chain[i].amplitude, DegToRad(0.5)) << i;
    EXPECT_EQ(got[i].direction, chain[i].direction) << i;
  }
}

TEST(Segmentation, ShortWiggleIsMergedButFastLargeSwingStays) {
  // A slow rise of 0.2 rad over 1 s, and back, with a 1.5 degree dip 0.3 s into the rise.
  std::vector<double> x(201);
  for (int i = 0; i <= 100; ++i) x[i] = 0.2 * ShapeProfile(TemplateShape::kHalfCosine, i / 100.0);
  for (int i = 101; i <= 200; ++i)
    x[i] = 0.2 - 0.2 * ShapeProfile(TemplateShape::kHalfCosine, (i - 100) / 100.0);
  for (int i = 28; i <= 32; ++i) x[i] -= DegToRad(1.5) * (1 - std::abs(i - 30) / 2.5);
  SegmentationOptions no_duration;
  no_duration.min_duration_s = 0;
  EXPECT_EQ(SegmentAngle(x, kRate, no_duration).size(), 4u) << "dip seen without the duration rule";
  const auto merged = SegmentAngle(x, kRate);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_NEAR(merged[0].duration_s, 1.0, 1e-12);
  EXPECT_NEAR(merged[0].amplitude, 0.2, 1e-12);

  // A 40 ms swing of 5 degrees up and back down is a real fast movement: kept.
  std::vector<double> y(300, 0.0);
  for (int i = 100; i <= 104; ++i)
    y[i] = DegToRad(5.0) * ShapeProfile(TemplateShape::kHalfCosine, (i - 100) / 4.0);
  for (int i = 105; i <= 108; ++i)
    y[i] = DegToRad(5.0) * (1 - ShapeProfile(TemplateShape::kHalfCosine, (i - 104) / 4.0));
  const auto fast = SegmentAngle(y, kRate);
  bool found = false;
  for (const auto& t : fast) {
    if (!t.boundary && t.direction < 0 && std::abs(t.duration_s - 0.04) < 1e-9) found = true;
  }
  EXPECT_TRUE(found) << "fast swing merged away";
}

TEST(Segmentation, DegenerateInputs) {
  EXPECT_TRUE(SegmentAngle({}, kRate).empty());
  EXPECT_TRUE(SegmentAngle({0.3}, kRate).empty());
  const auto flat = SegmentAngle(std::vector<double>(50, 0.1), kRate);
  ASSERT_EQ(flat.size(), 1u);
  EXPECT_TRUE(flat[0].boundary);
  EXPECT_NEAR(flat[0].duration_s, 0.49, 1e-12);
  EXPECT_EQ(
      FitShape(std::vector<double>(50, 0.1), kRate, flat, TemplateShape::kHalfCosine).segments, 0);
}

TEST(Segmentation, NormalisedSegmentFallsFromOneToZero) {
  const std::vector<Template> chain = MakeChain({{40, 0.1}, {60, 0.2}, {30, 0.1}}, 0.0);
  const auto x = Reconstruct(chain, TemplateShape::kMinimumJerk, kRate, ChainFrames(chain));
  for (const Template& t : chain) {
    const auto v = NormalisedSegment(x, kRate, t, 11);
    ASSERT_EQ(v.size(), 11u);
    EXPECT_NEAR(v.front(), 1.0, 1e-12);
    EXPECT_NEAR(v.back(), 0.0, 1e-12);
    EXPECT_NEAR(v[5], 0.5, 1e-12);  // minimum jerk is symmetric
  }
}

}  // namespace
}  // namespace headwarp::motion
