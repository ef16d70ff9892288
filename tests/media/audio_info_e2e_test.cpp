// `headwarp audio-info` end to end (label e2e): runs BinDir()/cli/headwarp on good and bad
// files and checks its output and exit codes (0 ok, 1 usage, 2 bad input).
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "media/mp4_writer.h"
#include "tests/common/test_support.h"
#include "tests/media/media_test_util.h"

namespace headwarp::media {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)

// BinDir()/cli/headwarp; the path CMake compiled in when HEADWARP_BIN_DIR is not set.
std::string Cli() {
  const auto from_env = BinDir() / "cli" / "headwarp";
  if (!BinDir().empty() && std::filesystem::exists(from_env)) return from_env.string();
  return HEADWARP_CLI_PATH;
}

headwarp::testing::CommandResult AudioInfo(const std::string& args) {
  return RunCommand("'" + Cli() + "' audio-info " + args);
}

TEST(AudioInfoCli, DescribesAWav) {
  TempDir dir;
  testing::WriteWav(dir / "a.wav", testing::WavFormat::kS24, 44100, 2,
                    std::vector<double>(2 * 44100, 0.1));
  auto r = AudioInfo("'" + (dir / "a.wav").string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("pcm_s24le"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("44100 Hz"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("channels:        2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("samples:         44100"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("duration:        1.000000 s"), std::string::npos) << r.output;

  auto j = AudioInfo("--json '" + (dir / "a.wav").string() + "'");
  EXPECT_EQ(j.exit_code, 0) << j.output;
  EXPECT_NE(j.output.find("\"samples\": 44100"), std::string::npos) << j.output;
  EXPECT_NE(j.output.find("\"bits_per_sample\": 24"), std::string::npos) << j.output;
}

TEST(AudioInfoCli, UsageErrorIsExitOne) {
  auto r = AudioInfo("");
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

TEST(AudioInfoCli, EveryBadInputIsExitTwoWithAMessage) {
  TempDir dir;
  headwarp::testing::WriteText(dir / "empty.wav", "");
  headwarp::testing::WriteText(dir / "trunc.wav", std::string("RIFF\x24\x00\x00\x00WAVEfmt ", 16));
  std::mt19937 rng(7);
  std::string noise(10000, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  headwarp::testing::WriteText(dir / "noise.bin", noise);
  testing::WriteWav(dir / "zero.wav", testing::WavFormat::kS16, 16000, 1, {});
  Mp4Options opt;
  opt.width = 32;
  opt.height = 32;
  {
    auto w = Mp4Writer::Create(dir / "video.mp4", opt, nullptr);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->AddFrame(ImageU8(32, 32, 10)).ok());
    ASSERT_TRUE((*w)->Finish().ok());
  }
  const std::pair<std::string, std::string> cases[] = {{"missing.wav", "no such file"},
                                                       {"", "is a directory"},
                                                       {"empty.wav", "empty"},
                                                       {"trunc.wav", "not a media file"},
                                                       {"noise.bin", "not a media file"},
                                                       {"video.mp4", "no audio stream"},
                                                       {"zero.wav", "zero samples"}};
  for (const auto& [name, needle] : cases) {
    auto r = AudioInfo("'" + (dir / name).string() + "'");
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.output;
    EXPECT_NE(r.output.find("headwarp: error:"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos) << name << ": " << r.output;
  }
}

}  // namespace
}  // namespace headwarp::media
