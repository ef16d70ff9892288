// `headwarp features` end to end: a WAV written here -> CSV with the documented header,
// one row per 10 ms frame; bad input -> exit 2 and no output file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <numbers>
#include <string>

#include "synth/features/extract.h"
#include "tests/common/test_support.h"

namespace headwarp::features {
namespace {

void WriteWav16(const std::filesystem::path& path, double rate_hz, double seconds, double f0) {
  const uint32_t n = static_cast<uint32_t>(rate_hz * seconds);
  std::ofstream out(path, std::ios::binary);
  auto u32 = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { out.write(reinterpret_cast<const char*>(&v), 2); };
  out.write("RIFF", 4);
  u32(36 + 2 * n);
  out.write("WAVEfmt ", 8);
  u32(16);
  u16(1);
  u16(1);
  u32(static_cast<uint32_t>(rate_hz));
  u32(static_cast<uint32_t>(rate_hz) * 2);
  u16(2);
  u16(16);
  out.write("data", 4);
  u32(2 * n);
  for (uint32_t i = 0; i < n; ++i) {
    double v = 0.0;
    for (int k = 1; k <= 6; ++k) v += std::sin(2.0 * std::numbers::pi * k * f0 * i / rate_hz) / k;
    u16(static_cast<uint16_t>(static_cast<int16_t>(std::lround(4000.0 * v))));
  }
}

// BinDir()/cli/headwarp, else the path CMake compiled in.
std::string Cli() {
  const auto from_env = headwarp::testing::BinDir() / "cli" / "headwarp";
  if (!headwarp::testing::BinDir().empty() && std::filesystem::exists(from_env)) {
    return from_env.string();
  }
  return HEADWARP_CLI_PATH;
}

TEST(FeaturesCliTest, WritesTheFeatureCsv) {
  headwarp::testing::TempDir dir;
  WriteWav16(dir / "tone.wav", 22050.0, 1.0, 140.0);
  for (const char* tracker : {"default", "acf"}) {
    const auto r =
        headwarp::testing::RunCommand(Cli() + " features " + (dir / "tone.wav").string() + " -o " +
                                      (dir / "f.csv").string() + " --tracker " + tracker + " 2>&1");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    Result<FeatureTrack> track = ReadFeatureCsv(dir / "f.csv");
    ASSERT_TRUE(track.ok()) << track.status().ToString();
    EXPECT_EQ(track->size(), 100);
    if (std::string(tracker) == "default") {
      EXPECT_NEAR(track->f0_hz[50], 140.0, 1.4);
    }
  }
}

TEST(FeaturesCliTest, BadInputExitsTwoWithoutOutput) {
  headwarp::testing::TempDir dir;
  headwarp::testing::WriteText(dir / "junk.wav", "this is not audio");
  auto r = headwarp::testing::RunCommand(Cli() + " features " + (dir / "junk.wav").string() +
                                         " -o " + (dir / "f.csv").string() + " 2>&1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "f.csv"));
  WriteWav16(dir / "tone.wav", 16000.0, 0.5, 140.0);
  r = headwarp::testing::RunCommand(Cli() + " features " + (dir / "tone.wav").string() + " -o " +
                                    (dir / "f.csv").string() + " --tracker yin 2>&1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = headwarp::testing::RunCommand(Cli() + " features " + (dir / "tone.wav").string() + " -o " +
                                    (dir / "f.csv").string() +
                                    " --f0-min-hz 300 --f0-max-hz 100 2>&1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "f.csv"));
}

}  // namespace
}  // namespace headwarp::features
