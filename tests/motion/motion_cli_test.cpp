// End-to-end: `headwarp convert-motion` and `headwarp analyze-motion` (label e2e).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "core/file_util.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/templates.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::BinDir;
using ::headwarp::testing::RunCommand;
using ::headwarp::testing::TempDir;

std::string Cli() {
  if (!BinDir().empty()) return (BinDir() / "cli" / "headwarp").string();
  return HEADWARP_CLI_PATH;  // from tests/motion/CMakeLists.txt
}

RotationCurve Wavy(double rate, int frames) {
  RotationCurve c;
  c.rate_hz = rate;
  for (int i = 0; i < frames; ++i) {
    const double t = i / rate;
    c.r.push_back(Vec3(0.1 * std::sin(2 * kPi * 0.8 * t), 0.2 * std::sin(2 * kPi * 0.5 * t + 1),
                       0.05 * std::sin(2 * kPi * 2.1 * t)));
  }
  return c;
}

TEST(MotionCli, ConvertBvhAt30FpsToCsvAt100Hz) {
  TempDir dir;
  ASSERT_TRUE(WriteMotion(dir / "in.bvh", Wavy(30, 90)).ok());
  const auto r = RunCommand(Cli() + " convert-motion " + (dir / "in.bvh").string() + " -o " +
                            (dir / "out.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto back = ReadMotion(dir / "out.csv", {});
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_DOUBLE_EQ(back->rate_hz, 100);
  EXPECT_EQ(back->size(), NumFrames(3.0, 100));
  // Frame 10 at 100 Hz is frame 3 at 30 Hz.
  EXPECT_LT((back->r[10] - Wavy(30, 90).r[3]).norm(), 1e-9);
  // And back to BVH at the source rate.
  const auto r2 = RunCommand(Cli() + " convert-motion " + (dir / "out.csv").string() + " -o " +
                             (dir / "again.bvh").string() + " --rate-hz 0");
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "again.bvh"));
}

TEST(MotionCli, BadInputExitsTwoWithoutPartialOutput) {
  TempDir dir;
  ::headwarp::testing::WriteText(dir / "bad.csv", "time_s,rx,ry\n0,1,2\n0.01,1,2\n");
  const auto r = RunCommand(Cli() + " convert-motion " + (dir / "bad.csv").string() + " -o " +
                            (dir / "out.bvh").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("missing column 'rz'"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "out.bvh"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out.bvh.part"));
  const auto usage = RunCommand(Cli() + " convert-motion");
  EXPECT_EQ(usage.exit_code, 1) << usage.output;
}

TEST(MotionCli, AnalyzeWritesSegmentsAndSummary) {
  TempDir dir;
  ASSERT_TRUE(WriteMotion(dir / "a.csv", Wavy(100, 2000)).ok());
  const auto r = RunCommand(Cli() + " analyze-motion " + (dir / "a.csv").string() + " -o " +
                            (dir / "out").string() + " --shape quarter_cosine");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto seg = ReadFile(dir / "out" / "segments.csv");
  ASSERT_TRUE(seg.ok());
  // 20 s of a 0.8 Hz pitch sine: 32 half cycles between extrema (+ the partial ends).
  int pitch_rows = 0;
  size_t pos = 0;
  while ((pos = seg->find(",pitch,", pos)) != std::string::npos) ++pitch_rows, ++pos;
  EXPECT_GE(pitch_rows, 32);
  EXPECT_LE(pitch_rows, 34);
  auto json = ReadFile(dir / "out" / "summary.json");
  ASSERT_TRUE(json.ok());
  EXPECT_NE(json->find("\"frequency_definition\": \"1/(4d)\""), std::string::npos) << *json;
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "normalised_segments.csv"));
  const auto bad = RunCommand(Cli() + " analyze-motion " + (dir / "a.csv").string() + " -o " +
                              (dir / "o2").string() + " --shape sawtooth");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
}

}  // namespace
}  // namespace headwarp::motion
