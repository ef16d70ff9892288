// Unit tests of headwarp::render: scene configs, the glTF reader on hand-made files, the
// tracer against values worked out by hand, determinism, compositing and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <thread>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "core/log.h"
#include "render/compose.h"
#include "render/gltf_scene.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "render/shading.h"
#include "tests/render/render_test_util.h"

namespace headwarp::render {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)
using namespace headwarp::render::testing;

std::unique_ptr<Renderer> MakeRenderer(const std::filesystem::path& config_path,
                                       RenderOptions o = {}) {
  auto config = LoadSceneConfig(config_path);
  EXPECT_TRUE(config.ok()) << config.status().ToString();
  if (!config.ok()) return nullptr;
  auto r = Renderer::Create(*config, o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return nullptr;
  return std::move(r).value();
}

// ---------------------------------------------------------------- scene config
TEST(SceneConfig, DefaultSceneLoads) {
  auto c = LoadSceneConfig(SourceDir() / "scenes" / "default.json");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->head_node, "Head");
  EXPECT_EQ(c->width_px, 640);
  EXPECT_EQ(c->height_px, 720);
  EXPECT_EQ(c->quality, Quality::kDefault);
  EXPECT_TRUE(std::filesystem::exists(c->gltf)) << c->gltf;
  EXPECT_EQ(c->lights.size(), 3u);
}

TEST(SceneConfig, UnknownKeysAreErrorsNamingKeyAndFile) {
  TempDir dir;
  WriteText(dir / "a.json", R"({"gltf": "x.glb", "head": {"node": "H"}, "lightz": []})");
  auto a = LoadSceneConfig(dir / "a.json");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("'lightz'"), std::string::npos) << a.status().message();
  EXPECT_NE(a.status().message().find("a.json"), std::string::npos) << a.status().message();
  WriteText(dir / "b.json", R"({"gltf": "x.glb", "head": {"node": "H", "pivott": [0, 0, 0]}})");
  auto b = LoadSceneConfig(dir / "b.json");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("head.pivott"), std::string::npos) << b.status().message();
  WriteText(dir / "c.json",
            R"({"gltf": "x.glb", "head": {"node": "H"}, "lights": [{"intensty": 1}]})");
  auto c = LoadSceneConfig(dir / "c.json");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("lights[0].intensty"), std::string::npos)
      << c.status().message();
}

TEST(SceneConfig, BadValuesAreErrors) {
  TempDir dir;
  const std::pair<const char*, const char*> cases[] = {
      {R"({"head": {"node": "H"}})", "'gltf'"},
      {R"({"gltf": "x.glb"})", "'head'"},
      {R"({"gltf": "x.glb", "head": {"node": "H", "pivot": [0, 0]}})", "head.pivot"},
      {R"({"gltf": "x.glb", "head": {"node": "H"}, "output": {"width_px": -3}})",
       "output.width_px"},
      {R"({"gltf": "x.glb", "head": {"node": "H"}, "output": {"quality": "ultra"}})",
       "output.quality"},
      {R"({"gltf": "x.glb", "head": {"node": "H", "axes": [[1,0,0],[0,1,0],[0,0,-1]]}})",
       "head.axes"},
      {R"({"gltf": "x.glb", "head": {"node": "H"}, "camera": {"vfov_deg": 500}})",
       "camera.vfov_deg"},
      {R"({"gltf": 3, "head": {"node": "H"}})", "'gltf'"},
      {R"({"gltf": "x.glb", "head": {"node": "H"}, )", "not valid JSON"},
  };
  for (const auto& [text, needle] : cases) {
    WriteText(dir / "s.json", text);
    auto r = LoadSceneConfig(dir / "s.json");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.status().message().find(needle), std::string::npos)
        << text << " -> " << r.status().message();
  }
}

// ---------------------------------------------------------------- glTF reader
TEST(GltfReader, WriteThenReadRoundTrips) {
  TempDir dir;
  TestMesh box = UnitBox();
  MeshToWrite a;
  a.name = "Torso";
  a.positions = box.positions;
  a.normals.assign(box.positions.size(), 0.0f);
  for (size_t i = 0; i < a.normals.size(); i += 3) a.normals[i + 1] = 1.0f;
  a.indices = box.indices;
  MeshToWrite b = a;
  b.name = "Head";
  b.parent = "Torso";
  b.translation = Eigen::Vector3d(0, 2, 0);
  ASSERT_TRUE(WriteGltf(dir / "t.glb", {a, b}, "test").ok());
  auto s = LoadGltf(dir / "t.glb");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->primitives.size(), 2u);
  const int head = s->FindNode("Head");
  ASSERT_GE(head, 0);
  EXPECT_EQ(s->nodes[head].parent, s->FindNode("Torso"));
  EXPECT_TRUE(s->IsUnder(head, s->FindNode("Torso")));
  EXPECT_FALSE(s->IsUnder(s->FindNode("Torso"), head));
  const Primitive& ph = s->primitives[1];
  EXPECT_EQ(ph.positions, box.positions);
  EXPECT_EQ(ph.indices, box.indices);
  EXPECT_DOUBLE_EQ(ph.world(1, 3), 2.0);
}

TEST(GltfReader, StripsAndFansBecomeTriangleLists) {
  TempDir dir;
  TestMesh quad;
  quad.positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
  quad.indices = {0, 1, 2, 3};
  WriteText(dir / "strip.gltf", GltfJson(quad, "Head", 5));
  auto strip = LoadGltf(dir / "strip.gltf");
  ASSERT_TRUE(strip.ok()) << strip.status().ToString();
  EXPECT_EQ(strip->primitives[0].indices, (std::vector<uint32_t>{0, 1, 2, 2, 1, 3}));
  WriteText(dir / "fan.gltf", GltfJson(quad, "Head", 6));
  auto fan = LoadGltf(dir / "fan.gltf");
  ASSERT_TRUE(fan.ok()) << fan.status().ToString();
  EXPECT_EQ(fan->primitives[0].indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  // Normals were missing: computed and unit; vertex 1 is only in the counter-clockwise
  // triangle (0, 1, 2), so it faces +Z.
  EXPECT_NEAR(fan->primitives[0].normals[5], 1.0f, 1e-6);
}

TEST(GltfReader, PointsAreSkippedWithAWarning) {
  TempDir dir;
  TestMesh m = UnitBox();
  std::string json = GltfJson(m, "Head", 0);
  WriteText(dir / "points.gltf", json);
  ScopedLogCapture log;
  auto s = LoadGltf(dir / "points.gltf");
  ASSERT_FALSE(s.ok());  // nothing else to render: an error after the warning
  EXPECT_TRUE(log.Contains(LogLevel::kWarning, "points or lines"));
  EXPECT_NE(s.status().message().find("no triangles"), std::string::npos);
}

TEST(GltfReader, BadInputIsAClearError) {
  TempDir dir;
  TestMesh box = UnitBox();
  struct Case {
    std::string name;
    std::string json;
    std::string needle;
  };
  std::vector<Case> cases;
  {
    TestMesh bad = box;
    bad.indices[5] = 999;
    cases.push_back({"index", GltfJson(bad), "out of range"});
  }
  {
    TestMesh bad = box;
    bad.positions[4] = std::numeric_limits<float>::quiet_NaN();
    cases.push_back({"nan", GltfJson(bad), "non-finite position"});
  }
  {
    TestMesh bad = box;
    bad.positions[7] = std::numeric_limits<float>::infinity();
    cases.push_back({"inf", GltfJson(bad), "non-finite position"});
  }
  cases.push_back(
      {"cycle",
       GltfJson(box, "", 4,
                R"([{"name": "A", "children": [1]}, {"name": "B", "mesh": 0, "children": [0]}])"),
       "cycle"});
  cases.push_back(
      {"shared",
       GltfJson(
           box, "", 4,
           R"([{"name": "A", "children": [1, 2]}, {"name": "B", "children": [2]}, {"mesh": 0}])"),
       "more than one parent"});
  cases.push_back(
      {"child", GltfJson(box, "", 4, R"([{"name": "A", "children": [7]}])"), "does not exist"});
  {
    std::string j = GltfJson(box);
    const size_t at = j.find("data:application");
    j.replace(at, j.find('"', at) - at, "missing.bin");
    cases.push_back({"buffer", j, "missing.bin"});
  }
  {
    std::string j = GltfJson(box);
    j.replace(j.find("\"materials\": [{"), 15,
              "\"images\": [{\"uri\": \"nothere.png\"}], \"textures\": [{\"source\": "
              "0}],\n\"materials\": [{");
    j.replace(j.find("\"metallicFactor\""), 16,
              "\"baseColorTexture\": {\"index\": 0}, \"metallicFactor\"");
    cases.push_back({"image", j, "nothere.png"});
  }
  for (const Case& c : cases) {
    const auto path = dir / (c.name + ".gltf");
    WriteText(path, c.json);
    ScopedLogCapture quiet;
    auto s = LoadGltf(path);
    ASSERT_FALSE(s.ok()) << c.name;
    EXPECT_NE(s.status().message().find(c.needle), std::string::npos)
        << c.name << ": " << s.status().message();
    EXPECT_NE(s.status().message().find(c.name + ".gltf"), std::string::npos)
        << s.status().message();
  }
}

TEST(GltfReader, SparseAccessorsAreDensified) {
  TempDir dir;
  // A triangle whose third vertex is moved by a sparse substitution.
  std::vector<uint8_t> buf;
  Append(buf, std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
  Append(buf, std::vector<uint16_t>{2, 0});  // sparse index (padded to 4 bytes)
  Append(buf, std::vector<float>{0, 3, 0});  // sparse value
  const std::string json =
      std::string(R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "Head", "mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
      "min": [0, 0, 0], "max": [1, 3, 0],
      "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                 "values": {"bufferView": 2}}}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 2},
                    {"buffer": 0, "byteOffset": 40, "byteLength": 12}],
    "buffers": [{"byteLength": 52, "uri": "data:application/octet-stream;base64,)") +
      Base64(buf) + "\"}]}";
  WriteText(dir / "sparse.gltf", json);
  auto s = LoadGltf(dir / "sparse.gltf");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FLOAT_EQ(s->primitives[0].positions[7], 3.0f);
  EXPECT_FLOAT_EQ(s->primitives[0].positions[3], 1.0f);
}

// ---------------------------------------------------------------- tracer, analytic
// A sphere of radius r at distance D covers a disc of radius r / sqrt(D^2 - r^2) on the
// image plane at unit distance; in pixels, its area is pi * rho^2 / (2 tan(fov/2) / H)^2.
// An 8x8 checkerboard of black and white texels (data values code / 255).
Texture Checkerboard8() {
  Texture t;
  t.width = t.height = 8;
  t.codes8.resize(8 * 8 * 4);
  for (int i = 0; i < 64; ++i) {
    const uint8_t c = ((i % 8) + (i / 8)) % 2 ? 255 : 0;
    for (int k = 0; k < 3; ++k) t.codes8[i * 4 + k] = c;
    t.codes8[i * 4 + 3] = 255;
  }
  for (int c = 0; c < 256; ++c) t.color_of_code.push_back(c / 255.0f);
  t.alpha_of_code = t.color_of_code;
  return t;
}

TEST(Textures, MipLevelsFilterMinifiedLookups) {
  Texture t = Checkerboard8();
  BuildMipLevels(&t);
  ASSERT_EQ(t.mips.size(), 3u);  // 4x4, 2x2, 1x1
  EXPECT_EQ(t.mips[0].width, 4);
  EXPECT_EQ(t.mips[2].width, 1);
  // Magnified (lod <= 0): level 0's bilinear lookup, unchanged: a texel centre reads it.
  const TexelFootprint f0 = Footprint(t, 1.5f / 8, 0.5f / 8, 0.0f);
  EXPECT_EQ(SampleRgb(t, f0).x(), 1.0f);
  EXPECT_EQ(SampleRgb(t, Footprint(t, 0.5f / 8, 0.5f / 8, -2.0f)).x(), 0.0f);
  // Every level below averages the checkerboard to grey (the nearest code to 0.5).
  for (const float lod : {1.0f, 1.5f, 2.0f, 3.0f, 7.0f}) {
    const TexelFootprint f = Footprint(t, 0.3f, 0.6f, lod);
    float wsum = 0;
    for (int k = 0; k < f.count; ++k) wsum += f.weight[k];
    EXPECT_NEAR(wsum, 1.0f, 1e-6f) << lod;
    EXPECT_EQ(f.count, lod == std::floor(lod) ? 4 : 8) << lod;
    EXPECT_NEAR(SampleRgb(t, f).x(), 0.5f, 0.51f / 255) << lod;  // 127 or 128
  }
  // Between level 0 and 1 the lookup blends a texel's value with grey.
  EXPECT_NEAR(SampleRgb(t, Footprint(t, 1.5f / 8, 0.5f / 8, 0.5f)).x(), 0.75f, 1.0f / 255);
  // A sampler without mipmaps (minFilter LINEAR) keeps level 0 at any lod.
  Texture plain = Checkerboard8();
  plain.mipmaps = false;
  BuildMipLevels(&plain);
  EXPECT_TRUE(plain.mips.empty());
  EXPECT_EQ(SampleRgb(plain, Footprint(plain, 1.5f / 8, 0.5f / 8, 3.0f)).x(), 1.0f);
}

TEST(Textures, MipLevelIsTheFootprintsSideInTexels) {
  // 1 cm pixels on a surface mapped 1 uv per metre in a 1024^2 map: 10.24 texels a side.
  EXPECT_NEAR(MipLevel(0.01f, 1.0f, 1.0f, 1024, 1024), std::log2(10.24f), 1e-5f);
  // Seen at cosine 1/4 the footprint's area grows 4x, its side 2x: one level more.
  EXPECT_NEAR(MipLevel(0.01f, 0.25f, 1.0f, 1024, 1024), std::log2(10.24f) + 1, 1e-5f);
  // Grazing views are clamped at 1/16 (two levels), magnified lookups are level 0.
  EXPECT_NEAR(MipLevel(0.01f, 1e-4f, 1.0f, 1024, 1024), std::log2(10.24f) + 2, 1e-5f);
  EXPECT_EQ(MipLevel(0.0005f, 1.0f, 1.0f, 1024, 1024), 0.0f);
}

TEST(Tracer, SphereCoverageMatchesProjectedArea) {
  TempDir dir;
  const double r = 0.5, d = 3.0, fov = 30.0;
  const int w = 200, h = 200;
  WriteText(dir / "s.gltf", GltfJson(Sphere(static_cast<float>(r), 256)));
  WriteText(dir / "s.json", ConfigJson("s.gltf", "Head", d, fov, w, h));
  const double rho = r / std::sqrt(d * d - r * r);
  const double px = 2 * std::tan(DegToRad(fov) / 2) / h;
  const double expected = kPi * rho * rho / (px * px);
  // Default quality (refined edges), then draft (one sample per pixel: the coverage is a
  // count of pixel centres inside the disc, still within 1 %).
  for (const Quality q : {Quality::kDefault, Quality::kDraft}) {
    RenderOptions o;
    o.quality = q;
    auto rr = MakeRenderer(dir / "s.json", o);
    ASSERT_TRUE(rr);
    RenderLayers layers;
    ASSERT_TRUE(rr->RenderWithLayers(Vec3::Zero(), &layers).ok());
    double covered = 0, refined = 0;
    for (float c : layers.coverage) covered += c;
    for (uint8_t f : layers.refined) refined += f;
    EXPECT_NEAR(covered / expected, 1.0, 0.01)
        << covered << " vs " << expected << " at quality " << static_cast<int>(q);
    // Draft coverage is all 0 or 1 (nothing refined); default refines the silhouette.
    if (q == Quality::kDraft) {
      EXPECT_EQ(refined, 0);
    } else {
      EXPECT_GT(refined, 0);
    }
  }
}

TEST(Tracer, UnitBoxCoversTheExpectedPixels) {
  TempDir dir;
  const double d = 5.0, fov = 30.0;
  const int w = 160, h = 120;
  WriteText(dir / "b.gltf", GltfJson(UnitBox()));
  WriteText(dir / "b.json", ConfigJson("b.gltf", "Head", d, fov, w, h, "draft"));
  auto rr = MakeRenderer(dir / "b.json");
  ASSERT_TRUE(rr);
  RenderLayers layers;
  ASSERT_TRUE(rr->RenderWithLayers(Vec3::Zero(), &layers).ok());
  // The front face (z = 0.5) spans +-0.5 at distance 4.5: half-size in pixels.
  const double half_px = 0.5 / 4.5 / (2 * std::tan(DegToRad(fov) / 2) / h);
  const double cx = w / 2.0, cy = h / 2.0;
  int wrong = 0, inside = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double dx = std::abs(x + 0.5 - cx), dy = std::abs(y + 0.5 - cy);
      const bool hit = layers.coverage[y * w + x] > 0.5f;
      if (dx < half_px - 0.5 && dy < half_px - 0.5) {
        ++inside;
        wrong += !hit;
      } else if (dx > half_px + 0.5 || dy > half_px + 0.5) {
        wrong += hit;
      }
    }
  EXPECT_GT(inside, 1000);
  EXPECT_EQ(wrong, 0);
  // Hit distance at the centre is exactly 4.5.
  EXPECT_NEAR(layers.depth[(h / 2) * w + w / 2], 4.5, 1e-4);
}

TEST(Tracer, NormalsFollowTheRotation) {
  TempDir dir;
  WriteText(dir / "b.gltf", GltfJson(UnitBox()));
  WriteText(dir / "b.json", ConfigJson("b.gltf", "Head", 5.0, 30.0, 64, 64, "draft"));
  auto rr = MakeRenderer(dir / "b.json");
  ASSERT_TRUE(rr);
  for (const Vec3& rv :
       {Vec3(0, DegToRad(30), 0), Vec3(DegToRad(-25), 0, 0), Vec3(0.2, -0.3, 0.1)}) {
    RenderLayers layers;
    ASSERT_TRUE(rr->RenderWithLayers(rv, &layers).ok());
    const Mat3 rot = MatrixFromRotVec(rv);
    // The centre ray hits the face whose rotated normal points most towards the camera.
    Vec3 best(0, 0, 0);
    for (const Vec3& n : {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0),
                          Vec3(0, 0, 1), Vec3(0, 0, -1)}) {
      if ((rot * n).z() > best.z()) best = rot * n;
    }
    const float* nrm = &layers.normal[(32 * 64 + 32) * 3];
    EXPECT_NEAR(nrm[0], best.x(), 1e-4) << rv.transpose();
    EXPECT_NEAR(nrm[1], best.y(), 1e-4) << rv.transpose();
    EXPECT_NEAR(nrm[2], best.z(), 1e-4) << rv.transpose();
    EXPECT_EQ(layers.is_head[32 * 64 + 32], 1);
  }
}

// Yaw to the subject's left (+Y rotation: the face, +Z, turns towards +X, which a camera in
// front sees on the image's right) moves the nose tip right by the amount the pivot predicts.
TEST(Tracer, YawToTheSubjectsLeftMovesTheFaceRight) {
  const auto cfg_path = SourceDir() / "scenes" / "default.json";
  auto config = LoadSceneConfig(cfg_path);
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  o.quality = Quality::kDraft;
  auto rr = Renderer::Create(*config, o);
  ASSERT_TRUE(rr.ok()) << rr.status().ToString();
  auto nearest = [&](const Vec3& pose, double* cx, double* head_cx) {
    RenderLayers layers;
    ASSERT_TRUE((*rr)->RenderWithLayers(pose, &layers).ok());
    float best = 1e30f;
    double sx = 0, n = 0;
    for (int y = 0; y < o.height_px; ++y)
      for (int x = 0; x < o.width_px; ++x) {
        const int p = y * o.width_px + x;
        if (!layers.is_head[p]) continue;
        sx += x;
        ++n;
        if (layers.depth[p] < best) {
          best = layers.depth[p];
          *cx = x;
        }
      }
    *head_cx = sx / n;
  };
  double nose0, nose_l, nose_r, c0, cl, cr;
  nearest(Vec3::Zero(), &nose0, &c0);
  nearest(Vec3(0, DegToRad(20), 0), &nose_l, &cl);
  nearest(Vec3(0, DegToRad(-20), 0), &nose_r, &cr);
  EXPECT_NEAR(nose0, o.width_px / 2.0, 2.0);
  // The nose tip (about 0.135 m in front of the pivot axis) moves by 0.135 sin 20 deg.
  const double m_per_px = 2 * 1.55 * std::tan(DegToRad(config->camera.vfov_deg) / 2) / o.height_px;
  const double expected_px = 0.135 * std::sin(DegToRad(20)) / m_per_px;
  EXPECT_GT(nose_l - nose0, 0.6 * expected_px);
  EXPECT_LT(nose_l - nose0, 1.4 * expected_px);
  EXPECT_LT(nose_r - nose0, -0.6 * expected_px);
  EXPECT_GT(cl, c0);  // the head's silhouette centroid follows
  EXPECT_LT(cr, c0);
}

// ---------------------------------------------------------------- determinism and speed paths
TEST(Tracer, SameImageOnOneAndTwoThreads) {
  const auto cfg = SourceDir() / "scenes" / "default.json";
  RenderOptions o;
  o.width_px = 200;
  o.height_px = 225;
  o.threads = 1;
  auto one = MakeRenderer(cfg, o);
  o.threads = 2;
  auto two = MakeRenderer(cfg, o);
  ASSERT_TRUE(one && two);
  for (const Vec3& pose : {Vec3(0.1, 0.3, -0.05), Vec3(-0.2, -0.1, 0.15)}) {
    ImageU8 a, b;
    ASSERT_TRUE(one->Render(pose, &a).ok());
    ASSERT_TRUE(two->Render(pose, &b).ok());
    EXPECT_TRUE(a.data == b.data) << "pose " << pose.transpose();
    // Rendering the same pose again gives the same image too.
    ImageU8 c;
    ASSERT_TRUE(two->Render(pose, &c).ok());
    EXPECT_TRUE(b.data == c.data);
  }
  EXPECT_GT(two->last_stats().refined_pixels, 0);
  EXPECT_GT(two->last_stats().shadow_rays, 0);
}

// A renderer's thread count is its own: Embree, asked for N threads, would cap the whole
// process's TBB at N (tbb::global_control), so a threads=1 renderer used to serialise every
// other renderer and the caller. Renderers of one thread each, run at the same time on two
// threads, and one of the caller's arena (threads = 0) give the same image.
TEST(Tracer, ThreadCountBindsOnlyItsRenderer) {
  const auto cfg = SourceDir() / "scenes" / "default.json";
  const size_t before =
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  o.threads = 1;
  auto a = MakeRenderer(cfg, o);
  auto b = MakeRenderer(cfg, o);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism),
            before);
  o.threads = 0;
  auto c = MakeRenderer(cfg, o);
  ASSERT_TRUE(c);
  const Vec3 pose(0.1, 0.3, -0.05);
  ImageU8 ia, ib, ic;
  std::thread ta([&] { EXPECT_TRUE(a->Render(pose, &ia).ok()); });
  std::thread tb([&] { EXPECT_TRUE(b->Render(pose, &ib).ok()); });
  ta.join();
  tb.join();
  tbb::task_arena one(1);
  one.execute([&] { EXPECT_TRUE(c->Render(pose, &ic).ok()); });
  EXPECT_TRUE(ia.data == ib.data);
  EXPECT_TRUE(ia.data == ic.data);
  EXPECT_GT(a->last_stats().shadow_rays, 0);
}

// Incremental frames take most pixels from a render without the head; every frame must
// still equal a full trace of the same pose, bit for bit, whatever came before it: a
// sequence with large jumps (so blocks are restored from the cache), at every quality.
TEST(Tracer, IncrementalFramesEqualFullFrames) {
  const auto cfg = SourceDir() / "scenes" / "default.json";
  for (Quality q : {Quality::kDraft, Quality::kDefault, Quality::kHigh}) {
    RenderOptions o;
    o.width_px = 160;
    o.height_px = 180;
    o.threads = 2;
    o.quality = q;
    auto inc = MakeRenderer(cfg, o);
    o.incremental = false;
    auto full = MakeRenderer(cfg, o);
    ASSERT_TRUE(inc && full);
    const Vec3 poses[] = {Vec3(0, 0, 0),         Vec3(0.1, 0.35, -0.05), Vec3(-0.3, -0.4, 0.2),
                          Vec3(0.05, 0.38, 0.3), Vec3(0.35, -0.2, -0.3), Vec3(0.0, -0.5, 0.0)};
    int64_t traced = 0, total = 0;
    for (const Vec3& pose : poses) {
      RenderLayers a, b;
      ASSERT_TRUE(inc->RenderWithLayers(pose, &a).ok());
      traced += inc->last_stats().traced_blocks;
      total += inc->last_stats().total_blocks;
      ASSERT_TRUE(full->RenderWithLayers(pose, &b).ok());
      EXPECT_EQ(full->last_stats().traced_blocks, full->last_stats().total_blocks);
      size_t diff = 0, first = 0;
      for (size_t i = 0; i < a.color.data.size(); ++i) {
        if (a.color.data[i] != b.color.data[i] && diff++ == 0) first = i;
      }
      EXPECT_EQ(diff, 0u) << QualityName(q) << " pose " << pose.transpose() << ": first at pixel "
                          << first / 3 % o.width_px << "," << first / 3 / o.width_px;
      EXPECT_TRUE(a.coverage == b.coverage && a.depth == b.depth && a.is_head == b.is_head &&
                  a.refined == b.refined);
      ImageU8 ia, ib;
      ASSERT_TRUE(inc->Render(pose, &ia).ok());
      ASSERT_TRUE(full->Render(pose, &ib).ok());
      EXPECT_TRUE(ia.data == ib.data) << QualityName(q) << " pose " << pose.transpose();
    }
    // And it is a saving: well under the whole image is traced.
    EXPECT_LT(traced, total * 6 / 10) << QualityName(q);
  }
}

// Incremental frames trace a primary block against the head alone, up to the static hit the
// cache holds. Where the head touches a static surface (as a neck meets a torso) the two are
// at the same distance and only a full trace knows which it reports; here a head box sits
// exactly on a static copy of itself, so every ray to its front face is such a tie, and the
// frames must still equal full frames (object ids, depths, colours).
TEST(Tracer, IncrementalFramesEqualFullFramesWhereSurfacesTouch) {
  TempDir dir;
  const std::string nodes =
      "[{\"name\": \"Root\", \"children\": [1, 2]}, {\"name\": \"Head\", \"mesh\": 0}, "
      "{\"name\": \"Wall\", \"mesh\": 0}]";
  WriteText(dir / "t.gltf", GltfJson(UnitBox(), "", 4, nodes));
  const std::string light =
      "[{\"direction_to_light\": [0.3, 0.5, 1], \"intensity\": 2, \"angular_radius_deg\": 6, "
      "\"shadows\": true}]";
  for (const char* quality : {"draft", "default"}) {
    WriteText(dir / "t.json",
              ConfigJson("t.gltf", "Head", 5.0, 30.0, 96, 96, quality, "[0, 0, 0]", light));
    RenderOptions o;
    o.threads = 2;
    auto inc = MakeRenderer(dir / "t.json", o);
    o.incremental = false;
    auto full = MakeRenderer(dir / "t.json", o);
    ASSERT_TRUE(inc && full);
    // At rest the boxes coincide; rolled, the head's front face stays in the wall's plane.
    for (const Vec3& pose : {Vec3(0, 0, 0), Vec3(0, 0, 0.3), Vec3(0.2, 0, 0), Vec3(0, 0, -0.5)}) {
      RenderLayers a, b;
      ASSERT_TRUE(inc->RenderWithLayers(pose, &a).ok());
      ASSERT_TRUE(full->RenderWithLayers(pose, &b).ok());
      EXPECT_TRUE(a.is_head == b.is_head) << quality << " pose " << pose.transpose();
      EXPECT_TRUE(a.depth == b.depth) << quality << " pose " << pose.transpose();
      EXPECT_TRUE(a.color.data == b.color.data) << quality << " pose " << pose.transpose();
    }
    // The test means something only if the full trace reports the static box at some ties.
    RenderLayers rest;
    ASSERT_TRUE(full->RenderWithLayers(Vec3::Zero(), &rest).ok());
    size_t wall_px = 0;
    for (size_t i = 0; i < rest.is_head.size(); ++i)
      wall_px += rest.coverage[i] > 0 && !rest.is_head[i];
    EXPECT_GT(wall_px, 40u) << quality;
  }
}

// The checkerboard of shadow rays (odd pixels take their four agreeing neighbours'
// visibility, and the head's pixels with odd x and odd y their four agreeing diagonal
// neighbours') is an approximation: against tracing every pixel's ray it must save more
// than half the rays (not three quarters: where neighbours disagree the ray is traced) and
// change almost nothing, incremental or not.
TEST(Tracer, CheckerboardShadowsMatchEveryRayTraced) {
  const auto cfg = SourceDir() / "scenes" / "default.json";
  RenderOptions o;
  o.width_px = 320;
  o.height_px = 360;
  o.threads = 2;
  o.quality = Quality::kDefault;
  auto board = MakeRenderer(cfg, o);
  o.checkerboard_shadows = false;
  auto every = MakeRenderer(cfg, o);
  ASSERT_TRUE(board && every);
  for (const Vec3& pose : {Vec3(0, 0, 0), Vec3(0.1, 0.35, -0.05), Vec3(-0.25, -0.3, 0.15)}) {
    RenderLayers a, b;
    ASSERT_TRUE(board->RenderWithLayers(pose, &a).ok());
    const int64_t rays_board = board->last_stats().shadow_rays;
    ASSERT_TRUE(every->RenderWithLayers(pose, &b).ok());
    const int64_t rays_every = every->last_stats().shadow_rays;
    EXPECT_LT(rays_board, rays_every / 2) << pose.transpose();
    EXPECT_GT(rays_board, rays_every / 4) << pose.transpose();
    ImageU8 ia, ib;
    ASSERT_TRUE(board->Render(pose, &ia).ok());
    ASSERT_TRUE(every->Render(pose, &ib).ok());
    int64_t differ = 0, worst = 0;
    for (size_t i = 0; i < ia.data.size(); ++i) {
      const int d = std::abs(int(ia.data[i]) - int(ib.data[i]));
      differ += d > 0;
      worst = std::max<int64_t>(worst, d);
    }
    const int64_t px = int64_t(o.width_px) * o.height_px;
    EXPECT_LT(differ, px / 1000) << pose.transpose();  // fewer than 0.1 % of the values
    EXPECT_LE(worst, 8) << pose.transpose();
  }
}

TEST(Tracer, PrimaryOnlyCountsTheSameHitsAsTheLayers) {
  TempDir dir;
  WriteText(dir / "b.gltf", GltfJson(UnitBox()));
  WriteText(dir / "b.json", ConfigJson("b.gltf", "Head", 5.0, 30.0, 90, 70, "draft"));
  auto rr = MakeRenderer(dir / "b.json");
  ASSERT_TRUE(rr);
  int64_t hits = -1;
  ASSERT_TRUE(rr->TracePrimaryOnly(Vec3(0, 0.3, 0), &hits).ok());
  RenderLayers layers;
  ASSERT_TRUE(rr->RenderWithLayers(Vec3(0, 0.3, 0), &layers).ok());
  int64_t covered = 0;
  for (float c : layers.coverage) covered += c > 0.5f;
  EXPECT_EQ(hits, covered);
}

// ---------------------------------------------------------------- bad input
TEST(Renderer, MissingHeadNodeNamesTheNodesThatExist) {
  TempDir dir;
  WriteText(dir / "b.gltf", GltfJson(UnitBox(), "Cube"));
  WriteText(dir / "b.json", ConfigJson("b.gltf", "Head", 5.0, 30.0, 32, 32));
  auto config = LoadSceneConfig(dir / "b.json");
  ASSERT_TRUE(config.ok());
  auto r = Renderer::Create(*config, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("'Head'"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("'Cube'"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("b.json"), std::string::npos) << r.status().message();
}

TEST(Renderer, NonFinitePoseIsAnErrorAndLeavesTheImage) {
  TempDir dir;
  WriteText(dir / "b.gltf", GltfJson(UnitBox()));
  WriteText(dir / "b.json", ConfigJson("b.gltf", "Head", 5.0, 30.0, 32, 32));
  auto rr = MakeRenderer(dir / "b.json");
  ASSERT_TRUE(rr);
  ImageU8 img(2, 2, 7);
  EXPECT_FALSE(rr->Render(Vec3(0, std::nan(""), 0), &img).ok());
  EXPECT_EQ(img.width, 2);
  EXPECT_EQ(img.data[0], 7);
}

TEST(Renderer, MissingModelFileIsNotFound) {
  TempDir dir;
  WriteText(dir / "b.json", ConfigJson("nothere.glb", "Head", 5.0, 30.0, 32, 32));
  auto config = LoadSceneConfig(dir / "b.json");
  ASSERT_TRUE(config.ok());
  auto r = Renderer::Create(*config, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("nothere.glb"), std::string::npos) << r.status().message();
}

// ---------------------------------------------------------------- compositing and files
TEST(Compose, SideBySidePlacesBothImages) {
  ImageU8 a(3, 2, 10), b(4, 2, 200);
  ImageU8 s = SideBySide(a, b);
  EXPECT_EQ(s.width, 7);
  EXPECT_EQ(s.height, 2);
  EXPECT_EQ(s.at(2, 1)[0], 10);
  EXPECT_EQ(s.at(3, 0)[2], 200);
}

TEST(Compose, LabelsDrawInsideTheirBoxOnly) {
  ImageU8 img(100, 40, 0);
  LabelStyle st;
  st.scale = 2;
  DrawLabel(img, "A-1", 10, 5, st);
  const int w = LabelWidthPx("A-1", st), h = LabelHeightPx(st);
  EXPECT_EQ(w, 3 * 12 - 2);
  int lit = 0, outside = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      if (img.at(x, y)[0] != 255) continue;
      ++lit;
      outside += x < 10 || x >= 10 + w || y < 5 || y >= 5 + h;
    }
  EXPECT_GT(lit, 40);
  EXPECT_EQ(outside, 0);
  DrawLabel(img, "CLIPPED TEXT", 90, 35, st);  // must not write out of bounds (ASan)
}

TEST(ImageIo, PngRoundTripIsExactAndAtomic) {
  TempDir dir;
  ImageU8 img(5, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<uint8_t>(i * 17);
  ASSERT_TRUE(WriteImage(dir / "x.png", img).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "x.png.part"));
  auto back = ReadImage(dir / "x.png");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->data, img.data);
  EXPECT_FALSE(WriteImage(dir / "nofolder" / "x.unknownext", img).ok());
}

}  // namespace
}  // namespace headwarp::render
