// Skinning on real files (label data): the Quaternius avatar against the independent numpy
// reference at several poses, Khronos' simple_skin against values worked out by hand, and the
// avatar's split into moving and static pieces meeting without a gap at the neck.
#include <gtest/gtest.h>

#include <map>

#include "render/gltf_scene.h"
#include "render/scene_config.h"
#include "render/skin.h"
#include "render/skinned_scene.h"
#include "tests/render/skin_test_util.h"

namespace headwarp::render {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)
using namespace headwarp::render::testing;

const std::string kAvatar = "avatar_quaternius_male/Superhero_Male_FullBody.glb";
const std::string kSimpleSkin = "gltf_samples/assimp_glTF2/simple_skin/simple_skin.gltf";

TEST(SkinData, AvatarLoadsWithItsSkin) {
  HW_REQUIRE_DATA(kAvatar);
  auto s = LoadGltf(DataPath(kAvatar));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->skins.size(), 1u);
  EXPECT_EQ(s->skins[0].joints.size(), 65u);
  int64_t triangles = 0;
  for (const Primitive& p : s->primitives) {
    EXPECT_EQ(p.skin, 0);
    EXPECT_EQ(p.influences, 4);
    triangles += static_cast<int64_t>(p.num_triangles());
  }
  EXPECT_EQ(triangles, 14318);  // PROVENANCE.md
  EXPECT_GE(s->FindNode("neck_01"), 0);
  EXPECT_GE(s->FindNode("Head"), 0);
}

// The rig of scenes/avatar.json at three head poses against skin_reference.py.
TEST(SkinData, AvatarMatchesTheNumpyReference) {
  HW_REQUIRE_DATA(kAvatar);
  auto config = LoadSceneConfig(SourceDir() / "scenes" / "avatar.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  ASSERT_TRUE(config->rig.has_value());
  auto s = LoadGltf(config->gltf);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  auto rig = ResolveRig(*s, *config->rig, config->config_path);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  std::string pose_deg, head_joints;
  for (const auto& [name, v] : config->rig->pose_deg) {
    pose_deg += (pose_deg.empty() ? "\"" : ", \"") + name + "\": [" + std::to_string(v[0]) + ", " +
                std::to_string(v[1]) + ", " + std::to_string(v[2]) + "]";
  }
  for (const auto& [name, share] : config->rig->head_joints) {
    head_joints += (head_joints.empty() ? "\"" : ", \"") + name + "\": " + std::to_string(share);
  }
  // Pitch 20, yaw 30, roll 20 degrees; a nod; the static pose alone.
  for (const Vec3& r :
       std::vector<Vec3>{Vec3(0.349066, 0.523599, 0.349066), Vec3(-0.4, 0.0, 0.0), Vec3::Zero()}) {
    TempDir dir;
    const nlohmann::json ref =
        SkinReference(config->gltf,
                      "{\"pose_deg\": {" + pose_deg + "}, \"head_joints\": {" + head_joints +
                          "}, \"head_rotvec_rad\": [" + std::to_string(r[0]) + ", " +
                          std::to_string(r[1]) + ", " + std::to_string(r[2]) + "]}",
                      dir.path());
    const ScenePose pose = PoseScene(*s, rig->Rotations(r));
    double max_pos = 1, max_nrm = 1;
    CompareWithReference(*s, pose, ref, &max_pos, &max_nrm);
    EXPECT_LT(max_pos, 1e-6) << "metres, pose " << r.transpose();
    EXPECT_LT(max_nrm, 1e-5) << "pose " << r.transpose();
  }
}

TEST(SkinData, KhronosSimpleSkinMatchesValuesWorkedOutByHand) {
  HW_REQUIRE_DATA(kSimpleSkin);
  auto s = LoadGltf(DataPath(kSimpleSkin));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->primitives.size(), 1u);
  const Primitive& p = s->primitives[0];
  ASSERT_EQ(p.num_vertices(), 10u);
  auto at = [&](const ScenePose& pose, size_t v) {
    double x[3], n[3];
    PoseVertex(p, pose, v, x, n);
    return Eigen::Vector3d(x[0], x[1], x[2]);
  };
  // Both inverse bind matrices translate by (-0.5, -1, 0) and both joints rest at (0, 1, 0):
  // the bind pose draws the strip shifted by -0.5 in x.
  const ScenePose rest = PoseScene(*s, {});
  EXPECT_LT((at(rest, 9) - Eigen::Vector3d(0.5, 2, 0)).norm(), 1e-6);
  EXPECT_LT((at(rest, 0) - Eigen::Vector3d(-0.5, 0, 0)).norm(), 1e-6);
  // The animation's end key: node 2 turned 90 degrees about +Z. Vertex 9 (1, 2, 0) is node 2's
  // alone: (0, 1, 0) + R (0.5, 1, 0) = (-1, 1.5, 0). Vertex 5 (1, 1, 0) is half and half:
  // (0.5, 1, 0) and (0, 1, 0) + R (0.5, 0, 0) = (0, 1.5, 0), blended (0.25, 1.25, 0).
  const ScenePose bent = PoseScene(*s, {{2, MatrixFromRotVec(Vec3(0, 0, M_PI / 2))}});
  EXPECT_LT((at(bent, 9) - Eigen::Vector3d(-1, 1.5, 0)).norm(), 1e-6);
  EXPECT_LT((at(bent, 5) - Eigen::Vector3d(0.25, 1.25, 0)).norm(), 1e-6);
  TempDir dir;
  const nlohmann::json ref =
      SkinReference(DataPath(kSimpleSkin), R"({"rotations_deg": {"2": [0, 0, 90]}})", dir.path());
  double max_pos = 1, max_nrm = 1;
  CompareWithReference(*s, bent, ref, &max_pos, &max_nrm);
  EXPECT_LT(max_pos, 1e-6);
}

// The neck bends continuously: every vertex the moving pieces share with the static ones is
// where the static piece has it at a strong pose, so no gap opens between head and neck.
TEST(SkinData, AvatarPiecesMeetWithoutAGapAtTheNeck) {
  HW_REQUIRE_DATA(kAvatar);
  auto config = LoadSceneConfig(SourceDir() / "scenes" / "avatar.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  auto s = LoadGltf(config->gltf);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const size_t source_triangles = [&] {
    size_t n = 0;
    for (const Primitive& p : s->primitives) n += p.num_triangles();
    return n;
  }();
  auto skinned = SkinnedScene::Prepare(*config, &*s);
  ASSERT_TRUE(skinned.ok()) << skinned.status().ToString();
  size_t triangles = 0, moving = 0;
  for (size_t i = 0; i < s->primitives.size(); ++i) {
    triangles += s->primitives[i].num_triangles();
    if (skinned->moves()[i]) moving += s->primitives[i].num_triangles();
  }
  EXPECT_EQ(triangles, source_triangles);
  // The head, neck, eyes and eyebrows move; the body below the neck does not.
  EXPECT_GT(moving, 2000u);
  EXPECT_LT(moving, source_triangles / 2);
  // Posed at pitch 20, yaw 30, roll 20 degrees: the static pieces' positions by value.
  const ScenePose pose = skinned->Pose(Vec3(0.349066, 0.523599, 0.349066));
  std::map<std::array<float, 3>, int> static_points;
  for (size_t i = 0; i < s->primitives.size(); ++i) {
    if (skinned->moves()[i]) continue;
    const Primitive& p = s->primitives[i];
    for (size_t v = 0; v < p.num_vertices(); ++v)
      static_points[{p.positions[v * 3], p.positions[v * 3 + 1], p.positions[v * 3 + 2]}] = 1;
  }
  size_t shared = 0, moved_far = 0;
  for (size_t i = 0; i < s->primitives.size(); ++i) {
    if (!skinned->moves()[i]) continue;
    const Primitive& rest = s->primitives[i];
    std::vector<float> pos(rest.positions.size()), nrm(rest.normals.size());
    skinned->PosePiece(static_cast<int>(i), pose, pos.data(), nrm.data());
    for (size_t v = 0; v < rest.num_vertices(); ++v) {
      const std::array<float, 3> at_rest = {rest.positions[v * 3], rest.positions[v * 3 + 1],
                                            rest.positions[v * 3 + 2]};
      const std::array<float, 3> posed = {pos[v * 3], pos[v * 3 + 1], pos[v * 3 + 2]};
      if (static_points.count(at_rest)) {
        ++shared;
        EXPECT_EQ(posed, at_rest) << "a boundary vertex moved: a gap would open";
      } else if (std::abs(posed[1] - at_rest[1]) + std::abs(posed[2] - at_rest[2]) > 0.01f) {
        ++moved_far;
      }
    }
  }
  EXPECT_GT(shared, 30u);  // the boundary ring below the neck
  EXPECT_GT(moved_far, 1000u);
}

}  // namespace
}  // namespace headwarp::render
