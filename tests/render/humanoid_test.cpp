// A rigged human the renderer was never written for: tests/render/make_humanoid.py builds it
// at test time (Mixamo-style joint names, an Armature scaled 0.01 above the joints, another
// hierarchy, its own weights) and tests/render/mixamo_humanoid.json is the only thing written
// for it. It loads, poses like the independent numpy skinning, turns its head through the neck
// without a gap, and its incremental frames equal full traces bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "render/renderer.h"
#include "render/scene_config.h"
#include "render/skin.h"
#include "tests/render/skin_test_util.h"

namespace headwarp::render {
namespace {

using headwarp::testing::RunCommand;
using headwarp::testing::SourceDir;
using headwarp::testing::TempDir;
using namespace headwarp::render::testing;

Vec3 Deg(double x, double y, double z) { return Vec3(DegToRad(x), DegToRad(y), DegToRad(z)); }

// The humanoid and its scene file in `dir`.
void MakeHumanoid(const std::filesystem::path& dir) {
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const auto r =
      RunCommand(python + " '" + (SourceDir() / "tests/render/make_humanoid.py").string() + "' '" +
                 (dir / "mixamo_humanoid.glb").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::filesystem::copy_file(SourceDir() / "tests/render/mixamo_humanoid.json",
                             dir / "mixamo_humanoid.json");
}

Result<std::unique_ptr<Renderer>> HumanoidRenderer(const std::filesystem::path& dir,
                                                   bool incremental) {
  HW_ASSIGN_OR_RETURN(SceneConfig config, LoadSceneConfig(dir / "mixamo_humanoid.json"));
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  o.threads = 2;
  o.incremental = incremental;
  return Renderer::Create(config, o);
}

TEST(Humanoid, PosesLikeTheIndependentNumpyReference) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(MakeHumanoid(dir.path()));
  auto scene = LoadGltf(dir / "mixamo_humanoid.glb");
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto config = LoadSceneConfig(dir / "mixamo_humanoid.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  auto rig = ResolveRig(*scene, *config->rig, dir / "mixamo_humanoid.json");
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  const Vec3 r(DegToRad(20), DegToRad(-30), DegToRad(15));
  const ScenePose pose = PoseScene(*scene, rig->Rotations(r));
  const nlohmann::json ref = SkinReference(
      dir / "mixamo_humanoid.glb",
      R"({"pose_deg": {"mixamorig:LeftArm": [0, 0, -75], "mixamorig:RightArm": [0, 0, 75]},
          "head_joints": {"mixamorig:Neck": 0.4, "mixamorig:Head": 0.6},
          "head_rotvec_rad": [)" +
          std::to_string(r[0]) + ", " + std::to_string(r[1]) + ", " + std::to_string(r[2]) + "]}",
      dir.path());
  double max_pos = 1, max_nrm = 1;
  CompareWithReference(*scene, pose, ref, &max_pos, &max_nrm);
  EXPECT_LT(max_pos, 1e-5);  // metres (the pose's numbers have 6 decimals)
  EXPECT_LT(max_nrm, 1e-5);
  // At rest the Armature's scale brings the centimetre vertices to metres: the top of the
  // head at 1.79 m.
  const ScenePose rest = PoseScene(*scene, {});
  double top = 0;
  for (size_t v = 0; v < scene->primitives[0].num_vertices(); ++v) {
    double x[3], n[3];
    PoseVertex(scene->primitives[0], rest, v, x, n);
    top = std::max(top, x[1]);
  }
  EXPECT_NEAR(top, 1.79, 1e-4);
}

// The head turns (its pixels change, the torso's below the shoulders do not) and the neck
// meets the body without background between them.
TEST(Humanoid, HeadTurnsThroughTheNeckWithoutAGap) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(MakeHumanoid(dir.path()));
  auto r = HumanoidRenderer(dir.path(), true);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  RenderLayers rest, turned;
  ASSERT_TRUE((*r)->RenderWithLayers(Vec3::Zero(), &rest).ok());
  ASSERT_TRUE((*r)->RenderWithLayers(Deg(20, 30, 20), &turned).ok());
  const int w = (*r)->width_px(), h = (*r)->height_px();
  int head_changed = 0, moving = 0, holes = 0;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < w; ++x) {
      const size_t p = size_t(y) * w + x;
      moving += turned.is_head[p];
      if (rest.is_head[p] && std::abs(rest.depth[p] - turned.depth[p]) > 1e-3f) ++head_changed;
      if (std::isfinite(turned.depth[p])) continue;
      bool mv = false, fixed = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const size_t q = size_t(y + dy) * w + x + dx;
          if (std::isfinite(turned.depth[q])) (turned.is_head[q] ? mv : fixed) = true;
        }
      // The middle third, where the neck is: the static arms hang beside the shoulders, which
      // the neck's weights move, with background between them that is no gap.
      if (mv && fixed && x > w / 3 && x < 2 * w / 3) {
        ++holes;
        ADD_FAILURE() << "background at (" << x << ", " << y << ") between head and body";
      }
    }
  EXPECT_GT(moving, w * h / 20) << "the head and neck should be a good part of the frame";
  EXPECT_GT(head_changed, moving / 10) << "the head should move at 20/30/20 degrees";
  EXPECT_EQ(holes, 0) << "background between the turned neck and the body";
  // The bottom rows (chest) are static: the same depth at both poses.
  for (int x = 0; x < w; ++x) {
    const size_t p = size_t(h - 1) * w + x;
    EXPECT_EQ(rest.is_head[p], 0);
    EXPECT_EQ(rest.depth[p], turned.depth[p]);
  }
}

TEST(Humanoid, IncrementalFramesEqualFullTraces) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(MakeHumanoid(dir.path()));
  auto inc = HumanoidRenderer(dir.path(), true);
  auto full = HumanoidRenderer(dir.path(), false);
  ASSERT_TRUE(inc.ok()) << inc.status().ToString();
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  for (const Vec3& deg : {Vec3(0, 0, 0), Vec3(20, 30, 20), Vec3(-10, -25, 5), Vec3(0, 0, 0)}) {
    ImageU8 a, b;
    ASSERT_TRUE((*inc)->Render(Deg(deg.x(), deg.y(), deg.z()), &a).ok());
    ASSERT_TRUE((*full)->Render(Deg(deg.x(), deg.y(), deg.z()), &b).ok());
    EXPECT_EQ(a.data, b.data) << "pose " << deg.transpose() << " deg";
  }
}

}  // namespace
}  // namespace headwarp::render
