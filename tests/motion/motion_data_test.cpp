// Real data (../shared/data, label `data`): BEAT2 SMPL-X npz and StyleTalk pose CSVs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/csv.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/templates.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::DataPath;

TEST(Beat2, NpzAgreesWithDerivedHeadCsv) {
  HW_REQUIRE_DATA("mocap_speech_beat2/2_scott_0_1_1.npz");
  HW_REQUIRE_DATA("mocap_speech_beat2/2_scott_0_1_1_head.csv");
  MotionReadOptions native;
  native.rate_hz = 0;
  auto curve = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1.npz"), native);
  ASSERT_TRUE(curve.ok()) << curve.status().ToString();
  EXPECT_DOUBLE_EQ(curve->rate_hz, 30.0);
  ASSERT_EQ(curve->size(), 1906);
  auto table = ReadCsv(DataPath("mocap_speech_beat2/2_scott_0_1_1_head.csv"));
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  ASSERT_EQ(table->rows.size(), 1906u);
  std::array<int, 3> col{};
  for (int k = 0; k < 3; ++k) {
    auto c = table->RequireColumn(std::string("head_rel_spine3_r") + "xyz"[k]);
    ASSERT_TRUE(c.ok());
    col[k] = *c;
  }
  double worst = 0;
  for (size_t i = 0; i < table->rows.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      auto v = table->Number(i, col[k]);
      ASSERT_TRUE(v.ok());
      worst = std::max(worst, std::abs(*v - curve->r[i][k]));
    }
  }
  EXPECT_LT(worst, 1e-5) << "largest difference (rad) against head_rel_spine3 (R_neck R_head)";

  // The same file through the CSV importer (one of its four rotation-vector column sets).
  MotionReadOptions csv = native;
  csv.column_prefix = "head_rel_spine3_";
  auto from_csv = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1_head.csv"), csv);
  ASSERT_TRUE(from_csv.ok()) << from_csv.status().ToString();
  EXPECT_NEAR(from_csv->rate_hz, 30.0, 1e-3);
  ASSERT_EQ(from_csv->size(), curve->size());
  for (int64_t i = 0; i < curve->size(); ++i) {
    ASSERT_LT((from_csv->r[i] - curve->r[i]).norm(), 2e-5) << i;
  }
  auto ambiguous = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1_head.csv"), native);
  ASSERT_FALSE(ambiguous.ok());
  EXPECT_NE(ambiguous.status().message().find("--column-prefix"), std::string::npos);

  // Default read: 100 Hz by slerp over the whole duration (1906 / 30 s).
  auto at100 = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1.npz"));
  ASSERT_TRUE(at100.ok());
  EXPECT_DOUBLE_EQ(at100->rate_hz, 100.0);
  EXPECT_EQ(at100->size(), NumFrames(1906.0 / 30.0, 100.0));
  // Frame 10 at 100 Hz is frame 3 at 30 Hz exactly.
  EXPECT_LT((at100->r[10] - curve->r[3]).norm(), 1e-12);
  // Global head (pelvis chain) differs from the relative one.
  MotionReadOptions world = native;
  world.ref_joint = "world";
  auto global = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1.npz"), world);
  ASSERT_TRUE(global.ok());
  auto g0 = table->Number(0, *table->RequireColumn("head_global_rx"));
  EXPECT_NEAR(global->r[0].x(), *g0, 1e-5);
}

struct Clip {
  const char* name;
  int frames;
};
constexpr Clip kClips[] = {{"KristiNoem", 540},     {"Obama_clip1", 600},
                           {"Obama_clip2", 900},    {"Obama_clip3", 600},
                           {"andrew_clip_1", 750},  {"andrew_clip_2", 810},
                           {"feifeili_clip1", 300}, {"feifeili_clip2_short", 450},
                           {"feifeili_clip3", 210}, {"reagan_clip1", 780}};

TEST(StyleTalk, PoseCsvsImportWithTheirEulerConvention) {
  HW_REQUIRE_DATA("talking_head_pose_styletalk/pose_csv/Obama_clip2.csv");
  MotionReadOptions o;
  o.rate_hz = 0;
  o.euler_order = "ZYX";  // R = Rz(roll) Ry(yaw) Rx(pitch), PROVENANCE.md
  for (const Clip& clip : kClips) {
    const std::string rel =
        std::string("talking_head_pose_styletalk/pose_csv/") + clip.name + ".csv";
    auto curve = ReadMotion(DataPath(rel), o);
    ASSERT_TRUE(curve.ok()) << curve.status().ToString();
    EXPECT_NEAR(curve->rate_hz, 30.0, 1e-3) << clip.name;
    ASSERT_EQ(curve->size(), clip.frames) << clip.name;
    auto table = ReadCsv(DataPath(rel));
    ASSERT_TRUE(table.ok());
    const int pc = *table->RequireColumn("pitch_rad");
    const int yc = *table->RequireColumn("yaw_rad");
    const int rc = *table->RequireColumn("roll_rad");
    for (size_t i = 0; i < table->rows.size(); i += 7) {
      const double p = *table->Number(i, pc), y = *table->Number(i, yc), r = *table->Number(i, rc);
      // BFM axes (x image right = the subject's left for a face looking at the camera, y up,
      // z towards the camera) are the project's, so the matrix carries over unchanged.
      const Mat3 expect =
          (Eigen::AngleAxisd(r, Vec3::UnitZ()) * Eigen::AngleAxisd(y, Vec3::UnitY()) *
           Eigen::AngleAxisd(p, Vec3::UnitX()))
              .toRotationMatrix();
      ASSERT_TRUE(MatrixFromRotVec(curve->r[i]).isApprox(expect, 1e-12)) << clip.name << " " << i;
    }
    // Talking heads: well below 45 degrees from the camera.
    for (const Vec3& v : curve->r) ASSERT_LT(v.norm(), DegToRad(45)) << clip.name;
  }
}

TEST(StyleTalk, EulerOrderMustBeDeclared) {
  HW_REQUIRE_DATA("talking_head_pose_styletalk/pose_csv/KristiNoem.csv");
  auto r = ReadMotion(DataPath("talking_head_pose_styletalk/pose_csv/KristiNoem.csv"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--euler-order"), std::string::npos) << r.status().ToString();
}

TEST(RealData, SegmentationGivesPlausibleTemplates) {
  HW_REQUIRE_DATA("mocap_speech_beat2/2_scott_0_1_1.npz");
  auto curve = ReadMotion(DataPath("mocap_speech_beat2/2_scott_0_1_1.npz"));
  ASSERT_TRUE(curve.ok());
  const auto templates = SegmentCurve(*curve);
  for (int axis = 0; axis < 3; ++axis) {
    // One minute of speech: tens to a few hundred movements per angle, each >= 60 ms.
    EXPECT_GT(templates[axis].size(), 30u) << axis;
    EXPECT_LT(templates[axis].size(), 600u) << axis;
    const auto x = Component(*curve, axis);
    std::array<ShapeFit, 3> fits;
    for (size_t k = 0; k < 3; ++k) {
      fits[k] = FitShape(x, curve->rate_hz, templates[axis], kAllTemplateShapes[k]);
      std::printf("axis %d %-14s normalised %.4f  reconstruction %.3f deg  (%lld segments)\n", axis,
                  std::string(TemplateShapeName(fits[k].shape)).c_str(), fits[k].normalised_rms,
                  fits[k].reconstruction_rms_deg, static_cast<long long>(fits[k].segments));
      EXPECT_LT(fits[k].reconstruction_rms_deg, 3.0)
          << axis << " " << TemplateShapeName(fits[k].shape);
    }
    // The evidence behind DefaultTemplateShape(): real segments start AND end with low
    // velocity, which Eq. 18's quarter cosine cannot follow (docs/motion.md).
    const size_t def = static_cast<size_t>(DefaultTemplateShape());
    EXPECT_LT(fits[def].reconstruction_rms_deg, fits[0].reconstruction_rms_deg) << axis;
  }
}

}  // namespace
}  // namespace headwarp::motion
