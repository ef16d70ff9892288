// Golden images of the default head at fixed poses (neutral, yaw +-20 deg, pitch -10 deg
// (a rotation of -10 deg about +X turns the face up), roll +10 deg) at 160x180, default
// quality, compared by tests/render/golden_compare.h (its tolerances and pass rule, which the
// last test here checks at its edges). HEADWARP_UPDATE_GOLDEN=1 rewrites the references.
#include <gtest/gtest.h>

#include <string>

#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/common/test_support.h"
#include "tests/render/golden_compare.h"

namespace headwarp::render {
namespace {

using headwarp::testing::SourceDir;
using testing::CompareToGolden;
using testing::GoldenVerdict;
using testing::kHardBound;

struct GoldenPose {
  const char* name;
  Vec3 rotvec_deg;
};

class GoldenTest : public ::testing::TestWithParam<GoldenPose> {};

TEST_P(GoldenTest, MatchesReference) {
  const GoldenPose& gp = GetParam();
  auto config = LoadSceneConfig(SourceDir() / "scenes" / "default.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  o.threads = 2;
  o.quality = Quality::kDefault;
  auto r = Renderer::Create(*config, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Vec3 pose(DegToRad(gp.rotvec_deg.x()), DegToRad(gp.rotvec_deg.y()),
                  DegToRad(gp.rotvec_deg.z()));
  ImageU8 actual;
  ASSERT_TRUE((*r)->Render(pose, &actual).ok());
  const auto ref_path =
      SourceDir() / "tests" / "render" / "golden" / (std::string(gp.name) + ".png");
  testing::ExpectMatchesGolden(gp.name, actual, ref_path);
}

INSTANTIATE_TEST_SUITE_P(DefaultHead, GoldenTest,
                         ::testing::Values(GoldenPose{"neutral", Vec3(0, 0, 0)},
                                           GoldenPose{"yaw_left_20", Vec3(0, 20, 0)},
                                           GoldenPose{"yaw_right_20", Vec3(0, -20, 0)},
                                           GoldenPose{"pitch_minus_10_chin_up", Vec3(-10, 0, 0)},
                                           GoldenPose{"roll_10", Vec3(0, 0, 10)}),
                         [](const ::testing::TestParamInfo<GoldenPose>& p) {
                           return std::string(p.param.name);
                         });

// The comparator itself, its pass rule at its edges on a 40 x 40 image (1600 pixels, so
// kFailFraction allows 8 failing pixels): 1-LSB noise on every pixel passes; 8 pixels off
// by 20 levels (above the per-pixel threshold, under the hard bound) pass, 9 fail; one
// pixel off by 150 levels (above the hard bound) fails alone.
TEST(GoldenComparator, PassRuleAtItsEdges) {
  const ImageU8 ref(40, 40, 100);
  ImageU8 noise = ref;
  for (auto& v : noise.data) v = 101;
  const GoldenVerdict lsb = CompareToGolden(noise, ref);
  EXPECT_EQ(lsb.failing_pixels, 0u);
  EXPECT_TRUE(lsb.pass);

  auto with_changed = [&](int pixels, int levels) {
    ImageU8 img = ref;
    for (int i = 0; i < pixels; ++i) img.at(i % 40, i / 40)[1] = uint8_t(100 + levels);
    return img;
  };
  const GoldenVerdict eight = CompareToGolden(with_changed(8, 20), ref);
  EXPECT_EQ(eight.failing_pixels, 8u);
  EXPECT_TRUE(eight.pass) << eight.failing_fraction;
  const GoldenVerdict nine = CompareToGolden(with_changed(9, 20), ref);
  EXPECT_EQ(nine.failing_pixels, 9u);
  EXPECT_FALSE(nine.pass) << nine.failing_fraction;

  const GoldenVerdict spike = CompareToGolden(with_changed(1, 150), ref);
  EXPECT_EQ(spike.failing_pixels, 1u);
  EXPECT_GT(spike.max_error, kHardBound);
  EXPECT_FALSE(spike.pass);
}

}  // namespace
}  // namespace headwarp::render
