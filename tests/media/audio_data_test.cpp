// DecodeAudio on the real recordings in ../shared/data (label `data`): the 32-bit float BEAT2
// WAV, the 22.05 kHz LJSpeech WAVs and the 20 kHz FDA WAVs. The expected samples come from
// the files' own bytes, parsed here independently of FFmpeg.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "media/audio.h"
#include "tests/common/test_support.h"
#include "tests/media/media_test_util.h"

namespace headwarp::media {
namespace {

using headwarp::testing::DataPath;

// The samples of a canonical mono PCM WAV (format tag 1, 16 bit, or 3, 32-bit float), read
// from its bytes: the reference FFmpeg must reproduce exactly.
std::vector<float> RawWavSamples(const std::filesystem::path& path, int* rate_hz) {
  std::ifstream in(path, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto u32 = [&](size_t o) {
    uint32_t v;
    std::memcpy(&v, b.data() + o, 4);
    return v;
  };
  auto u16 = [&](size_t o) {
    uint16_t v;
    std::memcpy(&v, b.data() + o, 2);
    return v;
  };
  std::vector<float> out;
  int tag = 0, bits = 0;
  for (size_t o = 12; o + 8 <= b.size();) {
    const std::string id = b.substr(o, 4);
    const size_t size = u32(o + 4);
    if (id == "fmt ") {
      tag = u16(o + 8);
      *rate_hz = static_cast<int>(u32(o + 12));
      bits = u16(o + 22);
    } else if (id == "data") {
      const size_t end = std::min(b.size(), o + 8 + size);
      for (size_t p = o + 8; p + bits / 8 <= end; p += bits / 8) {
        if (tag == 3 && bits == 32) {
          float f;
          std::memcpy(&f, b.data() + p, 4);
          out.push_back(f);
        } else if (tag == 1 && bits == 16) {
          int16_t s;
          std::memcpy(&s, b.data() + p, 2);
          out.push_back(static_cast<float>(s) / 32768.0f);
        } else {
          ADD_FAILURE() << path << ": unexpected WAV format " << tag << "/" << bits;
          return {};
        }
      }
      break;
    }
    o += 8 + size + (size & 1);
  }
  return out;
}

// Decoding at the native rate gives exactly the file's samples; decoding at 16 kHz gives the
// exact resampled length, and resampling that back correlates with the original (speech
// has little energy above the 8 kHz band edge).
void CheckRealFile(const std::string& relative, int expected_rate, double min_correlation) {
  const auto path = DataPath(relative);
  int rate = 0;
  const std::vector<float> raw = RawWavSamples(path, &rate);
  ASSERT_EQ(rate, expected_rate);
  ASSERT_FALSE(raw.empty());

  auto native = DecodeAudio(path, 0.0);
  ASSERT_TRUE(native.ok()) << native.status().ToString();
  EXPECT_EQ(native->wave.sample_rate_hz, expected_rate);
  ASSERT_EQ(native->wave.samples.size(), raw.size());
  EXPECT_EQ(native->wave.samples, raw) << relative;
  EXPECT_EQ(native->info.source_samples, static_cast<int64_t>(raw.size()));
  EXPECT_NEAR(native->info.duration_s, static_cast<double>(raw.size()) / expected_rate, 1e-12);

  auto at16k = DecodeAudio(path, 16000.0);
  ASSERT_TRUE(at16k.ok()) << at16k.status().ToString();
  const auto n = static_cast<int64_t>(raw.size());
  EXPECT_EQ(at16k->wave.size(), (2 * n * 16000 + expected_rate) / (2 * expected_rate));
  auto back = ResampleAudio(at16k->wave, expected_rate);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->size(), n);
  EXPECT_GT(testing::Correlation(raw, back->samples, 0), min_correlation) << relative;
}

TEST(RealAudio, Beat2FloatWav) {
  HW_REQUIRE_DATA("mocap_speech_beat2/2_scott_0_1_1.wav");
  auto info = ProbeAudio(DataPath("mocap_speech_beat2/2_scott_0_1_1.wav"));
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->codec, "pcm_f32le");
  EXPECT_EQ(info->sample_format, "flt");
  EXPECT_EQ(info->bits_per_sample, 32);
  EXPECT_EQ(info->channels, 1);
  EXPECT_EQ(info->source_rate_hz, 16000.0);
  EXPECT_EQ(info->source_samples, 1025558);  // PROVENANCE.md: 64.097 s
  EXPECT_NEAR(info->duration_s, 64.097375, 1e-9);
  CheckRealFile("mocap_speech_beat2/2_scott_0_1_1.wav", 16000, 0.999999);
}

TEST(RealAudio, LjSpeech22kWavs) {
  HW_REQUIRE_DATA("speech_narrative_ljspeech/wavs/LJ001-0001.wav");
  for (const char* name : {"LJ001-0001", "LJ001-0002", "LJ001-0003"}) {
    CheckRealFile(std::string("speech_narrative_ljspeech/wavs/") + name + ".wav", 22050, 0.97);
  }
}

TEST(RealAudio, Fda20kWavs) {
  HW_REQUIRE_DATA("f0_reference_fda_ue/rl001.wav");
  for (const char* name : {"rl001", "rl002", "sb001"}) {
    const std::string rel = std::string("f0_reference_fda_ue/") + name + ".wav";
    if (!headwarp::testing::HaveData(rel)) continue;
    CheckRealFile(rel, 20000, 0.97);
  }
}

}  // namespace
}  // namespace headwarp::media
