#include <gtest/gtest.h>

#include <random>

#include "core/csv.h"
#include "synth/motion/motion_io.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::TempDir;

MotionReadOptions Native() {
  MotionReadOptions o;
  o.rate_hz = 0;
  return o;
}

TEST(CsvMotion, RotationVectorsWithTimeColumn) {
  const std::string text =
      "time_s,rx,ry,rz\n0,0.1,0.2,0.3\n0.02,0.11,0.19,0.31\n# comment\n0.04,0.12,0.18,0.32\n";
  auto c = ParseMotion(text, "a.csv", Native());
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_NEAR(c->rate_hz, 50.0, 1e-9);
  ASSERT_EQ(c->size(), 3);
  EXPECT_EQ(c->r[2], Vec3(0.12, 0.18, 0.32));
}

TEST(CsvMotion, EulerDegreesWithDeclaredRateAndOrders) {
  // yaw 30 deg, pitch 10, roll -5; intrinsic YXZ: R = Ry(yaw) Rx(pitch) Rz(roll).
  const std::string text = "pitch_deg,yaw_deg,roll_deg\n10,30,-5\n";
  MotionReadOptions o = Native();
  o.declared_rate_hz = 25;
  o.euler_order = "YXZ";
  auto c = ParseMotion(text, "e.csv", o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_DOUBLE_EQ(c->rate_hz, 25);
  const Mat3 expect = (Eigen::AngleAxisd(DegToRad(30), Vec3::UnitY()) *
                       Eigen::AngleAxisd(DegToRad(10), Vec3::UnitX()) *
                       Eigen::AngleAxisd(DegToRad(-5), Vec3::UnitZ()))
                          .toRotationMatrix();
  EXPECT_TRUE(MatrixFromRotVec(c->r[0]).isApprox(expect, 1e-12));
  // Extrinsic "zxy" (about fixed axes, z first) is the same matrix as intrinsic YXZ.
  o.euler_order = "zxy";
  auto e = ParseMotion(text, "e.csv", o);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_TRUE(MatrixFromRotVec(e->r[0]).isApprox(expect, 1e-12));
  // Declared unit overrides the suffix (with a warning): radians now.
  o.angle_unit = "rad";
  o.euler_order = "YXZ";
  auto r = ParseMotion(text, "e.csv", o);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(MatrixFromRotVec(r->r[0]).isApprox(expect, 1e-3));
  const Mat3 as_rad = (Eigen::AngleAxisd(30, Vec3::UnitY()) * Eigen::AngleAxisd(10, Vec3::UnitX()) *
                       Eigen::AngleAxisd(-5, Vec3::UnitZ()))
                          .toRotationMatrix();
  EXPECT_TRUE(MatrixFromRotVec(r->r[0]).isApprox(as_rad, 1e-12));
}

TEST(CsvMotion, StyleTalkConventionYawSign) {
  // Deep3DFaceRecon / BFM: R = Rz(roll) Ry(yaw) Rx(pitch), x image-right, y up, z towards the
  // camera. For a face looking at the camera, image-right is the SUBJECT's left, i.e. the
  // project's +X: the axes coincide and no conversion is needed. A positive yaw then turns
  // the face normal (+Z) towards +X: the subject looks to their left (the video frames with
  // the largest positive yaw show exactly that; docs/motion.md).
  const std::string text =
      "frame,time_s,pitch_rad,yaw_rad,roll_rad\n0,0,0,0.3,0\n1,0.0333333,0.2,0,0\n";
  MotionReadOptions o = Native();
  o.euler_order = "ZYX";
  auto c = ParseMotion(text, "pose.csv", o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_NEAR(c->r[0].y(), 0.3, 1e-15);
  EXPECT_NEAR(c->r[0].x(), 0.0, 1e-15);
  const Vec3 facing = MatrixFromRotVec(c->r[0]) * Vec3::UnitZ();
  EXPECT_GT(facing.x(), 0.29);  // towards the subject's left
  // Positive pitch: rotation about the subject's left axis, the face turns down (-Y).
  const Vec3 nod = MatrixFromRotVec(c->r[1]) * Vec3::UnitZ();
  EXPECT_NEAR(c->r[1].x(), 0.2, 1e-15);
  EXPECT_LT(nod.y(), -0.19);
}

TEST(CsvMotion, ExportImportRoundTripIsBitExact) {
  TempDir dir;
  RotationCurve c;
  c.rate_hz = 100;
  std::mt19937 rng(9);
  std::normal_distribution<double> n(0, 0.2);
  for (int i = 0; i < 333; ++i) c.r.push_back(Vec3(n(rng), n(rng), n(rng)));
  ASSERT_TRUE(WriteMotion(dir / "c.csv", c).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "c.csv.part"));
  auto back = ReadMotion(dir / "c.csv");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_DOUBLE_EQ(back->rate_hz, 100);
  ASSERT_EQ(back->size(), c.size());
  for (int i = 0; i < c.size(); ++i) ASSERT_EQ(back->r[i], c.r[i]) << i;
}

TEST(CsvMotion, ColumnPrefixSelectsOneSet) {
  const std::string text = "time_s,a_rx,a_ry,a_rz,b_rx,b_ry,b_rz\n0,1,2,3,4,5,6\n0.1,1,2,3,4,5,6\n";
  auto ambiguous = ParseMotion(text, "p.csv", Native());
  ASSERT_FALSE(ambiguous.ok());
  EXPECT_NE(ambiguous.status().message().find("a_, b_"), std::string::npos)
      << ambiguous.status().ToString();
  MotionReadOptions o = Native();
  o.column_prefix = "b_";
  auto b = ParseMotion(text, "p.csv", o);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->r[0], Vec3(4, 5, 6));
}

struct Bad {
  std::string what, text, needle;
  MotionReadOptions options;
};

TEST(CsvMotion, BadInputIsAClearError) {
  MotionReadOptions euler = Native();
  euler.euler_order = "ZYX";
  MotionReadOptions bad_order = Native();
  bad_order.euler_order = "ZYZ";
  const std::vector<Bad> cases = {
      {"missing rz", "time_s,rx,ry\n0,1,2\n0.1,1,2\n", "missing column 'rz'", Native()},
      {"missing time", "rx,ry,rz\n0,1,2\n", "missing column 'time_s'", Native()},
      {"no rows", "time_s,rx,ry,rz\n", "no data rows", Native()},
      {"non-number", "time_s,rx,ry,rz\n0,1,2,3\n0.01,1,x,3\n", "a.csv:3", Native()},
      {"NaN", "time_s,rx,ry,rz\n0,1,2,3\n0.01,nan,2,3\n", "not finite", Native()},
      {"short row", "time_s,rx,ry,rz\n0,1,2,3\n0.01,1,2\n", "a.csv:3", Native()},
      {"time backwards", "time_s,rx,ry,rz\n0,1,2,3\n0.02,1,2,3\n0.01,1,2,3\n", "not after",
       Native()},
      {"non-uniform", "time_s,rx,ry,rz\n0,1,2,3\n0.01,1,2,3\n0.05,1,2,3\n0.06,1,2,3\n", "uniform",
       Native()},
      {"one row, no rate", "time_s,rx,ry,rz\n0,1,2,3\n", "one row", Native()},
      {"euler without order", "time_s,pitch,yaw,roll\n0,1,2,3\n0.1,1,2,3\n", "--euler-order",
       Native()},
      {"proper euler", "time_s,pitch,yaw,roll\n0,1,2,3\n0.1,1,2,3\n", "repeats an axis", bad_order},
      {"bad unit", "time_s,pitch,yaw,roll\n0,1,2,3\n0.1,1,2,3\n", "'grad'",
       [&] {
         MotionReadOptions o = euler;
         o.angle_unit = "grad";
         return o;
       }()},
  };
  for (const Bad& c : cases) {
    auto r = ParseMotion(c.text, "a.csv", c.options);
    ASSERT_FALSE(r.ok()) << c.what;
    EXPECT_NE(r.status().ToString().find(c.needle), std::string::npos)
        << c.what << ": " << r.status().ToString();
    EXPECT_NE(r.status().ToString().find("a.csv"), std::string::npos) << c.what;
  }
}

}  // namespace
}  // namespace headwarp::motion
