// End-to-end: `headwarp render` writes a still and a frame sequence, and bad input exits
// with code 2, a message, and no output files.
#include <gtest/gtest.h>

#include <filesystem>

#include "render/image_io.h"
#include "tests/common/test_support.h"

namespace headwarp::render {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)
namespace fs = std::filesystem;

std::string Cli() { return (BinDir() / "cli" / "headwarp").string(); }
std::string Scene() { return (SourceDir() / "scenes" / "default.json").string(); }

TEST(RenderCli, WritesAStill) {
  TempDir dir;
  const auto out = dir / "still.png";
  auto r = RunCommand(Cli() + " render --scene " + Scene() +
                      " --pose-deg 0,20,0 --width 64 --height 72 -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto img = ReadImage(out);
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->width, 64);
  EXPECT_EQ(img->height, 72);
  EXPECT_FALSE(fs::exists(dir / "still.png.part"));
}

// Without --scene: the shipped scene (core/resources.h), the same still as naming it.
TEST(RenderCli, DefaultsToTheShippedScene) {
  TempDir dir;
  const auto named = dir / "named.png", implicit = dir / "implicit.png";
  auto r = RunCommand(Cli() + " render --scene " + Scene() +
                      " --pose-deg 0,20,0 --width 64 --height 72 -o " + named.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cli() + " render --pose-deg 0,20,0 --width 64 --height 72 -o " +
                 implicit.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto a = ReadImage(named), b = ReadImage(implicit);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->data, b->data);
}

TEST(RenderCli, WritesOneFramePerVideoFrameOfTheCurve) {
  TempDir dir;
  std::string csv = "time_s,rx,ry,rz\n";
  for (int i = 0; i < 20; ++i)
    csv += std::to_string(i / 100.0) + ",0," + std::to_string(0.02 * i) + ",0\n";
  WriteText(dir / "curve.csv", csv);
  auto r = RunCommand(
      Cli() + " render --scene " + Scene() + " --curve " + (dir / "curve.csv").string() +
      " --fps 25 --width 48 --height 54 --quality draft -o " + (dir / "frames").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // 0.2 s at 25 fps = 5 frames (ceil(duration * fps)).
  for (int j = 0; j < 5; ++j) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06d.png", j);
    EXPECT_TRUE(fs::exists(dir / "frames" / name)) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "frames" / "frame_000005.png"));
}

TEST(RenderCli, BadInputExitsWithTwoAndWritesNothing) {
  TempDir dir;
  WriteText(dir / "nan.csv", "time_s,rx,ry,rz\n0,0,0,0\n0.01,0,abc,0\n");
  WriteText(dir / "gap.csv", "time_s,rx,ry,rz\n0,0,0,0\n0.01,0,0,0\n0.05,0,0,0\n");
  const std::string bad_node_scene = (dir / "bad.json").string();
  WriteText(bad_node_scene, "{\"gltf\": \"" +
                                (SourceDir() / "scenes" / "default_head.glb").string() +
                                "\", \"head\": {\"node\": \"Noggin\"}}");
  struct Case {
    std::string args;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"--scene " + Scene() + " --curve " + (dir / "nan.csv").string(), "abc"},
      {"--scene " + Scene() + " --curve " + (dir / "gap.csv").string(), "uniform grid"},
      {"--scene " + Scene() + " --pose 0,x,0", "not a number"},
      {"--scene " + Scene() + " --pose 0,0", "three"},
      {"--scene " + bad_node_scene + " --pose 0,0,0", "Noggin"},
      {"--scene " + (dir / "missing.json").string() + " --pose 0,0,0", "missing.json"},
  };
  for (const Case& c : cases) {
    const auto out = dir / "out";
    auto r = RunCommand(Cli() + " render " + c.args + " --width 32 --height 36 -o " + out.string());
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out) && !fs::is_empty(out)) << c.args;
  }
}

}  // namespace
}  // namespace headwarp::render
