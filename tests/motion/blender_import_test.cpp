// Blender imports the BVH that `headwarp convert-motion` writes, with the head rotations of the
// curve (label e2e). A manual-verification aid: it runs only where Blender is installed (not in
// CI) and skips with a message otherwise. The check itself is tests/motion/blender_import_check.py.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "synth/motion/motion_io.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::RunCommand;
using ::headwarp::testing::SourceDir;
using ::headwarp::testing::TempDir;

// Two seconds at 100 Hz that turn the head far on all three axes at once (yaw to ±70°, pitch
// to ±40°, roll to ±30°), so a swapped axis, sign or Euler order shows.
RotationCurve LargeTurns() {
  RotationCurve c;
  c.rate_hz = 100;
  for (int i = 0; i < 200; ++i) {
    const double t = i / 100.0;
    const Mat3 r =
        Eigen::AngleAxisd(DegToRad(70) * std::sin(kPi * t), Vec3::UnitY()) *
        Eigen::AngleAxisd(DegToRad(40) * std::sin(2.3 * t + 0.4), Vec3::UnitX()) *
        Eigen::AngleAxisd(DegToRad(30) * std::cos(1.7 * t), Vec3::UnitZ()).toRotationMatrix();
    c.r.push_back(RotVecFromMatrix(r));
  }
  return c;
}

TEST(BlenderImport, HeadBoneFollowsTheExportedCurve) {
  if (RunCommand("command -v blender").exit_code != 0) {
    GTEST_SKIP() << "blender is not on PATH: this check of the BVH export against Blender's "
                    "importer is a manual verification aid (docs/motion.md, \"Blender\"); "
                    "apt-get install blender to run it";
  }
  TempDir dir;
  ASSERT_TRUE(WriteMotion(dir / "head.csv", LargeTurns()).ok());
  auto r = RunCommand(std::string(HEADWARP_CLI_PATH) + " convert-motion " +
                      (dir / "head.csv").string() + " -o " + (dir / "head.bvh").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string script =
      (SourceDir() / "tests" / "motion" / "blender_import_check.py").string();
  r = RunCommand("blender --background --factory-startup --python-exit-code 1 --python " + script +
                 " -- " + (dir / "head.bvh").string() + " " + (dir / "head.csv").string() +
                 " 2>&1");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("worst head rotation error"), std::string::npos) << r.output;
  // The check can fail: the same BVH against a curve with the yaw negated.
  RotationCurve other = LargeTurns();
  for (Vec3& v : other.r) v.y() = -v.y();
  ASSERT_TRUE(WriteMotion(dir / "other.csv", other).ok());
  const auto wrong = RunCommand(
      "blender --background --factory-startup --python-exit-code 1 "
      "--python " +
      script + " -- " + (dir / "head.bvh").string() + " " + (dir / "other.csv").string() + " 2>&1");
  EXPECT_NE(wrong.exit_code, 0) << wrong.output;
  // The summary line, for the log.
  const size_t at = r.output.rfind("blender_import_check: ");
  if (at != std::string::npos)
    std::cout << r.output.substr(at, r.output.find('\n', at) - at) << "\n";
}

}  // namespace
}  // namespace headwarp::motion
