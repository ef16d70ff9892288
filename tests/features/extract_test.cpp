#include "synth/features/extract.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/file_util.h"
#include "core/log.h"
#include "tests/common/test_support.h"
#include "tests/features/signals.h"

namespace headwarp::features {
namespace {

using testing::AddWhiteNoise;
using testing::Glide;
using testing::HarmonicComplex;
using testing::PulseTrain;
using testing::Sine;
using testing::WhiteNoise;

FeatureOptions WithTracker(PitchTracker tracker) {
  FeatureOptions o;
  o.tracker = tracker;
  return o;
}

// Fraction of the interior frames (5 frames in from each edge) whose F0 is within `tol`
// (relative) of f0_hz.
double FractionWithin(const FeatureTrack& track, double f0_hz, double tol) {
  int64_t good = 0, total = 0;
  for (int64_t i = 5; i + 5 < track.size(); ++i) {
    ++total;
    if (track.f0_hz[i] > 0.0 && std::abs(track.f0_hz[i] - f0_hz) <= tol * f0_hz) ++good;
  }
  return total > 0 ? static_cast<double>(good) / static_cast<double>(total) : 0.0;
}

void ExpectAllChannelsFinite(const FeatureTrack& t) {
  const size_t n = t.f0_hz.size();
  for (const auto* ch :
       {&t.f0_hz, &t.voicing_prob, &t.log_energy, &t.d_log_energy, &t.loudness,
        &t.log_energy_smooth, &t.d_log_energy_smooth, &t.loudness_smooth, &t.log_f0_interp}) {
    ASSERT_EQ(ch->size(), n);
    for (double v : *ch) ASSERT_TRUE(std::isfinite(v));
  }
  ASSERT_EQ(t.voiced.size(), n);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(t.voiced[i] != 0, t.f0_hz[i] > 0.0);
    EXPECT_GE(t.voicing_prob[i], 0.0);
    EXPECT_LE(t.voicing_prob[i], 1.0);
  }
}

class KnownF0Test : public ::testing::TestWithParam<double> {};

TEST_P(KnownF0Test, DefaultTrackerFindsHarmonicComplexAndPulseTrainWithinOnePercent) {
  const double f0 = GetParam();
  for (const Waveform& w : {HarmonicComplex(f0, 0.6), PulseTrain(f0, 0.6)}) {
    Result<FeatureTrack> t = Extract(w, WithTracker(PitchTracker::kDefault));
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ExpectAllChannelsFinite(*t);
    EXPECT_EQ(FractionWithin(*t, f0, 0.01), 1.0) << f0 << " Hz";
  }
}

TEST_P(KnownF0Test, DefaultTrackerWithin2PercentAt10DbSnr) {
  const double f0 = GetParam();
  Waveform w = HarmonicComplex(f0, 1.0);
  AddWhiteNoise(&w, 10.0, static_cast<unsigned>(f0));
  Result<FeatureTrack> t = Extract(w, WithTracker(PitchTracker::kDefault));
  ASSERT_TRUE(t.ok());
  EXPECT_GE(FractionWithin(*t, f0, 0.02), 0.95) << f0 << " Hz";
}

INSTANTIATE_TEST_SUITE_P(Range, KnownF0Test,
                         ::testing::Values(60.0, 80.0, 100.0, 120.0, 150.0, 200.0, 250.0, 300.0,
                                           350.0, 400.0, 450.0));

// openSMILE's ACF tracker: 25 ms frames reach voicing >= 0.55 only with about three or more
// periods in the window, so its range starts near 120 Hz (reported in docs/features.md).
class AcfKnownF0Test : public ::testing::TestWithParam<double> {};

TEST_P(AcfKnownF0Test, AcfTrackerWithinOnePercent) {
  const double f0 = GetParam();
  for (const Waveform& w : {HarmonicComplex(f0, 0.6), PulseTrain(f0, 0.6)}) {
    Result<FeatureTrack> t = Extract(w, WithTracker(PitchTracker::kAcf));
    ASSERT_TRUE(t.ok());
    ExpectAllChannelsFinite(*t);
    EXPECT_EQ(FractionWithin(*t, f0, 0.01), 1.0) << f0 << " Hz";
  }
}

INSTANTIATE_TEST_SUITE_P(Range, AcfKnownF0Test,
                         ::testing::Values(150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0));

TEST(ExtractTest, GlideFrom100To300HzIsFollowed) {
  for (PitchTracker tracker : {PitchTracker::kDefault}) {
    Result<FeatureTrack> t = Extract(Glide(100.0, 300.0, 2.0), WithTracker(tracker));
    ASSERT_TRUE(t.ok());
    for (int64_t i = 5; i + 5 < t->size(); ++i) {
      const double expected = 100.0 + 200.0 * (static_cast<double>(i) * 0.01) / 2.0;
      EXPECT_NEAR(t->f0_hz[i], expected, 0.02 * expected) << "frame " << i;
    }
  }
}

TEST(ExtractTest, SilenceIsUnvoicedAtTheEnergyFloor) {
  for (PitchTracker tracker : {PitchTracker::kDefault, PitchTracker::kAcf}) {
    Waveform w{16000.0, std::vector<float>(16000, 0.0f)};
    ScopedLogCapture capture;
    Result<FeatureTrack> t = Extract(w, WithTracker(tracker));
    ASSERT_TRUE(t.ok());
    ExpectAllChannelsFinite(*t);
    EXPECT_EQ(t->size(), 100);
    for (int64_t i = 0; i < t->size(); ++i) {
      EXPECT_EQ(t->f0_hz[i], 0.0);
      EXPECT_NEAR(t->log_energy[i], std::log(8.674676e-19), 1e-9);
      EXPECT_EQ(t->loudness[i], 0.0);
      EXPECT_DOUBLE_EQ(t->log_f0_interp[i], std::log(150.0));  // documented fallback
    }
    EXPECT_TRUE(capture.Contains(LogLevel::kWarning, "no voiced frames"));
  }
}

TEST(ExtractTest, WhiteNoiseIsMostlyUnvoiced) {
  for (PitchTracker tracker : {PitchTracker::kDefault, PitchTracker::kAcf}) {
    Result<FeatureTrack> t = Extract(WhiteNoise(2.0, 0.1, 7), WithTracker(tracker));
    ASSERT_TRUE(t.ok());
    int64_t voiced = 0;
    for (uint8_t v : t->voiced) voiced += v;
    EXPECT_LT(static_cast<double>(voiced), 0.1 * static_cast<double>(t->size()))
        << PitchTrackerName(tracker);
  }
}

TEST(ExtractTest, SineLogEnergyIsLnOfHalfTheSquaredAmplitude) {
  FeatureOptions o;
  o.sma_frames = 1;
  for (double a : {0.01, 0.1, 0.5, 0.9}) {
    // 440 Hz: exactly 11 periods per 25 ms window, so the mean square is A^2 / 2.
    Result<FeatureTrack> t = Extract(Sine(440.0, a, 1.0), o);
    ASSERT_TRUE(t.ok());
    for (int64_t i = 2; i + 2 < t->size(); ++i) {
      EXPECT_NEAR(t->log_energy[i], std::log(a * a / 2.0), 1e-3) << "A=" << a << " frame " << i;
    }
  }
}

TEST(ExtractTest, LoudnessScalesAsAmplitudeToThePowerPointSix) {
  FeatureOptions o;
  Result<FeatureTrack> quiet = Extract(HarmonicComplex(200.0, 0.5, 16000.0, 10, 0.05), o);
  Result<FeatureTrack> loud = Extract(HarmonicComplex(200.0, 0.5, 16000.0, 10, 0.4), o);
  ASSERT_TRUE(quiet.ok() && loud.ok());
  for (int64_t i = 0; i < quiet->size(); ++i) {
    EXPECT_NEAR(loud->loudness[i] / quiet->loudness[i], std::pow(8.0, 0.6), 1e-3);
  }
  // And the absolute definition: a sine of amplitude A has I = A^2 / 2.
  o.sma_frames = 1;
  Result<FeatureTrack> sine = Extract(Sine(440.0, 0.2, 0.5), o);
  ASSERT_TRUE(sine.ok());
  EXPECT_NEAR(sine->loudness[20], std::pow(0.02 / 1e-6, 0.3), 0.01 * std::pow(0.02 / 1e-6, 0.3));
}

TEST(ExtractTest, OtherRatesAreResampledAndAgree) {
  Result<FeatureTrack> ref = Extract(HarmonicComplex(180.0, 1.0, 16000.0), {});
  ASSERT_TRUE(ref.ok());
  for (double rate : {22050.0, 44100.0, 48000.0}) {
    Result<FeatureTrack> t = Extract(HarmonicComplex(180.0, 1.0, rate), {});
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_EQ(t->size(), ref->size()) << rate;
    for (int64_t i = 3; i + 3 < t->size(); ++i) {
      EXPECT_NEAR(t->f0_hz[i], ref->f0_hz[i], 0.005 * 180.0) << rate << " frame " << i;
      EXPECT_NEAR(t->log_energy[i], ref->log_energy[i], 0.02) << rate << " frame " << i;
      EXPECT_NEAR(t->loudness[i], ref->loudness[i], 0.01 * ref->loudness[i]) << rate;
      EXPECT_NEAR(t->voicing_prob[i], ref->voicing_prob[i], 0.02) << rate;
    }
  }
}

TEST(ExtractTest, NonFiniteSamplesAreAnError) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    Waveform w = Sine(200.0, 0.1, 0.5);
    w.samples[1234] = bad;
    Result<FeatureTrack> t = Extract(w, {});
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(t.status().message().find("sample 1234"), std::string::npos) << t.status().message();
  }
  Waveform bad_rate{0.0, std::vector<float>(1000, 0.0f)};
  EXPECT_FALSE(Extract(bad_rate, {}).ok());
}

TEST(ExtractTest, ShorterThanOneWindowGivesAnEmptyTrackAndAWarning) {
  for (size_t n : {0u, 1u, 399u}) {
    ScopedLogCapture capture;
    Result<FeatureTrack> t = Extract(Waveform{16000.0, std::vector<float>(n, 0.1f)}, {});
    ASSERT_TRUE(t.ok());
    EXPECT_EQ(t->size(), 0);
    EXPECT_TRUE(capture.Contains(LogLevel::kWarning, "shorter than one 25 ms")) << n;
  }
  Result<FeatureTrack> t = Extract(Sine(200.0, 0.1, 400.0 / 16000.0), {});
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t->size(), 3);
  ExpectAllChannelsFinite(*t);
}

TEST(ExtractTest, ClippedAndDcOffsetSpeechLikeSignalsStillTrack) {
  Waveform clipped = HarmonicComplex(150.0, 1.0, 16000.0, 10, 1.2);
  for (float& v : clipped.samples) v = std::clamp(v, -0.3f, 0.3f);
  Waveform offset = HarmonicComplex(150.0, 1.0);
  for (float& v : offset.samples) v += 0.4f;
  for (const Waveform& w : {clipped, offset}) {
    Result<FeatureTrack> t = Extract(w, {});
    ASSERT_TRUE(t.ok());
    ExpectAllChannelsFinite(*t);
    EXPECT_GE(FractionWithin(*t, 150.0, 0.01), 0.95);
  }
  // A pure DC offset is not voiced.
  Result<FeatureTrack> dc = Extract(Waveform{16000.0, std::vector<float>(16000, 0.5f)}, {});
  ASSERT_TRUE(dc.ok());
  for (double f : dc->f0_hz) EXPECT_EQ(f, 0.0);
}

TEST(ExtractTest, OptionsAreValidated) {
  FeatureOptions o;
  o.f0_min_hz = 300.0;
  o.f0_max_hz = 200.0;
  EXPECT_EQ(Extract(Sine(200.0, 0.1, 0.5), o).status().code(), StatusCode::kInvalidInput);
  o = {};
  o.smoothing_frames = 12;
  EXPECT_FALSE(Extract(Sine(200.0, 0.1, 0.5), o).ok());
  EXPECT_TRUE(ParsePitchTracker("acf").ok());
  EXPECT_EQ(*ParsePitchTracker("default"), PitchTracker::kDefault);
  EXPECT_FALSE(ParsePitchTracker("yin").ok());
}

// An absurd F0 bound printed with %f was a 300-digit number in a one-line message, and 1e-300
// printed as 0.000000.
TEST(ExtractTest, OptionMessagesPrintNumbersShort) {
  FeatureOptions o;
  o.f0_min_hz = -1e308;
  const Status huge = ValidateFeatureOptions(o);
  EXPECT_NE(huge.message().find("F0 range -1e+308 to 500 Hz is not usable"), std::string::npos)
      << huge.message();
  EXPECT_LT(huge.message().size(), 120u) << huge.message();
  o.f0_min_hz = 1e-300;
  const Status tiny = ValidateFeatureOptions(o);
  EXPECT_NE(tiny.message().find("f0_min_hz 1e-300 is below 25 Hz"), std::string::npos)
      << tiny.message();
}

TEST(ExtractTest, SmoothedChannelsAreThirteenFrameMeans) {
  Result<FeatureTrack> t = Extract(Glide(120.0, 240.0, 1.0), {});
  ASSERT_TRUE(t.ok());
  for (int64_t i = 6; i + 6 < t->size(); ++i) {
    double e = 0.0, l = 0.0, d = 0.0;
    for (int64_t j = i - 6; j <= i + 6; ++j) {
      e += t->log_energy[j];
      l += t->loudness[j];
      d += t->d_log_energy[j];
    }
    EXPECT_NEAR(t->log_energy_smooth[i], e / 13.0, 1e-9);
    EXPECT_NEAR(t->loudness_smooth[i], l / 13.0, 1e-9);
    EXPECT_NEAR(t->d_log_energy_smooth[i], d / 13.0, 1e-9);
  }
}

TEST(FeatureCsvTest, WriteThenReadGivesTheSameTrack) {
  Result<FeatureTrack> t = Extract(Glide(120.0, 240.0, 0.5), {});
  ASSERT_TRUE(t.ok());
  headwarp::testing::TempDir dir;
  ASSERT_TRUE(WriteFeatureCsv(dir / "f.csv", *t).ok());
  Result<FeatureTrack> back = ReadFeatureCsv(dir / "f.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->rate_hz, 100.0);
  EXPECT_EQ(back->f0_hz, t->f0_hz);
  EXPECT_EQ(back->log_energy, t->log_energy);
  EXPECT_EQ(back->d_log_energy_smooth, t->d_log_energy_smooth);
  EXPECT_EQ(back->log_f0_interp, t->log_f0_interp);
  EXPECT_EQ(back->voiced, t->voiced);
  Result<std::string> text = ReadFile(dir / "f.csv");
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->substr(0, text->find('\n')),
            "time_s,f0_hz,voicing_prob,log_energy,d_log_energy,loudness,log_energy_smooth,"
            "d_log_energy_smooth,loudness_smooth,log_f0_interp,voiced");
  headwarp::testing::WriteText(dir / "bad.csv", "time_s,f0_hz\n0,100\n");
  EXPECT_FALSE(ReadFeatureCsv(dir / "bad.csv").ok());
}

}  // namespace
}  // namespace headwarp::features

namespace headwarp::features {
namespace {

TEST(ExtractTest, NarrowAndHighF0RangesWork) {
  // A high f0_min shortens the lag range below the frame window: edges must stay in bounds.
  FeatureOptions o;
  o.f0_min_hz = 200.0;
  o.f0_max_hz = 800.0;
  Result<FeatureTrack> t = Extract(testing::HarmonicComplex(300.0, 0.5), o);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(FractionWithin(*t, 300.0, 0.01), 1.0);
  o.tracker = PitchTracker::kAcf;
  t = Extract(testing::HarmonicComplex(300.0, 0.5), o);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(FractionWithin(*t, 300.0, 0.01), 1.0);
}

}  // namespace
}  // namespace headwarp::features
