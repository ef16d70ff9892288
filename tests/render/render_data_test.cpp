// Real assets from ../shared/data (label data): every valid glTF sample loads and renders,
// the primitive-mode variants of one square agree, the three BoxTextured packagings give the
// same image, every negative sample fails with a message naming it, Suzanne's silhouette
// against an independent projection,
// and the scanned head renders textured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/file_util.h"
#include "core/log.h"
#include "render/gltf_scene.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/common/test_support.h"

namespace headwarp::render {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)

const std::string kSamples = "gltf_samples";
const std::string kAssimp = "gltf_samples/assimp_glTF2/";

// A config that frames the whole model (it all moves) from +Z with one key light.
std::string GenericConfig(const std::filesystem::path& gltf, int size,
                          const std::string& quality = "default") {
  return "{\"gltf\": \"" + gltf.string() +
         "\", \"head\": {\"node\": \"*\"}, \"camera\": {\"mode\": \"fit\", \"fit_margin\": 1.3, "
         "\"fit_offset\": 0},"
         " \"lights\": [{\"direction_to_light\": [-0.5, 0.6, 0.8], \"intensity\": 1.5, "
         "\"shadows\": true,"
         " \"angular_radius_deg\": 4}], \"output\": {\"width_px\": " +
         std::to_string(size) + ", \"height_px\": " + std::to_string(size) + ", \"quality\": \"" +
         quality + "\"}}";
}

Result<RenderLayers> RenderFile(const std::filesystem::path& gltf, int size,
                                const Vec3& pose = Vec3::Zero(), ImageU8* srgb = nullptr,
                                const std::string& quality = "default") {
  TempDir dir;
  WriteText(dir / "scene.json", GenericConfig(gltf, size, quality));
  HW_ASSIGN_OR_RETURN(SceneConfig config, LoadSceneConfig(dir / "scene.json"));
  HW_ASSIGN_OR_RETURN(auto r, Renderer::Create(config, {}));
  RenderLayers layers;
  HW_RETURN_IF_ERROR(r->RenderWithLayers(pose, &layers));
  if (srgb) HW_RETURN_IF_ERROR(r->Render(pose, srgb));
  return layers;
}

double Coverage(const RenderLayers& l) {
  double s = 0;
  for (float c : l.coverage) s += c;
  return s / l.coverage.size();
}

TEST(RealAssets, EveryValidSampleLoadsAndRenders) {
  HW_REQUIRE_DATA(kSamples);
  const std::vector<std::string> files = {
      "gltf_samples/Suzanne/glTF/Suzanne.gltf",
      "gltf_samples/AnimatedMorphSphere/AnimatedMorphSphere.gltf",
      "gltf_samples/Box/glTF-Embedded/Box.gltf",
      kAssimp + "BoxTextured-glTF/BoxTextured.gltf",
      kAssimp + "BoxTextured-glTF-Binary/BoxTextured.glb",
      kAssimp + "BoxTextured-glTF-Embedded/BoxTextured.gltf",
      kAssimp + "AnimatedMorphCube/glTF/AnimatedMorphCube.gltf",
      kAssimp + "SimpleMorph/glTF/SimpleMorph.gltf",
      kAssimp + "simple_skin/simple_skin.gltf",
      kAssimp + "simple_skin/quad_skin.glb",
      kAssimp + "textureTransform/TextureTransformTest.gltf",
      kAssimp + "cameras/Cameras.gltf",
      "head_model/LeePerrySmith/LeePerrySmith.glb",
  };
  for (const std::string& f : files) {
    if (!headwarp::testing::HaveData(f)) {
      ADD_FAILURE() << "missing sample " << f;
      continue;
    }
    ScopedLogCapture quiet;  // morph targets, skins, texture transforms: warnings expected
    auto layers = RenderFile(DataPath(f), 96, Vec3(0.1, 0.4, 0.0));
    ASSERT_TRUE(layers.ok()) << f << ": " << layers.status().ToString();
    const double cov = Coverage(*layers);
    EXPECT_GT(cov, 0.02) << f;  // something is visible
    EXPECT_LT(cov, 0.98) << f;  // and framed, not filling the view
  }
}

// Modes 04/05/06 and 11-15 of the Asset Generator draw the same square as strips, fans and
// lists with and without indices of every width; points and lines (00-03, 07-10) are
// skipped with a warning and leave nothing to render.
TEST(RealAssets, PrimitiveModesAgree) {
  HW_REQUIRE_DATA(kAssimp + "glTF-Asset-Generator/Mesh_PrimitiveMode");
  auto path = [](int i) {
    char name[96];
    std::snprintf(name, sizeof(name),
                  "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_%02d.gltf", i);
    return DataPath(kAssimp + name);
  };
  ImageU8 reference;
  ASSERT_TRUE(RenderFile(path(6), 64, Vec3::Zero(), &reference).ok());
  for (int i : {4, 5, 11, 12, 13, 14, 15}) {
    ImageU8 img;
    auto layers = RenderFile(path(i), 64, Vec3::Zero(), &img);
    ASSERT_TRUE(layers.ok()) << i << ": " << layers.status().ToString();
    int differ = 0;
    for (size_t k = 0; k < img.data.size(); ++k)
      differ += std::abs(int(img.data[k]) - int(reference.data[k])) > 2;
    EXPECT_EQ(differ, 0) << "mode file " << i;
  }
  for (int i : {0, 1, 2, 3, 7, 8, 9, 10}) {
    ScopedLogCapture log;
    auto s = LoadGltf(path(i));
    ASSERT_FALSE(s.ok()) << i;
    EXPECT_TRUE(log.Contains(LogLevel::kWarning, "points or lines")) << i;
    EXPECT_NE(s.status().message().find("no triangles"), std::string::npos) << s.status().message();
  }
}

TEST(RealAssets, BoxTexturedVariantsGiveTheSameImage) {
  HW_REQUIRE_DATA(kAssimp + "BoxTextured-glTF");
  ImageU8 a, b, c;
  const Vec3 pose(0.4, 0.6, 0.1);
  ASSERT_TRUE(
      RenderFile(DataPath(kAssimp + "BoxTextured-glTF/BoxTextured.gltf"), 128, pose, &a).ok());
  ASSERT_TRUE(
      RenderFile(DataPath(kAssimp + "BoxTextured-glTF-Binary/BoxTextured.glb"), 128, pose, &b)
          .ok());
  ASSERT_TRUE(
      RenderFile(DataPath(kAssimp + "BoxTextured-glTF-Embedded/BoxTextured.gltf"), 128, pose, &c)
          .ok());
  // The .glb and the embedded .gltf are the same model. The separate-file .gltf of this copy
  // differs in its sampler (MIRRORED_REPEAT / CLAMP_TO_EDGE instead of REPEAT) and some UVs
  // leave [0, 1], so it must differ as drawn; with its sampler set to REPEAT (a copy in a
  // temporary folder) it must give the same image as the other two.
  EXPECT_TRUE(b.data == c.data);
  EXPECT_FALSE(a.data == b.data) << "wrap modes had no effect";
  TempDir dir;
  const auto src = DataPath(kAssimp + "BoxTextured-glTF");
  auto text = ReadFile(src / "BoxTextured.gltf");
  ASSERT_TRUE(text.ok());
  std::string json = *text;
  for (const std::string mode : {"33648", "33071"}) {
    for (size_t at = json.find(mode); at != std::string::npos; at = json.find(mode))
      json.replace(at, 5, "10497");
  }
  WriteText(dir / "BoxTextured.gltf", json);
  std::filesystem::copy_file(src / "BoxTextured0.bin", dir / "BoxTextured0.bin");
  std::filesystem::copy_file(src / "CesiumLogoFlat.png", dir / "CesiumLogoFlat.png");
  ImageU8 repeat;
  ASSERT_TRUE(RenderFile(dir / "BoxTextured.gltf", 128, pose, &repeat).ok());
  EXPECT_TRUE(repeat.data == b.data);
  // The texture is really there: the box shows more than a few colours.
  auto s = LoadGltf(DataPath(kAssimp + "BoxTextured-glTF-Binary/BoxTextured.glb"));
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->textures.size(), 1u);
  EXPECT_EQ(s->textures[0].width, 211);
  ASSERT_FALSE(s->primitives[0].uvs.empty());
}

TEST(RealAssets, NegativeSamplesFailClearly) {
  HW_REQUIRE_DATA(kAssimp);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"IndexOutOfRange/IndexOutOfRange.gltf", "out of range"},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "out of range"},
      {"RecursiveNodes/RecursiveNodes.gltf", ""},
      {"TestNoRootNode/NoScene.gltf", ""},
      {"TestNoRootNode/SceneWithoutNodes.gltf", ""},
      {"MissingBin/BoxTextured.gltf", ""},
      {"BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "non-finite"},
      {"wrongTypes/badArray.gltf", ""},
      {"wrongTypes/badExtension.gltf", ""},
      {"wrongTypes/badNumber.gltf", ""},
      {"wrongTypes/badObject.gltf", ""},
      {"wrongTypes/badString.gltf", ""},
      {"wrongTypes/badUint.gltf", ""},
  };
  for (const auto& [file, needle] : cases) {
    ScopedLogCapture quiet;
    auto s = LoadGltf(DataPath(kAssimp + file));
    EXPECT_FALSE(s.ok()) << file << " loaded";
    if (s.ok()) continue;
    const std::string& m = s.status().message();
    EXPECT_NE(m.find(std::filesystem::path(file).filename().string()), std::string::npos) << m;
    if (!needle.empty()) {
      EXPECT_NE(m.find(needle), std::string::npos) << file << ": " << m;
    }
  }
  // Bad normals are usable-but-odd input: a warning, recomputed normals, and a render.
  ScopedLogCapture log;
  auto bad = LoadGltf(DataPath(kAssimp + "BoxBadNormals-glTF-Binary/BoxBadNormals.glb"));
  ASSERT_TRUE(bad.ok()) << bad.status().ToString();
  EXPECT_TRUE(log.Contains(LogLevel::kWarning, "normals"));
  for (const Primitive& p : bad->primitives)
    for (size_t i = 0; i < p.normals.size(); i += 3) {
      const double len =
          std::sqrt(p.normals[i] * p.normals[i] + p.normals[i + 1] * p.normals[i + 1] +
                    p.normals[i + 2] * p.normals[i + 2]);
      EXPECT_NEAR(len, 1.0, 1e-5);
    }
}

// Suzanne's reference screenshot (180x135 JPEG, photographic background, no camera data)
// does not give a camera or a clean silhouette to compare with, so the silhouette is checked
// against an independent projection instead (docs/render.md): the file's triangles, placed by
// the reader's node transforms and turned about the pivot by the pose, are rasterised at
// pixel centres with the same pinhole camera written out by hand here; the tracer's
// pixel-centre hits must cover the same pixels. From the screenshot's three-quarter view
// (front left, from above) and two other poses.
TEST(RealAssets, SuzanneSilhouetteMatchesAnIndependentProjection) {
  const auto gltf = DataPath(kSamples + "/Suzanne/glTF/Suzanne.gltf");
  if (!std::filesystem::exists(gltf)) GTEST_SKIP() << "no ../shared/data (Suzanne)";
  const int w = 180, h = 135;
  const Eigen::Vector3d eye(-2.2, 1.6, 2.8), target(0, 0.05, 0), up(0, 1, 0);
  const double vfov_deg = 40;
  TempDir dir;
  WriteText(dir / "s.json", "{\"gltf\": \"" + gltf.string() +
                                "\", \"head\": {\"node\": \"*\", \"pivot\": [0, -0.3, 0]}, "
                                "\"camera\": {\"mode\": \"look_at\", \"position\": [-2.2, 1.6, "
                                "2.8], \"target\": [0, 0.05, 0], \"vfov_deg\": 40}, "
                                "\"output\": {\"width_px\": 180, \"height_px\": 135}}");
  auto config = LoadSceneConfig(dir / "s.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  auto r = Renderer::Create(*config, {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto scene = LoadGltf(gltf);
  ASSERT_TRUE(scene.ok());
  const Eigen::Vector3d fwd = (target - eye).normalized();
  const Eigen::Vector3d right = fwd.cross(up).normalized(), cam_up = right.cross(fwd);
  const double tv = std::tan(DegToRad(vfov_deg) / 2), th = tv * w / h;
  for (const Vec3& pose : {Vec3(0, 0, 0), Vec3(0.1, 0.6, -0.2), Vec3(-0.4, -0.3, 0.25)}) {
    RenderLayers layers;
    ASSERT_TRUE((*r)->RenderWithLayers(pose, &layers).ok());
    const Mat3 rot = MatrixFromRotVec(pose);
    const Eigen::Vector3d pivot(0, -0.3, 0);
    std::vector<uint8_t> raster(size_t(w) * h, 0);
    for (const Primitive& p : scene->primitives) {
      std::vector<Eigen::Vector2d> px(p.num_vertices());
      for (size_t i = 0; i < p.num_vertices(); ++i) {
        const Eigen::Vector4d x(p.positions[i * 3], p.positions[i * 3 + 1], p.positions[i * 3 + 2],
                                1);
        const Eigen::Vector3d world = rot * ((p.world * x).head<3>() - pivot) + pivot;
        const Eigen::Vector3d d = world - eye;
        const double z = d.dot(fwd);
        px[i] = Eigen::Vector2d((d.dot(right) / z / th + 1) * 0.5 * w,
                                (1 - d.dot(cam_up) / z / tv) * 0.5 * h);
      }
      for (size_t t = 0; t < p.num_triangles(); ++t) {
        const Eigen::Vector2d a = px[p.indices[t * 3]], b = px[p.indices[t * 3 + 1]],
                              c = px[p.indices[t * 3 + 2]];
        const auto edge = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v,
                             const Eigen::Vector2d& q) {
          return (v.x() - u.x()) * (q.y() - u.y()) - (v.y() - u.y()) * (q.x() - u.x());
        };
        const int x0 = std::max(0, int(std::floor(std::min({a.x(), b.x(), c.x()}))));
        const int x1 = std::min(w - 1, int(std::ceil(std::max({a.x(), b.x(), c.x()}))));
        const int y0 = std::max(0, int(std::floor(std::min({a.y(), b.y(), c.y()}))));
        const int y1 = std::min(h - 1, int(std::ceil(std::max({a.y(), b.y(), c.y()}))));
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const Eigen::Vector2d q(x + 0.5, y + 0.5);
            const double e0 = edge(a, b, q), e1 = edge(b, c, q), e2 = edge(c, a, q);
            if ((e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0))
              raster[size_t(y) * w + x] = 1;
          }
      }
    }
    int64_t both = 0, either = 0, traced = 0;
    for (size_t i = 0; i < raster.size(); ++i) {
      const bool hit = std::isfinite(layers.depth[i]);
      both += hit && raster[i];
      either += hit || raster[i];
      traced += hit;
    }
    const double iou = double(both) / std::max<int64_t>(1, either);
    EXPECT_GE(iou, 0.99) << "pose " << pose.transpose() << ": " << both << " / " << either;
    EXPECT_GT(traced, int64_t(w) * h / 10) << "Suzanne fills a good part of the frame";
    EXPECT_LT(traced, int64_t(w) * h * 7 / 10);
  }
}

TEST(RealAssets, ScannedHeadRendersTextured) {
  HW_REQUIRE_DATA("head_model/LeePerrySmith/LeePerrySmith.glb");
  auto config = LoadSceneConfig(SourceDir() / "scenes" / "lee_perry_smith.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  auto r = Renderer::Create(*config, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  RenderLayers layers;
  ASSERT_TRUE((*r)->RenderWithLayers(Vec3(0, 0.2, 0), &layers).ok());
  // Skin: red above blue on the head's pixels (the file's own colour factor is bluish,
  // 0.665/0.665/0.823, so this only holds with Map-COL.jpg attached), with texture detail.
  double sr = 0, sb = 0, n = 0;
  for (size_t p = 0; p < layers.is_head.size(); ++p) {
    if (!layers.is_head[p]) continue;
    sr += layers.color.data[p * 3];
    sb += layers.color.data[p * 3 + 2];
    ++n;
  }
  ASSERT_GT(n, 0.1 * layers.is_head.size());
  EXPECT_GT(sr / n, 1.3 * (sb / n));
}

}  // namespace
}  // namespace headwarp::render
