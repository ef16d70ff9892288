// DecodeAudio / ProbeAudio / ResampleAudio on fixtures made here: WAV files written byte by
// byte in every PCM width, and FLAC / MP3 / Opus / AAC / Vorbis made with the ffmpeg CLI.
#include "media/audio.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

#include "core/log.h"
#include "media/mp4_writer.h"
#include "tests/common/test_support.h"
#include "tests/media/media_test_util.h"

namespace headwarp::media {
namespace {

using headwarp::testing::TempDir;
using testing::FitSine;
using testing::Tone;
using testing::WavFormat;
using testing::WriteWav;

constexpr double kPi = std::numbers::pi;

// Stereo 44.1 kHz: left 0.6 sin(440), right 0.2 sin(440) -> mono average 0.4 sin(440).
std::vector<double> StereoTone(int rate, int64_t n) {
  const auto l = Tone(440.0, 0.6, rate, n), r = Tone(440.0, 0.2, rate, n);
  std::vector<double> x(static_cast<size_t>(2 * n));
  for (int64_t i = 0; i < n; ++i) {
    x[2 * i] = l[i];
    x[2 * i + 1] = r[i];
  }
  return x;
}

struct WavCase {
  WavFormat format;
  const char* name;
  const char* codec;
  int bits;
  double max_residual;  // of the 440 Hz fit at 16 kHz, relative to full scale
};

class WavFormats : public ::testing::TestWithParam<WavCase> {};

TEST_P(WavFormats, ToneSurvivesDecodeMixAndResample) {
  const WavCase& c = GetParam();
  TempDir dir;
  const int rate = 44100;
  const int64_t n = rate;  // 1 s
  const auto path = dir / (std::string(c.name) + ".wav");
  WriteWav(path, c.format, rate, 2, StereoTone(rate, n));

  auto r = DecodeAudio(path, 16000.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Waveform& w = r->wave;
  EXPECT_EQ(w.sample_rate_hz, 16000.0);
  EXPECT_EQ(w.size(), 16000);  // round(44100 * 16000 / 44100)
  EXPECT_EQ(r->info.codec, c.codec);
  EXPECT_EQ(r->info.container, "wav");
  EXPECT_EQ(r->info.channels, 2);
  EXPECT_EQ(r->info.bits_per_sample, c.bits);
  EXPECT_EQ(r->info.source_rate_hz, 44100.0);
  EXPECT_EQ(r->info.source_samples, n);
  EXPECT_DOUBLE_EQ(r->info.duration_s, 1.0);

  // Away from the edges (filter transients), the fit must be the mixed tone, in phase:
  // a delay of one output sample would be a phase error of 0.17 rad.
  const auto fit = FitSine(w.samples, 16000.0, 440.0, 800, 15200);
  EXPECT_NEAR(fit.amplitude, 0.4, 0.004);
  EXPECT_NEAR(testing::PhaseDiff(fit.phase_rad, 0.0), 0.0, 0.02);
  EXPECT_LT(fit.residual_rms, c.max_residual);
  EXPECT_NEAR(testing::PeakFrequency(w.samples, 16000.0, 432.0, 448.0, 800, 15200), 440.0, 0.05);
}

INSTANTIATE_TEST_SUITE_P(AllWidths, WavFormats,
                         ::testing::Values(WavCase{WavFormat::kU8, "u8", "pcm_u8", 8, 3e-3},
                                           WavCase{WavFormat::kS16, "s16", "pcm_s16le", 16, 1e-4},
                                           WavCase{WavFormat::kS24, "s24", "pcm_s24le", 24, 1e-4},
                                           WavCase{WavFormat::kS32, "s32", "pcm_s32le", 32, 1e-4},
                                           WavCase{WavFormat::kF32, "f32", "pcm_f32le", 32, 1e-4},
                                           WavCase{WavFormat::kF64, "f64", "pcm_f64le", 64, 1e-4}),
                         [](const auto& p) { return std::string(p.param.name); });

TEST(DecodeAudio, KeepsSourceRateAndExactSamples) {
  TempDir dir;
  // 16-bit mono at 22050 Hz: with target <= 0 every sample is exactly s16 / 32768.
  std::vector<double> x = Tone(1000.0, 0.5, 22050.0, 5000);
  x[17] = 1.0;  // clips to 32767
  x[18] = -1.0;
  WriteWav(dir / "a.wav", WavFormat::kS16, 22050, 1, x);
  auto r = DecodeAudio(dir / "a.wav", 0.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->wave.size(), 5000);
  EXPECT_EQ(r->wave.sample_rate_hz, 22050.0);
  for (size_t i = 0; i < x.size(); ++i) {
    const double q = std::clamp<double>(std::llround(x[i] * 32768.0), -32768, 32767) / 32768.0;
    ASSERT_EQ(r->wave.samples[i], static_cast<float>(q)) << "sample " << i;
  }
}

TEST(DecodeAudio, MixesManyChannelsByAveraging) {
  TempDir dir;
  // Six channels (5.1, WAVE_FORMAT_EXTENSIBLE, 24 bit, 48 kHz), channel c carries 0.1 * (c + 1)
  // sin(300): the plain average is 0.35 sin(300) (FFmpeg's default downmix would differ).
  const int rate = 48000, ch = 6;
  const int64_t n = rate / 2;
  std::vector<double> x(static_cast<size_t>(n * ch));
  for (int c = 0; c < ch; ++c) {
    const auto t = Tone(300.0, 0.1 * (c + 1), rate, n);
    for (int64_t i = 0; i < n; ++i) x[static_cast<size_t>(i * ch + c)] = t[i];
  }
  WriteWav(dir / "surround.wav", WavFormat::kS24, rate, ch, x, /*extensible=*/true);
  auto r = DecodeAudio(dir / "surround.wav", 16000.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->info.channels, 6);
  EXPECT_EQ(r->wave.size(), 8000);
  const auto fit = FitSine(r->wave.samples, 16000.0, 300.0, 400, 7600);
  EXPECT_NEAR(fit.amplitude, 0.35, 0.002);
  EXPECT_LT(fit.residual_rms, 1e-4);
}

TEST(DecodeAudio, ImpulseStaysAtItsTimeAcrossRates) {
  TempDir dir;
  for (const int in_rate : {8000, 11025, 44100, 48000, 96000}) {
    for (const double out_rate : {16000.0, 22050.0, 44100.0}) {
      const int64_t n = in_rate;  // 1 s, click at 0.5 s
      std::vector<double> x(static_cast<size_t>(n), 0.0);
      x[static_cast<size_t>(n / 2)] = 0.9;
      const auto path = dir / ("click" + std::to_string(in_rate) + ".wav");
      WriteWav(path, WavFormat::kF32, in_rate, 1, x);
      auto r = DecodeAudio(path, out_rate);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_EQ(r->wave.size(), static_cast<int64_t>(std::llround(out_rate)));
      const auto& s = r->wave.samples;
      const auto peak = std::max_element(s.begin(), s.end()) - s.begin();
      EXPECT_NEAR(static_cast<double>(peak), static_cast<double>(n / 2) * out_rate / in_rate, 1.0)
          << in_rate << " -> " << out_rate;
    }
  }
}

TEST(DecodeAudio, LengthHasNoDriftForOddRatios) {
  TempDir dir;
  for (const int64_t n : {1, 2, 3, 441, 12345, 100001}) {
    WriteWav(dir / "n.wav", WavFormat::kS16, 44100, 2, std::vector<double>(2 * n, 0.25));
    auto r = DecodeAudio(dir / "n.wav", 16000.0);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->wave.size(), (2 * n * 16000 + 44100) / (2 * 44100)) << n;
    EXPECT_EQ(r->info.source_samples, n);
  }
}

// Lossy and lossless codecs through the ffmpeg CLI, from one 48 kHz stereo source tone.
struct CodecCase {
  const char* name;
  const char* ext;
  const char* args;
  const char* codec;
  const char* container_prefix;
  double amp_tol;
  double max_residual;  // rms of the signal minus the fitted tone
  int64_t length_tol;   // samples at 16 kHz (lossy containers may keep end padding)
};

class CodecFormats : public ::testing::TestWithParam<CodecCase> {};

TEST_P(CodecFormats, DecodesToneWithRightRateLengthAndContent) {
  const CodecCase& c = GetParam();
  TempDir dir;
  const int rate = 48000;
  const int64_t n = 2 * rate;  // 2 s
  WriteWav(dir / "src.wav", WavFormat::kF32, rate, 2, StereoTone(rate, n));
  const auto out = dir / (std::string("x.") + c.ext);
  const std::string err = testing::FfmpegConvert(dir / "src.wav", c.args, out);
  ASSERT_EQ(err, "");

  auto r = DecodeAudio(out, 16000.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->info.codec, c.codec);
  EXPECT_EQ(r->info.container.rfind(c.container_prefix, 0), 0u) << r->info.container;
  EXPECT_EQ(r->wave.sample_rate_hz, 16000.0);
  EXPECT_NEAR(static_cast<double>(r->wave.size()), 32000.0, static_cast<double>(c.length_tol));
  EXPECT_NEAR(r->info.duration_s, 2.0, static_cast<double>(c.length_tol) / 16000.0);
  const auto fit = FitSine(r->wave.samples, 16000.0, 440.0, 1600, 30400);
  EXPECT_NEAR(fit.amplitude, 0.4, c.amp_tol);
  // The encoders' priming is removed: the tone starts at t = 0 (within 0.1 ms).
  EXPECT_NEAR(testing::PhaseDiff(fit.phase_rad, 0.0), 0.0, 2 * kPi * 440.0 * 1e-4);
  EXPECT_LT(fit.residual_rms, c.max_residual);

  auto info = ProbeAudio(out);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->source_samples, r->info.source_samples);
}

INSTANTIATE_TEST_SUITE_P(
    FfmpegMade, CodecFormats,
    ::testing::Values(
        CodecCase{"flac16", "flac", "-c:a flac -sample_fmt s16", "flac", "flac", 0.002, 1e-4, 0},
        CodecCase{"flac24", "flac", "-c:a flac -sample_fmt s32", "flac", "flac", 0.002, 1e-4, 0},
        CodecCase{"mp3", "mp3", "-c:a libmp3lame -b:a 128k", "mp3", "mp3", 0.02, 0.02, 0},
        CodecCase{"opus", "opus", "-c:a libopus -b:a 64k", "opus", "ogg", 0.02, 0.02, 0},
        CodecCase{"aac", "m4a", "-c:a aac -b:a 128k", "aac", "mov", 0.02, 0.02, 1024},
        CodecCase{"vorbis", "ogg", "-c:a libvorbis", "vorbis", "ogg", 0.02, 0.02, 0},
        CodecCase{"mono22k", "flac", "-ac 1 -ar 22050 -c:a flac", "flac", "flac", 0.002, 1e-4, 0}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(ResampleAudio, ExactLengthsAndToneForManyRatios) {
  for (const double in_rate : {8000.0, 16000.0, 20000.0, 22050.0, 44100.0, 48000.0}) {
    for (const double out_rate : {8000.0, 16000.0, 22050.0, 48000.0}) {
      Waveform in;
      in.sample_rate_hz = in_rate;
      const auto t = Tone(250.0, 0.7, in_rate, static_cast<int64_t>(in_rate * 0.75) + 3);
      in.samples.assign(t.begin(), t.end());
      auto r = ResampleAudio(in, out_rate);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      const int64_t expected = std::llround(static_cast<double>(in.size()) * out_rate / in_rate);
      EXPECT_EQ(r->size(), expected) << in_rate << " -> " << out_rate;
      EXPECT_EQ(r->sample_rate_hz, out_rate);
      const int64_t edge = static_cast<int64_t>(out_rate * 0.05);
      const auto fit = FitSine(r->samples, out_rate, 250.0, edge, r->size() - edge);
      EXPECT_NEAR(fit.amplitude, 0.7, 0.002) << in_rate << " -> " << out_rate;
      EXPECT_NEAR(testing::PhaseDiff(fit.phase_rad, 0.0), 0.0, 0.01);
    }
  }
}

TEST(ResampleAudio, RemovesContentAboveTheNewNyquist) {
  Waveform in;
  in.sample_rate_hz = 48000;
  const auto t = Tone(10000.0, 0.5, 48000, 48000);  // above 8 kHz: must vanish at 16 kHz
  in.samples.assign(t.begin(), t.end());
  auto r = ResampleAudio(in, 16000);
  ASSERT_TRUE(r.ok());
  double e = 0;
  for (int64_t i = 1600; i < r->size() - 1600; ++i) e += r->samples[i] * r->samples[i];
  EXPECT_LT(std::sqrt(e / (r->size() - 3200)), 1e-3);  // <= -50 dB of the 0.35 rms input
}

TEST(ResampleAudio, RejectsBadInput) {
  Waveform in;
  in.sample_rate_hz = 16000;
  in.samples = {0.1f, std::nanf(""), 0.2f};
  auto r = ResampleAudio(in, 8000);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find("non-finite"), std::string::npos);
  in.samples = {0.1f, 0.2f};
  EXPECT_FALSE(ResampleAudio(in, 0.0).ok());
  EXPECT_FALSE(ResampleAudio(in, -5.0).ok());
  EXPECT_EQ(ResampleAudio(in, 16000.5).status().code(), StatusCode::kUnsupported);
  auto same = ResampleAudio(in, 16000);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->samples, in.samples);
}

// ---- Bad input: each gives a clear Status naming the file, never a crash. ----

void ExpectBad(const std::filesystem::path& path, StatusCode code, const std::string& needle) {
  auto d = DecodeAudio(path, 16000.0);
  ASSERT_FALSE(d.ok()) << path;
  EXPECT_EQ(d.status().code(), code) << d.status().ToString();
  EXPECT_NE(d.status().message().find(path.string()), std::string::npos) << d.status().ToString();
  EXPECT_NE(d.status().message().find(needle), std::string::npos) << d.status().ToString();
  auto p = ProbeAudio(path);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), code);
}

TEST(DecodeAudioBadInput, MissingFile) {
  TempDir dir;
  ExpectBad(dir / "nope.wav", StatusCode::kNotFound, "no such file");
}

TEST(DecodeAudioBadInput, Directory) {
  TempDir dir;
  ExpectBad(dir.path(), StatusCode::kInvalidInput, "is a directory");
}

TEST(DecodeAudioBadInput, ZeroBytes) {
  TempDir dir;
  headwarp::testing::WriteText(dir / "empty.wav", "");
  ExpectBad(dir / "empty.wav", StatusCode::kInvalidInput, "empty");
}

TEST(DecodeAudioBadInput, TruncatedWavHeader) {
  TempDir dir;
  WriteWav(dir / "full.wav", WavFormat::kS16, 16000, 1, Tone(100, 0.5, 16000, 1000));
  std::ifstream in(dir / "full.wav", std::ios::binary);
  std::string bytes(30, '\0');  // RIFF + WAVE + part of the fmt chunk (44-byte header)
  in.read(bytes.data(), 30);
  headwarp::testing::WriteText(dir / "trunc.wav", bytes);
  ExpectBad(dir / "trunc.wav", StatusCode::kInvalidInput, "");
}

TEST(DecodeAudioBadInput, RandomBytes) {
  TempDir dir;
  for (const unsigned seed : {1u, 2u, 3u}) {
    std::mt19937 rng(seed);
    std::string bytes(20000, '\0');
    for (char& b : bytes) b = static_cast<char>(rng() & 0xff);
    headwarp::testing::WriteText(dir / "noise.bin", bytes);
    ExpectBad(dir / "noise.bin", StatusCode::kInvalidInput, "");
  }
}

TEST(DecodeAudioBadInput, VideoWithoutAudio) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 48;
  auto w = Mp4Writer::Create(dir / "silent.mp4", opt, nullptr);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  ImageU8 frame(64, 48, 128);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE((*w)->AddFrame(frame).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  ExpectBad(dir / "silent.mp4", StatusCode::kInvalidInput, "no audio stream");
}

TEST(DecodeAudioBadInput, ZeroSamples) {
  TempDir dir;
  WriteWav(dir / "zero.wav", WavFormat::kS16, 16000, 1, {});
  ExpectBad(dir / "zero.wav", StatusCode::kInvalidInput, "zero samples");
}

TEST(DecodeAudioBadInput, NanSamplesInFloatWav) {
  TempDir dir;
  auto x = Tone(100, 0.5, 16000, 16000);
  x[8000] = std::nan("");
  WriteWav(dir / "nan.wav", WavFormat::kF32, 16000, 1, x);
  auto d = DecodeAudio(dir / "nan.wav", 16000.0);
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(d.status().message().find("non-finite"), std::string::npos);
  EXPECT_NE(d.status().message().find("0.5"), std::string::npos) << d.status().ToString();
}

TEST(DecodeAudio, WarnsAboutFloatSamplesBeyondFullScale) {
  TempDir dir;
  WriteWav(dir / "loud.wav", WavFormat::kF32, 16000, 1, Tone(100, 1.5, 16000, 1600));
  ScopedLogCapture log;
  auto d = DecodeAudio(dir / "loud.wav", 0.0);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_TRUE(log.Contains(LogLevel::kWarning, "exceed [-1, 1]"));
  EXPECT_NEAR(*std::max_element(d->wave.samples.begin(), d->wave.samples.end()), 1.5, 1e-3);
}

TEST(DecodeAudioBadInput, MoreChannelsThanTheMixerTakes) {
  // 65 channels is over FFmpeg's resampler's 64: exit 2 naming the count, not an internal
  // error from swr_alloc_set_opts2. 64 still decodes to the plain average.
  TempDir dir;
  for (const int ch : {64, 65}) {
    const int64_t n = 800;
    std::vector<double> x(static_cast<size_t>(n * ch));
    const auto t = Tone(300.0, 0.5, 16000, n);
    for (int64_t i = 0; i < n; ++i)
      for (int c = 0; c < ch; ++c) x[static_cast<size_t>(i * ch + c)] = t[i];
    const auto path = dir / ("ch" + std::to_string(ch) + ".wav");
    WriteWav(path, WavFormat::kS16, 16000, ch, x);
    auto d = DecodeAudio(path, 16000.0);
    if (ch == 64) {
      ASSERT_TRUE(d.ok()) << d.status().ToString();
      EXPECT_EQ(d->info.channels, 64);
      EXPECT_EQ(d->wave.size(), n);
    } else {
      ASSERT_FALSE(d.ok());
      EXPECT_EQ(d.status().code(), StatusCode::kInvalidInput) << d.status().ToString();
      EXPECT_NE(d.status().message().find("channel count is 65; the limit is 64"),
                std::string::npos)
          << d.status().ToString();
    }
  }
}

TEST(DecodeAudioBadInput, BadTargetRate) {
  TempDir dir;
  WriteWav(dir / "a.wav", WavFormat::kS16, 16000, 1, Tone(100, 0.5, 16000, 100));
  EXPECT_EQ(DecodeAudio(dir / "a.wav", 16000.25).status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(DecodeAudio(dir / "a.wav", 1e9).status().code(), StatusCode::kInvalidInput);
}

}  // namespace
}  // namespace headwarp::media
