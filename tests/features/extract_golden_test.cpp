// Numeric golden: the features of a fixed 22.05 kHz signal (a glide with noise), byte for
// byte as the CSV that the code before streaming render-compare's audio wrote (Extract of
// the whole source-rate waveform, which resampled inside and DC-blocked a copy). Every path
// render-compare and `headwarp features` can take must give those bytes: Extract of a const
// waveform, Extract consuming it, and DecodeAudioViaSourceRate of a float WAV of it.
// HEADWARP_UPDATE_GOLDEN=1 rewrites the golden (only for an intended change of the features).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "media/audio.h"
#include "synth/features/extract.h"
#include "tests/common/test_support.h"
#include "tests/features/signals.h"
#include "tests/media/media_test_util.h"

namespace headwarp::features {
namespace {

using headwarp::testing::TempDir;

std::string ReadText(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Waveform GoldenSignal() {
  Waveform w = testing::Glide(110.0, 240.0, 3.0, 22050.0);
  testing::AddWhiteNoise(&w, 20.0, 7);
  return w;
}

// "" when `track` writes the golden's bytes, else where the first line differs.
std::string CompareToGolden(const FeatureTrack& track, const TempDir& dir, const std::string& tag) {
  const auto golden = headwarp::testing::SourceDir() / "tests/features/golden/glide_22050.csv";
  const auto actual = dir / (tag + ".csv");
  if (!WriteFeatureCsv(actual, track).ok()) return "cannot write " + actual.string();
  const std::string a = ReadText(actual), g = ReadText(golden);
  if (g.empty()) return "missing golden " + golden.string();
  if (a == g) return "";
  std::istringstream as(a), gs(g);
  std::string la, lg;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(as, la));
    const bool more_g = static_cast<bool>(std::getline(gs, lg));
    if (!more_a && !more_g) break;
    if (la != lg || more_a != more_g) {
      return tag + ": line " + std::to_string(line) + " differs:\n  golden: " + lg +
             "\n  actual: " + la + "\n(actual CSV kept at " + actual.string() +
             " with HEADWARP_KEEP_TEST_FILES=1)";
    }
  }
  return tag + ": differs";
}

TEST(ExtractGolden, EveryPathGivesTheGoldenBytes) {
  TempDir dir;
  const Waveform w = GoldenSignal();
  FeatureOptions fo;
  auto by_ref = Extract(w, fo);
  ASSERT_TRUE(by_ref.ok()) << by_ref.status().ToString();
  if (std::getenv("HEADWARP_UPDATE_GOLDEN") != nullptr) {
    const auto golden = headwarp::testing::SourceDir() / "tests/features/golden/glide_22050.csv";
    ASSERT_TRUE(WriteFeatureCsv(golden, *by_ref).ok());
    GTEST_SKIP() << "rewrote " << golden;
  }
  EXPECT_EQ(CompareToGolden(*by_ref, dir, "const_ref"), "");

  Waveform consumed = w;
  auto by_move = Extract(std::move(consumed), fo);
  ASSERT_TRUE(by_move.ok()) << by_move.status().ToString();
  EXPECT_TRUE(consumed.samples.empty());
  EXPECT_EQ(CompareToGolden(*by_move, dir, "moved"), "");

  // render-compare's path: the story file -> source rate -> 16 kHz, streamed.
  std::vector<double> x(w.samples.begin(), w.samples.end());
  media::testing::WriteWav(dir / "glide.wav", media::testing::WavFormat::kF32, 22050, 1, x);
  auto speech = media::DecodeAudioViaSourceRate(dir / "glide.wav", kFeatureSampleRateHz);
  ASSERT_TRUE(speech.ok()) << speech.status().ToString();
  auto from_file = Extract(std::move(speech->wave), fo);
  ASSERT_TRUE(from_file.ok()) << from_file.status().ToString();
  EXPECT_EQ(CompareToGolden(*from_file, dir, "via_source_rate"), "");

  // A 16 kHz input is analysed as it is (no resampling): consuming it changes nothing.
  Waveform w16 = testing::Glide(110.0, 240.0, 2.0, 16000.0);
  testing::AddWhiteNoise(&w16, 20.0, 8);
  auto a = Extract(w16, fo);
  auto b = Extract(Waveform(w16), fo);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(WriteFeatureCsv(dir / "a16.csv", *a).ok());
  ASSERT_TRUE(WriteFeatureCsv(dir / "b16.csv", *b).ok());
  EXPECT_EQ(ReadText(dir / "a16.csv"), ReadText(dir / "b16.csv"));
}

}  // namespace
}  // namespace headwarp::features
