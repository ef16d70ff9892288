// Unit tests of skinning (render/skin.h) on a generated ribbon: blends worked out by hand, the
// independent numpy reference (tests/render/skin_reference.py), morph weights, the rig's
// composition and every bad-skin case the reader must reject.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/gltf_scene.h"
#include "render/scene_config.h"
#include "render/skin.h"
#include "render/tangent_space.h"
#include "tests/render/skin_test_util.h"

namespace headwarp::render {
namespace {

using headwarp::testing::TempDir;
using headwarp::testing::WriteText;
using namespace headwarp::render::testing;

Result<LoadedScene> LoadRibbon(const TempDir& dir, const RibbonOptions& o = {}) {
  WriteText(dir / "ribbon.gltf", RibbonGltf(o));
  return LoadGltf(dir / "ribbon.gltf");
}

Eigen::Vector3d Posed(const LoadedScene& s, const ScenePose& pose, size_t v,
                      Eigen::Vector3d* normal = nullptr) {
  double p[3], n[3];
  PoseVertex(s.primitives[0], pose, v, p, n);
  if (normal) *normal = Eigen::Vector3d(n[0], n[1], n[2]);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

constexpr int kRoot = 1, kNeck = 2, kHead = 3;  // node indices of the ribbon's joints

TEST(Skin, ReaderKeepsEverySetAndTheInverseBindMatrices) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->primitives.size(), 1u);
  const Primitive& p = s->primitives[0];
  EXPECT_EQ(p.skin, 0);
  EXPECT_EQ(p.influences, 8);  // two sets of four
  ASSERT_EQ(s->skins.size(), 1u);
  EXPECT_EQ(s->skins[0].joints, (std::vector<int>{kRoot, kNeck, kHead}));
  EXPECT_NEAR(s->skins[0].inverse_bind[2](1, 3), -1.5, 1e-12);
  // Row 8 is the head's alone, through the second set.
  EXPECT_EQ(p.joints[16 * 8 + 4], 2);
  EXPECT_FLOAT_EQ(p.weights[16 * 8 + 4], 1.0f);
}

TEST(Skin, RestPoseLeavesTheRibbonWhereItWasModelled) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const ScenePose pose = PoseScene(*s, {});
  for (size_t v = 0; v < s->primitives[0].num_vertices(); ++v) {
    const Eigen::Vector3d want(double(v % 2), (v / 2) * 0.25, 0.0);
    EXPECT_LT((Posed(*s, pose, v) - want).norm(), 1e-12) << "vertex " << v;
  }
}

TEST(Skin, BlendsMatchValuesWorkedOutByHand) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  // The neck turns 90 degrees about +Z (x -> y) about its origin (0, 1, 0).
  const ScenePose pose = PoseScene(*s, {{kNeck, MatrixFromRotVec(Vec3(0, 0, M_PI / 2))}});
  // Row 4 (y = 1), x = 1: all neck; (1, 0) from the neck -> (0, 1).
  EXPECT_LT((Posed(*s, pose, 9) - Eigen::Vector3d(0, 2, 0)).norm(), 1e-12);
  // Row 3 (y = 0.75), x = 1: half root (stays), half neck ((1, -0.25) -> (0.25, 1)).
  EXPECT_LT((Posed(*s, pose, 7) - Eigen::Vector3d(0.625, 1.375, 0)).norm(), 1e-12);
  // Row 8 (y = 2), x = 0: the head, carried by the neck: (0, 1) from the neck -> (-1, 0).
  EXPECT_LT((Posed(*s, pose, 16) - Eigen::Vector3d(-1, 1, 0)).norm(), 1e-12);
  // Normals: a quarter turn of the neck about +Y takes +Z to +X on the neck's vertices; the
  // half-and-half vertex gets the inverse transpose of 0.5 (I + R): (1, 0, 1) / sqrt 2.
  const ScenePose turn = PoseScene(*s, {{kNeck, MatrixFromRotVec(Vec3(0, M_PI / 2, 0))}});
  Eigen::Vector3d n;
  Posed(*s, turn, 9, &n);
  EXPECT_LT((n - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  Posed(*s, turn, 7, &n);
  EXPECT_LT((n - Eigen::Vector3d(1, 0, 1).normalized()).norm(), 1e-12);
  Posed(*s, turn, 0, &n);
  EXPECT_LT((n - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
}

TEST(Skin, OneSetAndTwoSetsOfTheSameWeightsAgree) {
  TempDir a, b;
  auto one = LoadRibbon(a, {.second_set = false});
  auto two = LoadRibbon(b);
  ASSERT_TRUE(one.ok()) << one.status().ToString();
  ASSERT_TRUE(two.ok()) << two.status().ToString();
  EXPECT_EQ(one->primitives[0].influences, 4);
  const std::vector<NodeRotation> rot = {{kNeck, MatrixFromRotVec(Vec3(0.3, -0.4, 0.5))},
                                         {kHead, MatrixFromRotVec(Vec3(-0.2, 0.6, 0.1))}};
  const ScenePose p1 = PoseScene(*one, rot), p2 = PoseScene(*two, rot);
  for (size_t v = 0; v < one->primitives[0].num_vertices(); ++v)
    EXPECT_LT((Posed(*one, p1, v) - Posed(*two, p2, v)).norm(), 1e-12) << v;
}

TEST(Skin, RigPoseMatchesTheIndependentNumpyReference) {
  TempDir dir;
  auto s = LoadRibbon(dir, {.morph_weight = 0.5});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  RigConfig rig;
  rig.head_joints = {{"neck", 0.4}, {"head", 0.6}};
  rig.pose_deg = {{"root", Vec3(10, -20, 5)}};
  auto resolved = ResolveRig(*s, rig, dir.path() / "scene.json");
  ASSERT_TRUE(resolved.ok()) << resolved.status().ToString();
  const Vec3 r(DegToRad(20), DegToRad(-30), DegToRad(15));
  const ScenePose pose = PoseScene(*s, resolved->Rotations(r));
  const nlohmann::json ref = SkinReference(
      dir / "ribbon.gltf",
      R"({"pose_deg": {"root": [10, -20, 5]}, "head_joints": {"neck": 0.4, "head": 0.6},
          "head_rotvec_rad": [)" +
          std::to_string(r[0]) + ", " + std::to_string(r[1]) + ", " + std::to_string(r[2]) + "]}",
      dir.path());
  double max_pos = 1, max_nrm = 1;
  CompareWithReference(*s, pose, ref, &max_pos, &max_nrm);
  // The reference reads the pose's numbers with 6 decimals (std::to_string): 1e-6 rad.
  EXPECT_LT(max_pos, 1e-5);
  EXPECT_LT(max_nrm, 1e-5);
  // A pose that is not the reference's is caught by the same comparison.
  const ScenePose other = PoseScene(*s, resolved->Rotations(r * 1.01));
  CompareWithReference(*s, other, ref, &max_pos, &max_nrm);
  EXPECT_GT(max_pos, 1e-3);
}

TEST(Skin, HeadJointsShareTheRotationSoTheHeadTurnsByTheCurve) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  RigConfig rig;
  rig.head_joints = {{"head", 0.6}, {"neck", 0.4}};  // any order: root to tip after resolving
  rig.pose_deg = {{"root", Vec3(0, 0, 30)}};         // the torso leans
  auto resolved = ResolveRig(*s, rig, dir.path() / "scene.json");
  ASSERT_TRUE(resolved.ok()) << resolved.status().ToString();
  ASSERT_EQ(resolved->head_joints.size(), 2u);
  EXPECT_EQ(resolved->head_joints[0].first, kNeck);
  const Vec3 r(0.3, -0.5, 0.2);
  const ScenePose pose = PoseScene(*s, resolved->Rotations(r));
  const Mat3 torso = pose.node_world[kRoot].block<3, 3>(0, 0);
  const Mat3 head = pose.node_world[kHead].block<3, 3>(0, 0);
  // Relative to the torso, in the torso's axes, the head has turned by exactly exp(r).
  EXPECT_LT((torso.transpose() * head - MatrixFromRotVec(r)).norm(), 1e-12);
  // And the neck by 0.4 of it.
  const Mat3 neck = pose.node_world[kNeck].block<3, 3>(0, 0);
  EXPECT_LT((torso.transpose() * neck - MatrixFromRotVec(0.4 * r)).norm(), 1e-12);
}

TEST(Skin, RigErrorsNameTheJointsThatExist) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  RigConfig unknown;
  unknown.head_joints = {{"Neck_01", 1.0}};
  auto a = ResolveRig(*s, unknown, dir.path() / "scene.json");
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), StatusCode::kNotFound);
  for (const char* want : {"scene.json", "'Neck_01'", "'root', 'neck', 'head'"})
    EXPECT_NE(a.status().message().find(want), std::string::npos) << a.status().message();
  RigConfig pose_unknown;
  pose_unknown.head_joints = {{"head", 1.0}};
  pose_unknown.pose_deg = {{"upperarm_l", Vec3(0, 0, -75)}};
  auto b = ResolveRig(*s, pose_unknown, dir.path() / "scene.json");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("rig.pose_deg.upperarm_l"), std::string::npos)
      << b.status().message();
  // Two joints of one chain are required; the same joint twice is not a chain.
  WriteText(dir / "two.gltf", RibbonGltf());
  RigConfig twice;
  twice.head_joints = {{"head", 0.5}, {"head", 0.5}};
  auto c = ResolveRig(*s, twice, dir.path() / "scene.json");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("one above the other"), std::string::npos)
      << c.status().message();
}

TEST(Skin, RigSectionOfTheSceneConfigIsChecked) {
  TempDir dir;
  auto parse = [&](const std::string& rig) {
    return ParseSceneConfig(R"({"gltf": "a.glb", "rig": )" + rig + "}", dir.path() / "s.json",
                            dir.path());
  };
  auto ok = parse(R"({"head_joints": {"neck_01": 0.4, "Head": 0.6},
                      "pose_deg": {"upperarm_l": [0, 0, -75], "upperarm_r": [0, 0, 75]}})");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  ASSERT_TRUE(ok->rig.has_value());
  EXPECT_EQ(ok->rig->head_joints.size(), 2u);
  EXPECT_EQ(ok->rig->pose_deg.size(), 2u);
  struct Bad {
    std::string rig, want;
  };
  for (const Bad& bad : std::vector<Bad>{
           {R"({"head_joints": {"neck_01": 0.4, "Head": 0.5}})", "sum to 1"},
           {R"({"head_joints": {}})", "rig.head_joints"},
           {R"({"head_joints": {"Head": 1.5}})", "(0, 1]"},
           {R"({"head_joints": {"Head": 1}, "pose_deg": {"x": [0, 0]}})", "rig.pose_deg.x"},
           {R"({"head_joints": {"Head": 1}, "posedeg": {}})", "'rig.posedeg'"}}) {
    auto r = parse(bad.rig);
    ASSERT_FALSE(r.ok()) << bad.rig;
    EXPECT_NE(r.status().message().find(bad.want), std::string::npos) << r.status().message();
  }
  auto with_node = ParseSceneConfig(
      R"({"gltf": "a.glb", "rig": {"head_joints": {"Head": 1}}, "head": {"node": "Head"}})",
      dir.path() / "s.json", dir.path());
  ASSERT_FALSE(with_node.ok());
  EXPECT_NE(with_node.status().message().find("'rig' turns the head"), std::string::npos);
}

TEST(Skin, MorphWeightsComeFromTheFileThenTheSceneConfig) {
  TempDir dir;
  auto s = LoadRibbon(dir, {.morph_weight = 0.5});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const Primitive& p = s->primitives[0];
  ASSERT_EQ(p.targets.size(), 1u);
  for (size_t v = 0; v < p.num_vertices(); ++v) EXPECT_FLOAT_EQ(p.positions[v * 3 + 2], 0.05f);
  ASSERT_TRUE(SetMorphWeights({{"Ribbon", {1.0}}}, dir.path() / "s.json", &*s).ok());
  for (size_t v = 0; v < p.num_vertices(); ++v) EXPECT_FLOAT_EQ(p.positions[v * 3 + 2], 0.1f);
  auto wrong_count = SetMorphWeights({{"Ribbon", {1.0, 0.0}}}, dir.path() / "s.json", &*s);
  ASSERT_FALSE(wrong_count.ok());
  EXPECT_NE(wrong_count.message().find("1 morph targets"), std::string::npos)
      << wrong_count.message();
  auto unknown = SetMorphWeights({{"Face", {1.0}}}, dir.path() / "s.json", &*s);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("'Ribbon'"), std::string::npos) << unknown.message();
}

// Every bad skin is an error naming the file and what is wrong.
TEST(Skin, BadSkinsAreClearErrors) {
  struct Case {
    const char* name;
    RibbonOptions options;
    const char* want;
  };
  const std::vector<Case> cases = {
      {"joint index out of range", {.bad_joint_vertex = 5}, "joint index 9 in JOINTS_0"},
      {"weights not summing to 1", {.light_vertex = 6}, "weights of vertex 6 sum to 0.5"},
      {"inverse bind matrices missing where the joints do not rest at the origin",
       {.inverse_bind = false},
       "has no inverseBindMatrices"},
      {"fewer inverse bind matrices than joints", {.ibm_count = 2}, "2 matrices for 3 joints"},
      {"WEIGHTS_1 without JOINTS_1", {.weights_without_joints = true}, "WEIGHTS_1 without"},
  };
  for (const Case& c : cases) {
    TempDir dir;
    auto s = LoadRibbon(dir, c.options);
    ASSERT_FALSE(s.ok()) << c.name;
    EXPECT_EQ(s.status().code(), StatusCode::kInvalidInput) << c.name;
    EXPECT_NE(s.status().message().find(c.want), std::string::npos)
        << c.name << ": " << s.status().message();
    EXPECT_NE(s.status().message().find("ribbon.gltf"), std::string::npos) << s.status().message();
  }
}

TEST(Skin, VerticesTheHeadJointsMoveAreFound) {
  TempDir dir;
  auto s = LoadRibbon(dir);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const std::vector<bool> moved = NodesMovedBy(*s, {kNeck});
  EXPECT_FALSE(moved[kRoot]);
  EXPECT_TRUE(moved[kNeck]);
  EXPECT_TRUE(moved[kHead]);
  // Rows 0..2 are the root's alone (y <= 0.5); from row 3 the neck has a share.
  for (size_t v = 0; v < s->primitives[0].num_vertices(); ++v)
    EXPECT_EQ(VertexMoves(*s, s->primitives[0], moved, v), v >= 6) << v;
}

// A normal map's +Y is up the image: on a quad facing +Z whose u runs along +X and whose
// (glTF) v runs down the image along -Y, a texel pointing up tilts the normal towards +Y, and
// a mirrored mapping (u along -X) keeps +Y up by the tangent's sign.
TEST(TangentSpace, NormalMapAxesFollowTheGltfConvention) {
  const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const float nrm[12] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  const std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3};
  for (const bool mirrored : {false, true}) {
    const float u0 = mirrored ? 1.0f : 0.0f, u1 = 1.0f - u0;
    const float uv[8] = {u0, 1, u1, 1, u1, 0, u0, 0};  // v = 1 at the bottom (y = 0)
    std::vector<float> tan;
    ComputeTangents(pos, nrm, 4, uv, idx, &tan);
    ASSERT_EQ(tan.size(), 16u);
    EXPECT_NEAR(tan[0], mirrored ? -1.0f : 1.0f, 1e-6f);
    const float up[3] = {0.5f, 1.0f, 0.5f}, right[3] = {1.0f, 0.5f, 0.5f};
    float out[3];
    PerturbNormal(nrm, tan.data(), up, 1.0f, out);
    EXPECT_NEAR(out[0], 0, 1e-6f);
    EXPECT_NEAR(out[1], 1, 1e-6f) << (mirrored ? "mirrored" : "plain");
    PerturbNormal(nrm, tan.data(), right, 1.0f, out);
    EXPECT_NEAR(out[0], mirrored ? -1.0f : 1.0f, 1e-6f);
  }
}

// The 16-lane perturbation is the scalar one bit for bit, degenerate lanes included (a zero
// normal, a tangent along the normal, a texel that maps to the zero vector), so the frames do
// not depend on which of the two runs.
TEST(TangentSpace, SixteenLanePerturbationEqualsTheScalarOneBitForBit) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), texel(0.0f, 1.0f);
  int compared = 0, perturbed = 0;
  for (int round = 0; round < 200; ++round) {
    NormalMapLanes in;
    F16 nx, ny, nz;
    for (int i = 0; i < 16; ++i) {
      nx[i] = unit(rng);
      ny[i] = unit(rng);
      nz[i] = unit(rng);
      in.on[i] = i != 15;
      in.tx[i] = unit(rng);
      in.ty[i] = unit(rng);
      in.tz[i] = unit(rng);
      in.tw[i] = i % 2 ? -1.0f : 1.0f;
      in.r[i] = texel(rng);
      in.g[i] = texel(rng);
      in.b[i] = texel(rng);
      in.scale[i] = 0.25f + texel(rng);
    }
    nx[0] = ny[0] = nz[0] = 0;  // no normal: left alone
    in.tx[1] = nx[1];           // the tangent along the normal: the normal itself
    in.ty[1] = ny[1];
    in.tz[1] = nz[1];
    in.r[2] = in.g[2] = in.b[2] = 0.5f;  // the mapped vector is 0: the normal itself
    in.scale[2] = 1;
    const F16 x0 = nx, y0 = ny, z0 = nz;
    PerturbNormals16(in, &nx, &ny, &nz);
    for (int i = 0; i < 16; ++i) {
      float want[3] = {x0[i], y0[i], z0[i]};
      const float len = std::sqrt(want[0] * want[0] + want[1] * want[1] + want[2] * want[2]);
      if (in.on[i] && len > 0) {
        float nrm[3] = {want[0] / len, want[1] / len, want[2] / len};
        const float tan[4] = {in.tx[i], in.ty[i], in.tz[i], in.tw[i]};
        const float rgb[3] = {in.r[i], in.g[i], in.b[i]};
        PerturbNormal(nrm, tan, rgb, in.scale[i], want);
        perturbed += want[0] != nrm[0];
      }
      EXPECT_EQ(nx[i], want[0]) << "round " << round << " lane " << i;
      EXPECT_EQ(ny[i], want[1]) << "round " << round << " lane " << i;
      EXPECT_EQ(nz[i], want[2]) << "round " << round << " lane " << i;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 3200);
  EXPECT_GT(perturbed, 2000);  // most lanes really were bent
}

}  // namespace
}  // namespace headwarp::render
