// The rigged avatar rendered (label data: needs ../shared/data/avatar_quaternius_male):
// golden images at five poses (looked at by eye when made), the neck bending without a gap at
// pitch 20, yaw 30 and roll 20 degrees, and incremental frames equal to full traces bit for
// bit while the skinned neck deforms.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/render/golden_compare.h"

namespace headwarp::render {
namespace {

using headwarp::testing::SourceDir;

const std::string kAvatar = "avatar_quaternius_male/Superhero_Male_FullBody.glb";

Vec3 Deg(double x, double y, double z) { return Vec3(DegToRad(x), DegToRad(y), DegToRad(z)); }

Result<std::unique_ptr<Renderer>> AvatarRenderer(int width, int height, bool incremental = true) {
  HW_ASSIGN_OR_RETURN(SceneConfig config, LoadSceneConfig(SourceDir() / "scenes" / "avatar.json"));
  RenderOptions o;
  o.width_px = width;
  o.height_px = height;
  o.threads = 2;
  o.incremental = incremental;
  return Renderer::Create(config, o);
}

struct AvatarPose {
  const char* name;
  Vec3 rotvec_deg;
};

class AvatarGolden : public ::testing::TestWithParam<AvatarPose> {};

TEST_P(AvatarGolden, MatchesReference) {
  HW_REQUIRE_DATA(kAvatar);
  const AvatarPose& p = GetParam();
  auto r = AvatarRenderer(320, 360);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ImageU8 actual;
  ASSERT_TRUE(
      (*r)->Render(Deg(p.rotvec_deg.x(), p.rotvec_deg.y(), p.rotvec_deg.z()), &actual).ok());
  testing::ExpectMatchesGolden(
      std::string("avatar_") + p.name, actual,
      SourceDir() / "tests" / "render" / "golden" / ("avatar_" + std::string(p.name) + ".png"));
}

INSTANTIATE_TEST_SUITE_P(Avatar, AvatarGolden,
                         ::testing::Values(AvatarPose{"neutral", Vec3(0, 0, 0)},
                                           AvatarPose{"yaw_left_30", Vec3(0, 30, 0)},
                                           AvatarPose{"pitch_down_20", Vec3(20, 0, 0)},
                                           AvatarPose{"roll_20", Vec3(0, 0, 20)},
                                           AvatarPose{"yaw30_pitch20_roll20", Vec3(20, 30, 20)}),
                         [](const ::testing::TestParamInfo<AvatarPose>& p) {
                           return std::string(p.param.name);
                         });

// At a strong pose the moving (skinned) surface and the static body meet: where a moving
// pixel lies above a static one on the neck their depths agree, and no background pixel
// touches both.
TEST(AvatarRender, NeckBendsWithoutAGap) {
  HW_REQUIRE_DATA(kAvatar);
  auto r = AvatarRenderer(320, 360);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  RenderLayers l;
  ASSERT_TRUE((*r)->RenderWithLayers(Deg(20, 30, 20), &l).ok());
  const int w = (*r)->width_px(), h = (*r)->height_px();
  int seams = 0, far_seams = 0, holes = 0;
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t p = size_t(y) * w + x, below = p + w;
      const bool hit_p = std::isfinite(l.depth[p]), hit_b = std::isfinite(l.depth[below]);
      if (hit_p && hit_b && l.is_head[p] && !l.is_head[below]) {
        ++seams;
        // One pixel at 320x360 spans about 2 mm here; a surface seen at a grazing angle
        // changes depth faster, so the bound is 2 cm (a gap would show the background or a
        // surface far behind).
        if (std::abs(l.depth[p] - l.depth[below]) > 0.02f) ++far_seams;
      }
    }
  }
  // A gap at the seam: a background pixel with a moving and a static pixel among its eight
  // neighbours (background between the ear and the neck, both moving, is not a gap), in the
  // middle half of the image where the neck is (the moving part's edge also reaches the
  // shoulders, next to the background between arm and chest).
  for (int y = 1; y + 1 < h; ++y) {
    for (int x = w / 4; x < 3 * w / 4; ++x) {
      if (std::isfinite(l.depth[size_t(y) * w + x])) continue;
      bool moving = false, fixed = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const size_t q = size_t(y + dy) * w + x + dx;
          if (!std::isfinite(l.depth[q])) continue;
          (l.is_head[q] ? moving : fixed) = true;
        }
      if (moving && fixed) {
        ++holes;
        ADD_FAILURE() << "background at (" << x << ", " << y << ") between head and body";
      }
    }
  }
  EXPECT_GT(seams, 40) << "the moving part should meet the body along the neck";
  EXPECT_LE(far_seams, seams / 20) << far_seams << " of " << seams << " seam pixels jump in depth";
  EXPECT_EQ(holes, 0);
}

// Incremental frames (only the blocks the moving part can reach are traced) equal full traces
// bit for bit, on a sequence of poses, while the skinned vertices are rewritten per frame.
TEST(AvatarRender, IncrementalFramesEqualFullTraces) {
  HW_REQUIRE_DATA(kAvatar);
  auto inc = AvatarRenderer(160, 180, true);
  auto full = AvatarRenderer(160, 180, false);
  ASSERT_TRUE(inc.ok()) << inc.status().ToString();
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  int64_t traced = 0, total = 0;
  for (const Vec3& deg :
       {Vec3(0, 0, 0), Vec3(20, 30, 20), Vec3(-10, -25, 5), Vec3(5, 40, -15), Vec3(0, 0, 0)}) {
    ImageU8 a, b;
    ASSERT_TRUE((*inc)->Render(Deg(deg.x(), deg.y(), deg.z()), &a).ok());
    ASSERT_TRUE((*full)->Render(Deg(deg.x(), deg.y(), deg.z()), &b).ok());
    EXPECT_EQ(a.data, b.data) << "pose " << deg.transpose() << " deg";
    traced += (*inc)->last_stats().traced_blocks;
    total += (*inc)->last_stats().total_blocks;
  }
  EXPECT_LT(traced, total) << "incremental frames should trace only part of the image";
}

}  // namespace
}  // namespace headwarp::render
