// The default tracker on real speech: FDA-UE (laryngograph reference, ../shared/data), scored
// as the published anchor is (f0_scoring.h). Guards GPE <= 2 % and VDE <= 7 % with one F0 range
// for both speakers (measured: docs/features.md).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "synth/features/extract.h"
#include "synth/features/f0_scoring.h"
#include "tests/common/test_support.h"

namespace headwarp::features {
namespace {

TEST(FeaturesDataTest, DefaultTrackerMeetsTheAccuracyGuardOnFdaUe) {
  HW_REQUIRE_DATA("f0_reference_fda_ue/rl001.f0ref");
  const std::filesystem::path dir = headwarp::testing::DataPath("f0_reference_fda_ue");
  F0Score total;
  int files = 0;
  for (const char* speaker : {"rl", "sb"}) {
    for (int i = 1; i <= 50; ++i) {
      char name[16];
      std::snprintf(name, sizeof(name), "%s%03d", speaker, i);
      Result<std::vector<double>> ref = ReadF0Reference(dir / (std::string(name) + ".f0ref"));
      ASSERT_TRUE(ref.ok()) << ref.status().ToString();
      Result<FeatureTrack> track = ExtractFromFile(dir / (std::string(name) + ".wav"), {});
      ASSERT_TRUE(track.ok()) << track.status().ToString();
      total.Add(ScoreF0(*ref, track->f0_hz, {}));
      ++files;
    }
  }
  EXPECT_EQ(files, 100);
  EXPECT_GT(total.both_voiced, 7000);
  EXPECT_LE(total.gpe_percent(), 2.0);
  EXPECT_LE(total.vde_percent(), 7.0);
  std::printf("FDA-UE default tracker: GPE %.2f %%, VDE %.2f %%, fine %.1f +- %.1f cents\n",
              total.gpe_percent(), total.vde_percent(), total.fine_mean_cents(),
              total.fine_sd_cents());
}

}  // namespace
}  // namespace headwarp::features
