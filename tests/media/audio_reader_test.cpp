// AudioReader (sequential reads and skips), Resampler (chunked ResampleAudio) and
// DecodeAudioViaSourceRate against independent references: the exact samples of WAV files
// written byte by byte, the ffmpeg CLI's own decode of an MP3 (with its encoder priming) and
// of an AAC file, and DecodeAudio / ResampleAudio of the whole file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "media/audio.h"
#include "tests/common/test_support.h"
#include "tests/media/media_test_util.h"

namespace headwarp::media {
namespace {

using headwarp::testing::TempDir;
using testing::Tone;
using testing::WavFormat;
using testing::WriteWav;

// A tone with noise and an odd length, so chunk and block boundaries fall anywhere.
std::vector<double> NoisyTone(int rate, int64_t n, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  const auto tone = Tone(233.0, 0.5, rate, n);
  std::vector<double> x(static_cast<size_t>(n * channels));
  for (int64_t i = 0; i < n; ++i) {
    for (int c = 0; c < channels; ++c)
      x[i * channels + c] = tone[i] * (c + 1) / channels + noise(rng);
  }
  return x;
}

// Reads the whole stream in the given repeating pattern of chunk sizes.
std::vector<float> ReadInChunks(AudioReader& reader, const std::vector<int64_t>& sizes) {
  std::vector<float> out;
  for (size_t k = 0;; ++k) {
    auto got = reader.Read(sizes[k % sizes.size()], out);
    EXPECT_TRUE(got.ok()) << got.status().ToString();
    if (!got.ok() || *got == 0) break;
  }
  return out;
}

// Bitwise equality with the first differing index in the message.
::testing::AssertionResult SameSamples(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure() << "lengths " << a.size() << " and " << b.size();
  }
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) {
      return ::testing::AssertionFailure()
             << "sample " << i << " of " << a.size() << ": " << a[i] << " vs " << b[i];
    }
  }
  return ::testing::AssertionSuccess();
}

// Raw little-endian float32 samples written by the ffmpeg CLI.
std::vector<float> ReadF32(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<float> x(bytes.size() / sizeof(float));
  std::memcpy(x.data(), bytes.data(), x.size() * sizeof(float));
  return x;
}

const std::vector<std::vector<int64_t>> kChunkPatterns = {
    {1}, {7, 1000, 1}, {4096}, {65537, 3}, {1 << 22}};

TEST(AudioReader, WavReadsAreTheFileSamplesAndDecodeAudioInAnyChunking) {
  TempDir dir;
  const int rate = 22050;
  const int64_t n = 50'001;
  // Mono 16-bit: the samples are the file's integers / 32768 exactly.
  const auto x = NoisyTone(rate, n, 1, 3);
  WriteWav(dir / "mono.wav", WavFormat::kS16, rate, 1, x);
  std::vector<float> exact(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    // WriteWav's quantisation: round(x * 32768) clamped to the 16-bit range.
    const double q = std::clamp(std::round(x[i] * 32768.0), -32768.0, 32767.0);
    exact[i] = static_cast<float>(q / 32768.0);
  }
  auto whole = DecodeAudio(dir / "mono.wav", 0.0);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  EXPECT_TRUE(SameSamples(whole->wave.samples, exact));

  for (const double target : {0.0, 16000.0, 48000.0}) {
    auto ref = DecodeAudio(dir / "mono.wav", target);
    ASSERT_TRUE(ref.ok()) << ref.status().ToString();
    for (const auto& pattern : kChunkPatterns) {
      SCOPED_TRACE("target " + std::to_string(target) + ", first chunk " +
                   std::to_string(pattern[0]));
      auto reader = AudioReader::Open(dir / "mono.wav", target);
      ASSERT_TRUE(reader.ok()) << reader.status().ToString();
      EXPECT_EQ(reader->sample_rate_hz(), target > 0 ? target : rate);
      EXPECT_TRUE(SameSamples(ReadInChunks(*reader, pattern), ref->wave.samples));
      EXPECT_TRUE(reader->at_end());
      EXPECT_EQ(reader->position(), ref->wave.size());
      EXPECT_EQ(reader->info().source_samples, n);
      EXPECT_EQ(reader->info().source_rate_hz, rate);
    }
  }
}

TEST(AudioReader, StereoWavIsAveragedAsDecodeAudioDoes) {
  TempDir dir;
  WriteWav(dir / "st.wav", WavFormat::kS24, 44100, 2, NoisyTone(44100, 30'011, 2, 5));
  auto ref = DecodeAudio(dir / "st.wav", 0.0);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  auto reader = AudioReader::Open(dir / "st.wav", 0.0);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE(SameSamples(ReadInChunks(*reader, {333, 4097}), ref->wave.samples));
}

// Lossy fixtures with encoder priming, decoded by the ffmpeg CLI as the independent reference
// (the same libavcodec decoder, its own demuxing, priming and end trimming).
struct LossyCase {
  const char* name;
  const char* ext;
  const char* args;
  int64_t end_tolerance;  // samples the CLI and libavformat's edit-list handling may differ by
};

class LossyReads : public ::testing::TestWithParam<LossyCase> {};

TEST_P(LossyReads, ReadsEqualTheCliDecodeAndSkipsEqualSlices) {
  const LossyCase& c = GetParam();
  TempDir dir;
  const int rate = 44100;
  WriteWav(dir / "src.wav", WavFormat::kF32, rate, 1, NoisyTone(rate, 2 * rate + 123, 1, 9));
  const auto coded = dir / (std::string("x.") + c.ext);
  ASSERT_EQ(testing::FfmpegConvert(dir / "src.wav", c.args, coded), "");
  ASSERT_EQ(testing::FfmpegConvert(coded, "-f f32le -c:a pcm_f32le", dir / "cli.f32"), "");
  const std::vector<float> cli = ReadF32(dir / "cli.f32");
  ASSERT_GT(cli.size(), 80'000u);

  auto whole = DecodeAudio(coded, 0.0);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  const std::vector<float>& ref = whole->wave.samples;
  // The priming is gone in both (the tone starts at sample 0), and every sample both have is
  // the same bits.
  EXPECT_NEAR(static_cast<double>(ref.size()), static_cast<double>(cli.size()),
              static_cast<double>(c.end_tolerance));
  const size_t common = std::min(ref.size(), cli.size());
  EXPECT_TRUE(SameSamples(std::vector<float>(ref.begin(), ref.begin() + common),
                          std::vector<float>(cli.begin(), cli.begin() + common)));

  for (const auto& pattern : kChunkPatterns) {
    auto reader = AudioReader::Open(coded, 0.0);
    ASSERT_TRUE(reader.ok()) << reader.status().ToString();
    EXPECT_TRUE(SameSamples(ReadInChunks(*reader, pattern), ref)) << "first chunk " << pattern[0];
  }

  // Skip + read = the slice, for several consecutive skip/read pairs (render-compare's
  // segments), including a skip of zero and reads across packet boundaries.
  auto reader = AudioReader::Open(coded, 0.0);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  int64_t pos = 0;
  for (const auto& [skip, len] : std::vector<std::pair<int64_t, int64_t>>{
           {0, 1}, {1151, 1153}, {0, 4410}, {30'000, 22'050}, {17, 5}}) {
    auto skipped = reader->Skip(skip);
    ASSERT_TRUE(skipped.ok()) << skipped.status().ToString();
    ASSERT_EQ(*skipped, skip);
    pos += skip;
    ASSERT_EQ(reader->position(), pos);
    auto part = reader->ReadExactly(len);
    ASSERT_TRUE(part.ok()) << part.status().ToString();
    EXPECT_EQ(part->sample_rate_hz, rate);
    EXPECT_TRUE(
        SameSamples(part->samples, std::vector<float>(ref.begin() + pos, ref.begin() + pos + len)))
        << "skip " << skip << " read " << len << " at " << pos;
    pos += len;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Priming, LossyReads,
    ::testing::Values(LossyCase{"mp3", "mp3", "-c:a libmp3lame -b:a 128k", 0},
                      // AAC in M4A: the edit list removes the priming; end padding may
                      // differ by up to one 1024-sample frame between the CLI and DecodeAudio.
                      LossyCase{"aac", "m4a", "-c:a aac -b:a 128k", 1024}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(AudioReader, ReadingPastTheEndIsClear) {
  TempDir dir;
  WriteWav(dir / "short.wav", WavFormat::kS16, 16000, 1, Tone(200, 0.5, 16000, 1000));
  auto reader = AudioReader::Open(dir / "short.wav", 0.0);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  std::vector<float> out;
  auto got = reader->Read(600, out);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(*got, 600);
  EXPECT_FALSE(reader->at_end());
  got = reader->Read(600, out);  // only 400 are left
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(*got, 400);
  EXPECT_TRUE(reader->at_end());
  got = reader->Read(600, out);
  ASSERT_TRUE(got.ok());
  EXPECT_EQ(*got, 0);
  EXPECT_EQ(out.size(), 1000u);
  auto skipped = reader->Skip(10);
  ASSERT_TRUE(skipped.ok());
  EXPECT_EQ(*skipped, 0);

  auto again = AudioReader::Open(dir / "short.wav", 0.0);
  ASSERT_TRUE(again.ok());
  ASSERT_TRUE(again->Skip(900).ok());
  auto past = again->ReadExactly(200);
  ASSERT_FALSE(past.ok());
  EXPECT_EQ(past.status().code(), StatusCode::kInvalidInput);
  const std::string msg = past.status().message();
  EXPECT_NE(msg.find("short.wav"), std::string::npos) << msg;
  EXPECT_NE(msg.find("ends at sample 1000"), std::string::npos) << msg;
  EXPECT_NE(msg.find("samples 900 to 1100"), std::string::npos) << msg;
}

TEST(AudioReader, OpenGivesDecodeAudiosErrors) {
  TempDir dir;
  EXPECT_EQ(AudioReader::Open(dir / "missing.wav", 0.0).status().code(), StatusCode::kNotFound);
  WriteWav(dir / "zero.wav", WavFormat::kS16, 16000, 1, {});
  auto zero = AudioReader::Open(dir / "zero.wav", 0.0);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.status().message().find("zero samples"), std::string::npos);
  WriteWav(dir / "a.wav", WavFormat::kS16, 16000, 1, Tone(100, 0.5, 16000, 100));
  EXPECT_EQ(AudioReader::Open(dir / "a.wav", 16000.25).status().code(), StatusCode::kUnsupported);
}

TEST(AudioReader, NonFiniteSampleStopsTheReaderWithItsTime) {
  TempDir dir;
  auto x = Tone(100, 0.5, 16000, 16000);
  x[8000] = std::nan("");
  WriteWav(dir / "nan.wav", WavFormat::kF32, 16000, 1, x);
  auto reader = AudioReader::Open(dir / "nan.wav", 0.0);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  std::vector<float> out;
  auto first = reader->Read(4000, out);  // before the NaN: fine
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(*first, 4000);
  auto bad = reader->Skip(8000);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("non-finite"), std::string::npos);
  EXPECT_NE(bad.status().message().find("0.5 s"), std::string::npos) << bad.status().ToString();
  auto still = reader->Read(10, out);  // sticky
  ASSERT_FALSE(still.ok());
  EXPECT_EQ(still.status().message(), bad.status().message());
}

TEST(Resampler, AnyChunkingGivesResampleAudiosSamples) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (const auto& [in_rate, out_rate] :
       std::vector<std::pair<int, int>>{{22050, 16000}, {48000, 16000}, {16000, 44100}}) {
    Waveform in{static_cast<double>(in_rate), std::vector<float>(200'003)};
    for (float& v : in.samples) v = static_cast<float>(u(rng));
    auto ref = ResampleAudio(in, out_rate);
    ASSERT_TRUE(ref.ok()) << ref.status().ToString();
    for (const int64_t chunk :
         {int64_t{1} << 16, int64_t{1000}, int64_t{65537}, int64_t{150'000}}) {
      auto r = Resampler::Create(in_rate, out_rate);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      std::vector<float> out;
      for (int64_t pos = 0; pos < in.size(); pos += chunk) {
        const int64_t n = std::min(chunk, in.size() - pos);
        ASSERT_TRUE(r->Push(std::span<const float>(in.samples.data() + pos, n), out).ok());
      }
      ASSERT_TRUE(r->Finish(out).ok());
      EXPECT_TRUE(SameSamples(out, ref->samples))
          << in_rate << " -> " << out_rate << " in chunks of " << chunk;
      EXPECT_EQ(static_cast<int64_t>(out.size()), ResampledLength(in.size(), in_rate, out_rate));
      EXPECT_EQ(r->Finish(out).code(), StatusCode::kInternal);
    }
  }
}

TEST(DecodeAudioViaSourceRate, EqualsResampleAudioOfTheSourceRateDecode) {
  TempDir dir;
  WriteWav(dir / "a.wav", WavFormat::kS16, 22050, 2, NoisyTone(22050, 150'001, 2, 13));
  ASSERT_EQ(testing::FfmpegConvert(dir / "a.wav", "-c:a libmp3lame -b:a 128k", dir / "a.mp3"), "");
  for (const char* name : {"a.wav", "a.mp3"}) {
    for (const double rate : {16000.0, 22050.0}) {
      auto source = DecodeAudio(dir / name, 0.0);
      ASSERT_TRUE(source.ok()) << source.status().ToString();
      auto ref = ResampleAudio(source->wave, rate);
      ASSERT_TRUE(ref.ok());
      auto via = DecodeAudioViaSourceRate(dir / name, rate);
      ASSERT_TRUE(via.ok()) << via.status().ToString();
      EXPECT_EQ(via->wave.sample_rate_hz, rate);
      EXPECT_TRUE(SameSamples(via->wave.samples, ref->samples)) << name << " at " << rate;
      EXPECT_EQ(via->info.source_samples, source->info.source_samples);
    }
  }
}

}  // namespace
}  // namespace headwarp::media
