// glTF alphaMode (§3.9.4): MASK cuts hits below alphaCutoff out of camera, shadow and
// refinement rays (the base colour factor's alpha times the base colour texture's); BLEND is
// drawn opaque with a warning; a negative alphaCutoff is an error.
//
// The scene: a quad "Head" at z = 0 (x, y in [-0.5, 0.5]) in front of a wall at z = -1,
// camera on +Z, one light from (1, 0, 1) with sharp shadows, so the quad's shadow falls on
// the wall beside it (x in [-1.5, -0.5]), where the camera sees it. The quad's texture is
// 2x1 texels with NEAREST filtering: the left half (u < 0.5, x < 0) has alpha 0, the right
// half alpha 1.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "core/log.h"
#include "render/gltf_scene.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/render/render_test_util.h"

namespace headwarp::render {
namespace {

using headwarp::testing::TempDir;
using headwarp::testing::WriteText;
using namespace headwarp::render::testing;

constexpr int kW = 160, kH = 120;
constexpr double kCamZ = 5, kFov = 30;

// Writes the 2x1 RGBA texture: left texel alpha 0, right texel alpha 255, both white.
void WriteMaskPng(const std::filesystem::path& path) {
  const unsigned char px[8] = {255, 255, 255, 0, 255, 255, 255, 255};
  auto out = OIIO::ImageOutput::create(path.string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(2, 1, 4, OIIO::TypeDesc::UINT8);
  ASSERT_TRUE(out->open(path.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px));
  out->close();
}

// The two quads as glTF: `material_json` is the quad's material (the wall's is opaque grey).
std::string SceneGltf(const std::string& material_json) {
  std::vector<uint8_t> buf;
  const std::vector<float> quad = {-0.5f, -0.5f, 0, 0.5f, -0.5f, 0, 0.5f, 0.5f, 0, -0.5f, 0.5f, 0};
  const std::vector<float> wall = {-2, -1.5f, -1, 2, -1.5f, -1, 2, 1.5f, -1, -2, 1.5f, -1};
  const std::vector<float> uv = {0, 1, 1, 1, 1, 0, 0, 0};
  const std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3};
  Append(buf, idx);   // 0..24
  Append(buf, quad);  // 24..72
  Append(buf, wall);  // 72..120
  Append(buf, uv);    // 120..152
  return std::string(R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
  "nodes": [{"name": "Head", "mesh": 0}, {"name": "Wall", "mesh": 1}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "TEXCOORD_0": 3}, "indices": 0, "material": 0}]},
             {"primitives": [{"attributes": {"POSITION": 2}, "indices": 0, "material": 1}]}],
  "images": [{"uri": "mask.png"}],
  "samplers": [{"magFilter": 9728, "minFilter": 9728}],
  "textures": [{"source": 0, "sampler": 0}],
  "materials": [)") +
         material_json + R"(,
    {"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}}],
  "accessors": [{"bufferView": 0, "componentType": 5125, "count": 6, "type": "SCALAR"},
    {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-0.5, -0.5, 0], "max": [0.5, 0.5, 0]},
    {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-2, -1.5, -1], "max": [2, 1.5, -1]},
    {"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 24}, {"buffer": 0, "byteOffset": 24, "byteLength": 48},
    {"buffer": 0, "byteOffset": 72, "byteLength": 48}, {"buffer": 0, "byteOffset": 120, "byteLength": 32}],
  "buffers": [{"byteLength": 152, "uri": "data:application/octet-stream;base64,)" +
         Base64(buf) + "\"}]}\n";
}

std::string Material(const std::string& alpha_json, double factor_alpha = 1) {
  return R"({"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, )" +
         std::to_string(factor_alpha) +
         R"(], "baseColorTexture": {"index": 0}, "metallicFactor": 0})" + alpha_json + "}";
}

const std::string kLight =
    R"([{"direction_to_light": [1, 0, 1], "color": [1, 1, 1], "intensity": 1, "shadows": true,
        "angular_radius_deg": 0.5}])";

struct Probe {
  float depth_transparent, depth_opaque;              // camera rays through the quad's two halves
  float wall_behind_opaque, wall_behind_transparent;  // the wall's red, in and out of shadow
};

// Renders the scene (posed by `pose`) and reads the probe pixels.
Probe Render(const std::filesystem::path& dir, const std::string& material, bool incremental,
             const Vec3& pose, RenderLayers* layers_out = nullptr) {
  WriteText(dir / "a.gltf", SceneGltf(material));
  WriteText(dir / "a.json",
            ConfigJson("a.gltf", "Head", kCamZ, kFov, kW, kH, "default", "[0, 0, 0]", kLight));
  ScopedLogCapture quiet;
  auto config = LoadSceneConfig(dir / "a.json");
  EXPECT_TRUE(config.ok()) << config.status().ToString();
  RenderOptions o;
  o.incremental = incremental;
  auto r = Renderer::Create(*config, o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  RenderLayers layers;
  EXPECT_TRUE((*r)->RenderWithLayers(pose, &layers).ok());
  // Pixel column of world x on the plane at distance d from the camera.
  auto col = [](double x, double d) {
    return static_cast<int>(kW / 2.0 + x / (d * std::tan(kFov * M_PI / 360)) * (kH / 2.0));
  };
  const int row = kH / 2 - 3;  // off the quad's diagonal
  auto at = [&](int x) { return static_cast<size_t>(row) * kW + x; };
  Probe p;
  p.depth_transparent = layers.depth[at(col(-0.25, kCamZ))];
  p.depth_opaque = layers.depth[at(col(0.25, kCamZ))];
  p.wall_behind_opaque = layers.color.data[at(col(-0.8, kCamZ + 1)) * 3];
  p.wall_behind_transparent = layers.color.data[at(col(-1.3, kCamZ + 1)) * 3];
  if (layers_out) *layers_out = std::move(layers);
  return p;
}

TEST(AlphaMask, TextureAlphaCutsOutCameraAndShadowRays) {
  TempDir dir;
  WriteMaskPng(dir / "mask.png");
  // Opaque (the negative control): the quad is seen whole and its whole shadow covers both
  // wall probes.
  const Probe opaque = Render(dir.path(), Material(""), true, Vec3::Zero());
  EXPECT_NEAR(opaque.depth_transparent, kCamZ, 0.01);
  EXPECT_NEAR(opaque.depth_opaque, kCamZ, 0.01);
  EXPECT_NEAR(opaque.wall_behind_transparent, opaque.wall_behind_opaque, 0.01);
  // MASK: the left half lets the camera see the wall, and the light through onto it.
  const Probe mask = Render(dir.path(), Material(R"(, "alphaMode": "MASK")"), true, Vec3::Zero());
  EXPECT_NEAR(mask.depth_transparent, kCamZ + 1, 0.01);
  EXPECT_NEAR(mask.depth_opaque, kCamZ, 0.01);
  EXPECT_GT(mask.wall_behind_transparent, 1.3f * mask.wall_behind_opaque);
  EXPECT_GT(mask.wall_behind_transparent, 1.3f * opaque.wall_behind_transparent);
  EXPECT_NEAR(mask.wall_behind_opaque, opaque.wall_behind_opaque, 0.01);
}

TEST(AlphaMask, FactorAlphaAgainstCutoff) {
  TempDir dir;
  WriteMaskPng(dir / "mask.png");
  // The factor's alpha 0.6 times the right texel's 1: kept at the default cutoff 0.5, cut
  // out at cutoff 0.7 (the whole quad, its shadow too); the left texel's 0 always cut out.
  const Probe kept =
      Render(dir.path(), Material(R"(, "alphaMode": "MASK")", 0.6), true, Vec3::Zero());
  EXPECT_NEAR(kept.depth_opaque, kCamZ, 0.01);
  EXPECT_NEAR(kept.depth_transparent, kCamZ + 1, 0.01);
  const Probe cut =
      Render(dir.path(), Material(R"(, "alphaMode": "MASK", "alphaCutoff": 0.7)", 0.6), true,
             Vec3::Zero());
  EXPECT_NEAR(cut.depth_opaque, kCamZ + 1, 0.01);
  EXPECT_NEAR(cut.depth_transparent, kCamZ + 1, 0.01);
  EXPECT_NEAR(cut.wall_behind_opaque, cut.wall_behind_transparent, 0.01);
  EXPECT_GT(cut.wall_behind_opaque, 1.3f * kept.wall_behind_opaque);
}

TEST(AlphaMask, IncrementalFramesEqualFullTraces) {
  TempDir dir;
  WriteMaskPng(dir / "mask.png");
  for (const Vec3& pose : {Vec3(0, 0.3, 0), Vec3(0.2, -0.2, 0.1)}) {
    RenderLayers inc, full;
    Render(dir.path(), Material(R"(, "alphaMode": "MASK")"), true, pose, &inc);
    Render(dir.path(), Material(R"(, "alphaMode": "MASK")"), false, pose, &full);
    EXPECT_EQ(inc.color.data, full.color.data);
    EXPECT_EQ(inc.depth, full.depth);
  }
}

TEST(AlphaMask, BlendWarnsAndBadCutoffIsAnError) {
  TempDir dir;
  WriteMaskPng(dir / "mask.png");
  WriteText(dir / "blend.gltf", SceneGltf(Material(R"(, "alphaMode": "BLEND")")));
  {
    ScopedLogCapture log;
    auto s = LoadGltf(dir / "blend.gltf");
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_TRUE(log.Contains(LogLevel::kWarning, "alphaMode BLEND"));
    EXPECT_TRUE(log.Contains(LogLevel::kWarning, "opaque"));
  }
  {
    ScopedLogCapture log;
    WriteText(dir / "mask.gltf", SceneGltf(Material(R"(, "alphaMode": "MASK")")));
    ASSERT_TRUE(LoadGltf(dir / "mask.gltf").ok());
    EXPECT_FALSE(log.Contains(LogLevel::kWarning, "alphaMode"));
  }
  WriteText(dir / "bad.gltf", SceneGltf(Material(R"(, "alphaMode": "MASK", "alphaCutoff": -0.5)")));
  auto bad = LoadGltf(dir / "bad.gltf");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("alphaCutoff"), std::string::npos)
      << bad.status().message();
  EXPECT_NE(bad.status().message().find("bad.gltf"), std::string::npos);
}

}  // namespace
}  // namespace headwarp::render
