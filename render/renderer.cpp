// The Embree tracer. Layout of the work per frame (see renderer.h for the stages):
//   - two instanced scenes: the static parts (identity) and the head (rigid transform per
//     frame); each mesh's BVH is built once in Create(), a frame only re-commits the top scene;
//   - fixed 32x32 tiles over TBB in a task arena of `threads`; 4x4 pixel blocks are traced as
//     16-wide packets (rtcIntersect16) and their shadow rays as 16-wide occlusion packets;
//   - every per-pixel value depends only on that pixel's fixed samples, so the image is the
//     same for any thread count.
#include "render/renderer.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "core/log.h"
#include "render/gltf_scene.h"

namespace headwarp::render {
namespace {

using V3 = Eigen::Vector3f;
constexpr int kTile = 32;
constexpr uint32_t kMissKey = 0xFFFFFFFFu;
constexpr float kInf = std::numeric_limits<float>::infinity();

// Lane i of a 16-wide packet: a fresh primary ray from org along dir, no hit yet.
void SetPacketLane(RTCRayHit16& rh, int i, const float org[3], const float dir[3]) {
  rh.ray.org_x[i] = org[0];
  rh.ray.org_y[i] = org[1];
  rh.ray.org_z[i] = org[2];
  rh.ray.dir_x[i] = dir[0];
  rh.ray.dir_y[i] = dir[1];
  rh.ray.dir_z[i] = dir[2];
  rh.ray.tnear[i] = 0;
  rh.ray.tfar[i] = kInf;
  rh.ray.time[i] = 0;
  rh.ray.mask[i] = 0xFFFFFFFFu;
  rh.ray.id[i] = static_cast<unsigned>(i);
  rh.ray.flags[i] = 0;
  rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
}

// Sub-pixel offsets of the refinement samples: the R2 low-discrepancy sequence (a fixed,
// well-spread pattern; the pixel centre is sample 0 of pass 1).
std::array<float, 2> SubpixelOffset(int k) {
  const double a1 = 0.7548776662466927, a2 = 0.5698402909980532;
  double x = 0.5 + a1 * (k + 1), y = 0.5 + a2 * (k + 1);
  x -= std::floor(x);
  y -= std::floor(y);
  return {static_cast<float>(x), static_cast<float>(y)};
}

// Flush denormals to zero on this thread while alive (FTZ/DAZ); restores the previous mode.
class ScopedFtzDaz {
 public:
  ScopedFtzDaz() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }
  ~ScopedFtzDaz() { _mm_setcsr(saved_); }

 private:
  unsigned int saved_;
};

struct GeomData {
  int primitive = -1;
  bool head = false;
  std::vector<float> normals;  // world (rest pose), unit
  std::vector<float> uvs;
  std::vector<uint32_t> indices;
  int material = -1;
};

struct ShadeMaterial {
  V3 base{0.8f, 0.8f, 0.8f};
  int texture = -1;
  float roughness = 0.6f;
  float metallic = 0.0f;
};

struct Light {
  V3 dir;       // towards the light, unit
  V3 radiance;  // colour * intensity
  bool shadows = false;
  float tan_radius = 0;
  V3 t1, t2;  // basis perpendicular to dir
};

struct QualitySettings {
  int extra_samples = 0;
  float edge_threshold = 1.0f;  // on approximately perceptual (sqrt) values
};

QualitySettings SettingsFor(Quality q) {
  switch (q) {
    case Quality::kDraft:
      return {0, 1.0f};
    case Quality::kDefault:
      return {8, 0.045f};
    case Quality::kHigh:
      return {24, 0.02f};
  }
  return {8, 0.045f};
}

// Highlights roll off smoothly above 0.8 instead of clipping (identity below).
float Shoulder(float v) {
  return v < 0.8f ? v : 0.8f + 0.2f * (1.0f - std::exp(-(v - 0.8f) / 0.2f));
}

// Linear [0, 4] -> shoulder -> sRGB 8-bit by a fine table (deterministic, within one code
// value of the direct formula); the steep toe near black is evaluated exactly.
struct SrgbEncoder {
  static constexpr int kSize = 65536;
  static constexpr float kMax = 4.0f;
  std::vector<uint8_t> code;
  SrgbEncoder() : code(kSize + 1) {
    for (int i = 0; i <= kSize; ++i) {
      code[i] =
          static_cast<uint8_t>(std::lround(LinearToSrgb(Shoulder(kMax * i / kSize)) * 255.0f));
    }
  }
  uint8_t operator()(float v) const {
    if (!(v > 0.0f)) return 0;
    if (v >= kMax) return code[kSize];
    if (v < 0.002f) return static_cast<uint8_t>(std::lround(LinearToSrgb(v) * 255.0f));
    return code[static_cast<int>(v * (kSize / kMax) + 0.5f)];
  }
};

void EmbreeError(void*, RTCError code, const char* message) {
  LogWarning(std::string("embree error ") + std::to_string(static_cast<int>(code)) + ": " +
             (message ? message : ""));
}

}  // namespace

struct Renderer::Impl {
  SceneConfig config;
  int width = 0, height = 0, threads = 1;
  Quality quality = Quality::kDefault;
  QualitySettings qs;
  LoadedScene scene;
  std::vector<ShadeMaterial> materials;
  std::vector<Light> lights;
  V3 sky, ground;
  std::vector<V3> background_rows;  // linear, per row
  Eigen::Vector3d pivot;
  float scene_scale = 1;
  float shadow_eps = 1e-4f;

  RTCDevice device = nullptr;
  RTCScene static_scene = nullptr, head_scene = nullptr, top = nullptr;
  RTCGeometry head_instance = nullptr;
  unsigned static_inst_id = RTC_INVALID_GEOMETRY_ID, head_inst_id = RTC_INVALID_GEOMETRY_ID;
  std::vector<GeomData> static_geoms, head_geoms;
  int64_t triangles = 0;

  // Camera.
  V3 cam_pos, cam_fwd, cam_right, cam_up;
  float tan_half_h = 0, tan_half_v = 0;

  // Bounds for culling: rays through pixels outside the projection of both boxes hit nothing.
  Eigen::AlignedBox3d static_bounds, head_bounds;
  bool cull = false;
  float cull_x0 = 0, cull_x1 = 0, cull_y0 = 0, cull_y1 = 0;  // pixel rectangle that may hit

  // Frame state.
  Eigen::Matrix3f head_rot = Eigen::Matrix3f::Identity();
  std::vector<float> color;     // linear rgb
  std::vector<uint32_t> key;    // object key per pixel centre
  std::vector<float> depth;     // pixel-centre hit distance
  std::vector<float> normal;    // world normal at the centre
  std::vector<float> coverage;  // hit fraction
  std::vector<uint8_t> head_flag, refined;
  std::vector<uint8_t> flags;
  std::vector<float> key_light;  // direct term of the soft-shadowed light if unshadowed
  std::vector<float> vis, vis_tmp, vis_blur;
  std::vector<float> luma;  // sqrt of luminance after pass 1: the edge test's measure
  int soft_light = -1;      // index of the light whose shadow is softened, or -1
  int soft_radius_px = 0;
  std::unique_ptr<tbb::task_arena> arena;
  SrgbEncoder encoder;
  RenderStats stats;
  std::atomic<int64_t> shadow_rays{0}, refined_pixels{0};

  ~Impl() {
    if (head_instance) rtcReleaseGeometry(head_instance);
    if (top) rtcReleaseScene(top);
    if (head_scene) rtcReleaseScene(head_scene);
    if (static_scene) rtcReleaseScene(static_scene);
    if (device) rtcReleaseDevice(device);
  }

  Status Build();
  void SetPose(const Vec3& r);
  void PixelRay(float px, float py, float* org, float* dir) const {
    const float sx = (2.0f * px / width - 1.0f) * tan_half_h;
    const float sy = (1.0f - 2.0f * py / height) * tan_half_v;
    V3 d = cam_fwd + sx * cam_right + sy * cam_up;
    d.normalize();
    org[0] = cam_pos.x();
    org[1] = cam_pos.y();
    org[2] = cam_pos.z();
    dir[0] = d.x();
    dir[1] = d.y();
    dir[2] = d.z();
  }

  // A packet of up to 16 samples at image positions `px`, `py`; writes colour and hit
  // information per sample.
  struct SampleOut {
    V3 color;      // everything except the soft-shadowed light's direct term
    V3 key_light;  // that light's direct term if unshadowed
    float vis;     // its visibility (0 or 1; 1 when not traced)
    uint32_t key;
    float depth;
    V3 normal;
    bool head;
  };
  // `vis_in[i]` >= 0 gives the soft-shadowed light's visibility for lane i (no shadow ray)
  // when the lane hits object `key_in[i]`.
  void TracePacket(int n, const float* px, const float* py, const float* vis_in,
                   const uint32_t* key_in, SampleOut* out);
  void BlurVisibility();
  V3 SampleTexture(const Texture& t, float u, float v) const;
  void RenderTile(int tile, bool refine_pass);
  void RenderFrame();
  void Encode(ImageU8* out);
};

Status Renderer::Impl::Build() {
  device = rtcNewDevice(("threads=" + std::to_string(threads)).c_str());
  if (!device)
    return Internal("embree: rtcNewDevice failed (error " +
                    std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(device, EmbreeError, nullptr);

  // "*" makes the whole scene the moving part (generic models, tests).
  const bool all_move = config.head_node == "*";
  const int head = all_move ? -1 : scene.FindNode(config.head_node);
  if (head < 0 && !all_move) {
    std::string names;
    for (const Node& n : scene.nodes) {
      if (!n.name.empty()) names += (names.empty() ? "" : ", ") + ("'" + n.name + "'");
    }
    return NotFound(
        config.config_path.string(),
        "head.node '" + config.head_node + "' is not a node of " + scene.path.string(),
        "use one of its node names: " + (names.empty() ? std::string("(none named)") : names));
  }

  // Materials (+ the scene config's overrides and attached texture).
  int attached = -1;
  if (config.base_color_texture) {
    HW_ASSIGN_OR_RETURN(Texture t, LoadTextureFile(*config.base_color_texture));
    if (config.base_color_texture_flip_v) {
      for (int y = 0; y < t.height / 2; ++y) {
        std::swap_ranges(t.rgb.begin() + size_t(y) * t.width * 3,
                         t.rgb.begin() + size_t(y + 1) * t.width * 3,
                         t.rgb.begin() + size_t(t.height - 1 - y) * t.width * 3);
      }
    }
    attached = static_cast<int>(scene.textures.size());
    scene.textures.push_back(std::move(t));
  }
  materials.resize(scene.materials.size() + 1);  // the last is the default material
  for (size_t m = 0; m <= scene.materials.size(); ++m) {
    ShadeMaterial& sm = materials[m];
    if (m < scene.materials.size()) {
      const Material& src = scene.materials[m];
      sm.base = src.base_color.head<3>();
      sm.texture = src.base_color_texture;
      sm.roughness = std::clamp(src.roughness, 0.05f, 1.0f);
      sm.metallic = std::clamp(src.metallic, 0.0f, 1.0f);
    }
    if (config.base_color_override) {
      sm.base = V3(float((*config.base_color_override)[0]), float((*config.base_color_override)[1]),
                   float((*config.base_color_override)[2]));
    }
    if (config.roughness_override >= 0)
      sm.roughness = std::max(0.05f, float(config.roughness_override));
    if (sm.texture < 0 && attached >= 0) sm.texture = attached;
  }

  static_scene = rtcNewScene(device);
  head_scene = rtcNewScene(device);
  rtcSetSceneBuildQuality(static_scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneBuildQuality(head_scene, RTC_BUILD_QUALITY_HIGH);
  // Watertight traversal: no primary ray slips between two triangles of a closed mesh.
  rtcSetSceneFlags(static_scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneFlags(head_scene, RTC_SCENE_FLAG_ROBUST);
  Eigen::AlignedBox3d head_box, all_box;
  for (size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const Primitive& p = scene.primitives[pi];
    const bool is_head = all_move || scene.IsUnder(p.node, head);
    const Eigen::Matrix3d lin = p.world.block<3, 3>(0, 0);
    const Eigen::Matrix3d nrm_m = lin.inverse().transpose();
    if (!nrm_m.allFinite())
      return InvalidInput(scene.path.string(), "a node's transform is singular (zero scale)");
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), p.num_vertices()));
    auto* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), p.num_triangles()));
    if (!v || !ix) {
      rtcReleaseGeometry(g);
      return Internal("embree: cannot allocate geometry buffers");
    }
    GeomData gd;
    gd.primitive = static_cast<int>(pi);
    gd.head = is_head;
    gd.normals.resize(p.normals.size());
    for (size_t i = 0; i < p.num_vertices(); ++i) {
      const Eigen::Vector4d x(p.positions[i * 3], p.positions[i * 3 + 1], p.positions[i * 3 + 2],
                              1.0);
      const Eigen::Vector3d w = (p.world * x).head<3>();
      for (int c = 0; c < 3; ++c) v[i * 3 + c] = static_cast<float>(w[c]);
      all_box.extend(w);
      if (is_head) head_box.extend(w);
      (is_head ? head_bounds : static_bounds).extend(w);
      Eigen::Vector3d n =
          nrm_m * Eigen::Vector3d(p.normals[i * 3], p.normals[i * 3 + 1], p.normals[i * 3 + 2]);
      n.normalize();
      for (int c = 0; c < 3; ++c) gd.normals[i * 3 + c] = static_cast<float>(n[c]);
    }
    // A mirroring transform flips the winding; geometric normals are face-forwarded anyway.
    std::copy(p.indices.begin(), p.indices.end(), ix);
    gd.indices = p.indices;
    gd.uvs = p.uvs;
    gd.material = p.material >= 0 ? p.material : static_cast<int>(materials.size() - 1);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(is_head ? head_scene : static_scene, g);
    rtcReleaseGeometry(g);
    auto& list = is_head ? head_geoms : static_geoms;
    if (list.size() <= id) list.resize(id + 1);
    list[id] = std::move(gd);
    triangles += static_cast<int64_t>(p.num_triangles());
  }
  if (head_box.isEmpty()) {
    return InvalidInput(
        config.config_path.string(),
        "head.node '" + config.head_node + "' has no triangles under it in " + scene.path.string(),
        "name the node that holds the head mesh (or its parent)");
  }
  rtcCommitScene(static_scene);
  rtcCommitScene(head_scene);
  top = rtcNewScene(device);
  {
    RTCGeometry s = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(s, static_scene);
    const float id3x4[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    rtcSetGeometryTransform(s, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, id3x4);
    rtcCommitGeometry(s);
    static_inst_id = rtcAttachGeometry(top, s);
    rtcReleaseGeometry(s);
    head_instance = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(head_instance, head_scene);
    rtcSetGeometryTransform(head_instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, id3x4);
    rtcCommitGeometry(head_instance);
    head_inst_id = rtcAttachGeometry(top, head_instance);
  }
  rtcCommitScene(top);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE)
    return Internal("embree: building the scene failed");

  scene_scale = static_cast<float>(all_box.diagonal().norm());
  shadow_eps = 2e-5f * scene_scale;
  pivot = config.pivot;

  // Camera.
  const CameraConfig& cc = config.camera;
  const double aspect = double(width) / height;
  const double tan_v = std::tan(DegToRad(cc.vfov_deg) / 2);
  Eigen::Vector3d pos, target;
  if (cc.fit_to_head) {
    const Eigen::Vector3d size = head_box.sizes();
    const Eigen::Vector3d up = cc.up.normalized();
    target = head_box.center() + cc.fit_offset * size.dot(up.cwiseAbs()) * up;
    const double extent = std::max(size.dot(up.cwiseAbs()), size.x() / aspect) * cc.fit_margin;
    const double dist = extent / 2 / tan_v + size.z() / 2;
    pos = target + cc.fit_direction.normalized() * dist;
  } else {
    pos = cc.position;
    target = cc.target;
  }
  const Eigen::Vector3d fwd = (target - pos).normalized();
  Eigen::Vector3d right = fwd.cross(cc.up);
  if (right.norm() < 1e-9)
    return InvalidInput(config.config_path.string(), "camera.up is parallel to the view direction");
  right.normalize();
  const Eigen::Vector3d up = right.cross(fwd);
  cam_pos = pos.cast<float>();
  cam_fwd = fwd.cast<float>();
  cam_right = right.cast<float>();
  cam_up = up.cast<float>();
  tan_half_v = static_cast<float>(tan_v);
  tan_half_h = static_cast<float>(tan_v * aspect);

  for (const LightConfig& lc : config.lights) {
    Light l;
    l.dir = lc.direction_to_light.normalized().cast<float>();
    l.radiance =
        V3(float(lc.color[0]), float(lc.color[1]), float(lc.color[2])) * float(lc.intensity);
    l.shadows = lc.shadows;
    l.tan_radius = static_cast<float>(std::tan(DegToRad(lc.angular_radius_deg)));
    V3 a = std::abs(l.dir.x()) < 0.9f ? V3(1, 0, 0) : V3(0, 1, 0);
    l.t1 = l.dir.cross(a).normalized();
    l.t2 = l.dir.cross(l.t1);
    lights.push_back(l);
  }
  for (size_t i = 0; i < config.lights.size(); ++i) {
    if (!config.lights[i].shadows) continue;
    if (soft_light >= 0) {
      return InvalidInput(config.config_path.string(),
                          "more than one light casts shadows (lights[" +
                              std::to_string(soft_light) + "] and lights[" + std::to_string(i) +
                              "])",
                          "let only the key light cast shadows");
    }
    soft_light = static_cast<int>(i);
    // The penumbra is drawn by filtering the shadow in the image: its radius follows the
    // light's angular size (6 degrees -> 6 px at 720 rows) and the image height.
    soft_radius_px =
        static_cast<int>(std::lround(config.lights[i].angular_radius_deg * height / 720.0));
  }
  if (quality == Quality::kDraft) soft_radius_px = 0;
  sky =
      V3(float(config.ambient_sky[0]), float(config.ambient_sky[1]), float(config.ambient_sky[2]));
  ground = V3(float(config.ambient_ground[0]), float(config.ambient_ground[1]),
              float(config.ambient_ground[2]));
  background_rows.resize(height);
  for (int y = 0; y < height; ++y) {
    const float t = (y + 0.5f) / height;
    for (int c = 0; c < 3; ++c) {
      const float s = float(config.background_top[c] * (1 - t) + config.background_bottom[c] * t);
      background_rows[y][c] = SrgbToLinear(s);
    }
  }
  const size_t np = size_t(width) * height;
  color.assign(np * 3, 0);
  key.assign(np, kMissKey);
  depth.assign(np, kInf);
  normal.assign(np * 3, 0);
  coverage.assign(np, 0);
  head_flag.assign(np, 0);
  refined.assign(np, 0);
  flags.assign(np, 0);
  key_light.assign(np * 3, 0);
  vis.assign(np, 1);
  vis_tmp.assign(np, 1);
  vis_blur.assign(np, 1);
  luma.assign(np, 0);
  arena = std::make_unique<tbb::task_arena>(threads);
  return Status::Ok();
}

void Renderer::Impl::SetPose(const Vec3& r) {
  const Vec3 model_r = config.gain * (config.axes * r);
  const Mat3 rot = MatrixFromRotVec(model_r);
  const Eigen::Vector3d t = pivot - rot * pivot;
  float xfm[12];
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) xfm[c * 3 + k] = static_cast<float>(rot(k, c));
  for (int k = 0; k < 3; ++k) xfm[9 + k] = static_cast<float>(t[k]);
  rtcSetGeometryTransform(head_instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  rtcCommitGeometry(head_instance);
  rtcCommitScene(top);
  head_rot = rot.cast<float>();
  // Project the corners of the static box and of the posed head box; when all lie in front of
  // the camera, their pixel rectangle (plus a margin) bounds every pixel a ray can hit from.
  cull = true;
  float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
  for (int b = 0; b < 2 && cull; ++b) {
    const Eigen::AlignedBox3d& box = b == 0 ? static_bounds : head_bounds;
    if (box.isEmpty()) continue;
    for (int c = 0; c < 8; ++c) {
      Eigen::Vector3d p = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
      if (b == 1) p = rot * p + t;
      const V3 d = p.cast<float>() - cam_pos;
      const float z = d.dot(cam_fwd);
      if (z <= 1e-6f) {
        cull = false;
        break;
      }
      const float sx = (d.dot(cam_right) / z / tan_half_h + 1.0f) * 0.5f * width;
      const float sy = (1.0f - d.dot(cam_up) / z / tan_half_v) * 0.5f * height;
      x0 = std::min(x0, sx);
      x1 = std::max(x1, sx);
      y0 = std::min(y0, sy);
      y1 = std::max(y1, sy);
    }
  }
  cull_x0 = x0 - 2;
  cull_x1 = x1 + 2;
  cull_y0 = y0 - 2;
  cull_y1 = y1 + 2;
}

V3 Renderer::Impl::SampleTexture(const Texture& t, float u, float v) const {
  auto wrap = [](float x, int n, WrapMode m) {
    switch (m) {
      case WrapMode::kClampToEdge:
        return std::clamp(x, 0.0f, float(n - 1));
      case WrapMode::kMirroredRepeat: {
        float p = std::fmod(x, 2.0f * n);
        if (p < 0) p += 2.0f * n;
        return p < n ? p : 2.0f * n - 1 - p;
      }
      case WrapMode::kRepeat:
      default: {
        float p = std::fmod(x, float(n));
        if (p < 0) p += n;
        return p;
      }
    }
  };
  // Bilinear on texel centres.
  const float fx = u * t.width - 0.5f, fy = v * t.height - 0.5f;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  V3 acc(0, 0, 0);
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      int x = static_cast<int>(wrap(x0f + dx, t.width, t.wrap_s));
      int y = static_cast<int>(wrap(y0f + dy, t.height, t.wrap_t));
      x = std::clamp(x, 0, t.width - 1);
      y = std::clamp(y, 0, t.height - 1);
      const float w = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
      const float* p = &t.rgb[(size_t(y) * t.width + x) * 3];
      acc += w * V3(p[0], p[1], p[2]);
    }
  }
  return acc;
}

void Renderer::Impl::TracePacket(int n, const float* px, const float* py, const float* vis_in,
                                 const uint32_t* key_in, SampleOut* out) {
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  for (int i = 0; i < 16; ++i) {
    valid[i] = i < n ? -1 : 0;
    float org[3] = {0, 0, 0}, dir[3] = {0, 0, 1};
    if (i < n) PixelRay(px[i], py[i], org, dir);
    SetPacketLane(rh, i, org, dir);
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, top, &ctx, &rh);

  // Shading inputs per lane.
  V3 pos[16], nrm[16], ng[16], albedo[16], view[16];
  float rough[16];
  bool hit[16];
  for (int i = 0; i < n; ++i) {
    SampleOut& o = out[i];
    hit[i] = rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    const V3 dir(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]);
    view[i] = -dir;
    o.key_light = V3::Zero();
    o.vis = 1;
    if (!hit[i]) {
      const int row = std::clamp(static_cast<int>(py[i]), 0, height - 1);
      o.color = background_rows[row];
      o.key = kMissKey;
      o.depth = kInf;
      o.normal = V3::Zero();
      o.head = false;
      continue;
    }
    const unsigned inst = rh.hit.instID[0][i];
    const bool is_head = inst == head_inst_id;
    const GeomData& g = (is_head ? head_geoms : static_geoms)[rh.hit.geomID[i]];
    const unsigned prim = rh.hit.primID[i];
    const uint32_t* tri = &g.indices[size_t(prim) * 3];
    const float u = rh.hit.u[i], v = rh.hit.v[i], w = 1 - u - v;
    V3 sn = w * V3(&g.normals[tri[0] * 3]) + u * V3(&g.normals[tri[1] * 3]) +
            v * V3(&g.normals[tri[2] * 3]);
    V3 gn(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]);
    if (is_head) {
      sn = head_rot * sn;
      gn = head_rot * gn;
    }
    gn.normalize();
    const float sl = sn.norm();
    sn = sl > 0 ? V3(sn / sl) : gn;
    // Double-sided: face both normals towards the viewer.
    if (gn.dot(dir) > 0) gn = -gn;
    if (sn.dot(gn) < 0) sn = -sn;
    // Keep the shading normal from facing away from the viewer (bent normals at silhouettes).
    const float vn = sn.dot(view[i]);
    if (vn < 0.02f) {
      sn = (sn + (0.02f - vn) * view[i]).normalized();
    }
    nrm[i] = sn;
    ng[i] = gn;
    pos[i] = V3(rh.ray.org_x[i], rh.ray.org_y[i], rh.ray.org_z[i]) + rh.ray.tfar[i] * dir;
    const ShadeMaterial& m = materials[g.material];
    V3 base = m.base;
    if (m.texture >= 0 && !g.uvs.empty()) {
      const float tu = w * g.uvs[tri[0] * 2] + u * g.uvs[tri[1] * 2] + v * g.uvs[tri[2] * 2];
      const float tv =
          w * g.uvs[tri[0] * 2 + 1] + u * g.uvs[tri[1] * 2 + 1] + v * g.uvs[tri[2] * 2 + 1];
      base = base.cwiseProduct(SampleTexture(scene.textures[m.texture], tu, tv));
    }
    albedo[i] = base * (1 - m.metallic);
    rough[i] = m.roughness;
    o.key = (is_head ? 0x80000000u : 0u) | (rh.hit.geomID[i] & 0x7FFFFFFFu);
    o.depth = rh.ray.tfar[i];
    o.normal = sn;
    o.head = is_head;
    // Hemisphere ambient: sky above, ground below.
    const float t = 0.5f + 0.5f * sn.y();
    o.color = albedo[i].cwiseProduct(t * sky + (1 - t) * ground);
  }
  for (size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    const bool soft = static_cast<int>(li) == soft_light;
    float unshadowed[16];
    alignas(64) int svalid[16];
    alignas(64) RTCRay16 sr;
    int nshadow = 0;
    const V3& d = l.dir;
    for (int i = 0; i < 16; ++i) {
      svalid[i] = 0;
      unshadowed[i] = 0;
      if (i >= n || !hit[i]) continue;
      if (nrm[i].dot(d) <= 0) continue;
      unshadowed[i] = 1;
      if (!l.shadows) continue;
      if (ng[i].dot(d) <= 0) {  // the face turns away from the light: in shadow
        unshadowed[i] = 0;
        continue;
      }
      if (soft && vis_in && vis_in[i] >= 0 && out[i].key == key_in[i]) {
        unshadowed[i] = vis_in[i];
        continue;
      }
      svalid[i] = -1;
      ++nshadow;
      const V3 o = pos[i] + ng[i] * shadow_eps;
      sr.org_x[i] = o.x();
      sr.org_y[i] = o.y();
      sr.org_z[i] = o.z();
      sr.dir_x[i] = d.x();
      sr.dir_y[i] = d.y();
      sr.dir_z[i] = d.z();
      sr.tnear[i] = 0;
      sr.tfar[i] = kInf;
      sr.time[i] = 0;
      sr.mask[i] = 0xFFFFFFFFu;
      sr.id[i] = static_cast<unsigned>(i);
      sr.flags[i] = 0;
    }
    if (nshadow > 0) {
      RTCIntersectContext sctx;
      rtcInitIntersectContext(&sctx);
      rtcOccluded16(svalid, top, &sctx, &sr);
      shadow_rays.fetch_add(nshadow, std::memory_order_relaxed);
      for (int i = 0; i < n; ++i)
        if (svalid[i] && sr.tfar[i] < 0) unshadowed[i] = 0;
    }
    for (int i = 0; i < n; ++i) {
      if (!hit[i]) continue;
      const float nl = nrm[i].dot(d);
      if (nl <= 0) {
        if (soft) out[i].vis = 0;
        continue;
      }
      // Diffuse plus a normalised Blinn-Phong lobe for a dielectric (F0 = 0.04) whose
      // exponent follows the roughness: a documented simplification of glTF's BRDF.
      const V3 h = (d + view[i]).normalized();
      const float nh = std::max(0.0f, nrm[i].dot(h));
      const float a = rough[i] * rough[i];
      const float shin = std::max(1.0f, 2.0f / (a * a) - 2.0f);
      const float vh = std::max(0.0f, view[i].dot(h));
      const float m1 = 1.0f - vh, m2 = m1 * m1;
      const float fres = 0.04f + 0.96f * m2 * m2 * m1;  // Schlick's Fresnel
      // Schlick's rational approximation of nh^shin (no pow in the inner loop).
      const float lobe = nh / (shin - shin * nh + nh);
      const float spec = fres * (shin + 8.0f) / 8.0f * lobe;
      const V3 term = (albedo[i] * nl + V3::Constant(spec * nl)).cwiseProduct(l.radiance);
      if (soft) {
        out[i].key_light = term;
        out[i].vis = unshadowed[i];
        out[i].color += term * unshadowed[i];
      } else {
        out[i].color += term * unshadowed[i];
      }
    }
  }
}

void Renderer::Impl::RenderTile(int tile, bool refine_pass) {
  ScopedFtzDaz ftz;
  const int tiles_x = (width + kTile - 1) / kTile;
  const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
  const int x1 = std::min(width, x0 + kTile), y1 = std::min(height, y0 + kTile);
  float px[16], py[16], vin[16];
  uint32_t kin[16];
  int pix[16];
  SampleOut out[16];
  if (!refine_pass) {
    for (int by = y0; by < y1; by += 4) {
      for (int bx = x0; bx < x1; bx += 4) {
        const int ex = std::min(bx + 4, x1), ey = std::min(by + 4, y1);
        if (cull && (ex < cull_x0 || bx > cull_x1 || ey < cull_y0 || by > cull_y1)) {
          // No ray of this block can hit anything: background without tracing.
          for (int y = by; y < ey; ++y)
            for (int x = bx; x < ex; ++x) {
              const int p = y * width + x;
              for (int c = 0; c < 3; ++c) color[p * 3 + c] = background_rows[y][c];
              key[p] = kMissKey;
              depth[p] = kInf;
              for (int c = 0; c < 3; ++c) normal[p * 3 + c] = 0;
              coverage[p] = 0;
              head_flag[p] = 0;
              refined[p] = 0;
              for (int c = 0; c < 3; ++c) key_light[p * 3 + c] = 0;
              vis[p] = 1;
            }
          continue;
        }
        int n = 0;
        for (int y = by; y < std::min(by + 4, y1); ++y)
          for (int x = bx; x < std::min(bx + 4, x1); ++x) {
            px[n] = x + 0.5f;
            py[n] = y + 0.5f;
            pix[n] = y * width + x;
            ++n;
          }
        TracePacket(n, px, py, nullptr, nullptr, out);
        for (int i = 0; i < n; ++i) {
          const int p = pix[i];
          for (int c = 0; c < 3; ++c) color[p * 3 + c] = out[i].color[c];
          key[p] = out[i].key;
          depth[p] = out[i].depth;
          for (int c = 0; c < 3; ++c) normal[p * 3 + c] = out[i].normal[c];
          coverage[p] = out[i].key == kMissKey ? 0.0f : 1.0f;
          for (int c = 0; c < 3; ++c) key_light[p * 3 + c] = out[i].key_light[c];
          vis[p] = out[i].vis;
          head_flag[p] = out[i].head ? 1 : 0;
          refined[p] = 0;
        }
      }
    }
    return;
  }
  // Pass 2: refine the pixels that pass 1 marked (an edge in object, depth or colour).
  const int ns = qs.extra_samples;
  std::vector<int> todo;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x)
      if (flags[y * width + x]) todo.push_back(y * width + x);
  if (todo.empty()) return;
  // Every pixel's samples go through packets in a fixed order; accumulate per pixel.
  std::vector<V3> sum(todo.size(), V3::Zero());
  std::vector<int> hits(todo.size(), 0);
  const int total = static_cast<int>(todo.size()) * ns;
  int owner[16];
  for (int s0 = 0; s0 < total; s0 += 16) {
    const int n = std::min(16, total - s0);
    for (int i = 0; i < n; ++i) {
      const int s = s0 + i, t = s / ns, k = s % ns;
      const int p = todo[t];
      const auto off = SubpixelOffset(k);
      px[i] = (p % width) + off[0];
      py[i] = (p / width) + off[1];
      vin[i] = soft_light >= 0 && soft_radius_px > 0 ? vis_blur[p] : -1.0f;
      kin[i] = key[p];
      owner[i] = t;
    }
    TracePacket(n, px, py, vin, kin, out);
    for (int i = 0; i < n; ++i) {
      sum[owner[i]] += out[i].color;
      hits[owner[i]] += out[i].key != kMissKey;
    }
  }
  for (size_t t = 0; t < todo.size(); ++t) {
    const int p = todo[t];
    const float inv = 1.0f / (ns + 1);
    for (int c = 0; c < 3; ++c) color[p * 3 + c] = (color[p * 3 + c] + sum[t][c]) * inv;
    coverage[p] = (coverage[p] + hits[t]) * inv;
    refined[p] = 1;
  }
  refined_pixels.fetch_add(static_cast<int64_t>(todo.size()), std::memory_order_relaxed);
}

// Soft shadow edges without noise: the key light's binary visibility from pass 1 is
// filtered in the image with a separable Gaussian that only mixes pixels of the same object
// at similar depth and orientation (a cross-bilateral filter), and the colour takes the
// difference. Windows that are all lit or all shadowed (most of the image) are skipped by a
// prefix-sum test, so the cost is proportional to the penumbra area.
void Renderer::Impl::BlurVisibility() {
  const int rad = soft_radius_px;
  std::vector<float> wts(2 * rad + 1);
  const float sigma = std::max(0.5f, rad / 2.0f);
  for (int k = -rad; k <= rad; ++k) wts[k + rad] = std::exp(-0.5f * k * k / (sigma * sigma));
  auto similar = [&](int p, int q) {
    if (key[q] != key[p] || key[p] == kMissKey) return false;
    if (std::abs(depth[q] - depth[p]) > 0.02f * depth[p]) return false;
    const float dn = normal[p * 3] * normal[q * 3] + normal[p * 3 + 1] * normal[q * 3 + 1] +
                     normal[p * 3 + 2] * normal[q * 3 + 2];
    return dn > 0.7f;
  };
  // One direction: (dx, dy) = (1, 0) rows, (0, 1) columns.
  auto pass = [&](const std::vector<float>& src, std::vector<float>& dst, bool rows) {
    const int lines = rows ? height : width, len = rows ? width : height;
    arena->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, lines, 4), [&](const tbb::blocked_range<int>& r) {
            std::vector<double> sum(len + 1), frac(len + 1);
            for (int line = r.begin(); line < r.end(); ++line) {
              auto idx = [&](int i) { return rows ? line * width + i : i * width + line; };
              sum[0] = frac[0] = 0;
              for (int i = 0; i < len; ++i) {
                const float v = src[idx(i)];
                sum[i + 1] = sum[i] + v;
                frac[i + 1] = frac[i] + (v > 0.0f && v < 1.0f ? 1 : 0);
              }
              for (int i = 0; i < len; ++i) {
                const int p = idx(i);
                const int a = std::max(0, i - rad), b = std::min(len - 1, i + rad);
                const double s = sum[b + 1] - sum[a], nfrac = frac[b + 1] - frac[a];
                if (nfrac == 0 && (s == 0 || s == b - a + 1)) {
                  dst[p] = src[p];
                  continue;
                }
                float acc = 0, wsum = 0;
                for (int k = a; k <= b; ++k) {
                  const int q = idx(k);
                  if (q != p && !similar(p, q)) continue;
                  const float w = wts[k - i + rad];
                  acc += w * src[q];
                  wsum += w;
                }
                dst[p] = acc / wsum;
              }
            }
          });
    });
  };
  pass(vis, vis_tmp, true);
  pass(vis_tmp, vis_blur, false);
  arena->execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
          for (size_t p = size_t(r.begin()) * width; p < size_t(r.end()) * width; ++p) {
            const float dv = vis_blur[p] - vis[p];
            if (dv != 0) {
              for (int c = 0; c < 3; ++c) color[p * 3 + c] += dv * key_light[p * 3 + c];
            }
          }
        });
  });
}

void Renderer::Impl::RenderFrame() {
  const int tiles = ((width + kTile - 1) / kTile) * ((height + kTile - 1) / kTile);
  shadow_rays = 0;
  refined_pixels = 0;
  arena->execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles, 1), [&](const tbb::blocked_range<int>& r) {
      for (int t = r.begin(); t < r.end(); ++t) RenderTile(t, false);
    });
  });
  int64_t primary = int64_t(width) * height;
  if (soft_light >= 0 && soft_radius_px > 0) BlurVisibility();
  if (qs.extra_samples > 0) {
    // Mark pixels whose 3x3 neighbourhood holds another object (or background), or whose
    // colour differs from a neighbour by more than the threshold in sqrt space (roughly
    // perceptual). Both sides of an edge are marked.
    const float thr = qs.edge_threshold;
    arena->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
            for (size_t p = size_t(r.begin()) * width; p < size_t(r.end()) * width; ++p) {
              const float* c = &color[p * 3];
              luma[p] = std::sqrt(std::max(0.0f, c[0] * 0.3f + c[1] * 0.59f + c[2] * 0.11f));
            }
          });
    });
    arena->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
            for (int y = r.begin(); y < r.end(); ++y) {
              const int y0 = std::max(0, y - 1), y1 = std::min(height - 1, y + 1);
              for (int x = 0; x < width; ++x) {
                const int p = y * width + x;
                const int x0 = std::max(0, x - 1), x1 = std::min(width - 1, x + 1);
                const uint32_t k0 = key[p];
                const float l0 = luma[p];
                uint8_t f = 0;
                for (int yy = y0; yy <= y1 && !f; ++yy) {
                  for (int xx = x0; xx <= x1; ++xx) {
                    const int q = yy * width + xx;
                    // Background pixels only test keys: the gradient never crosses the threshold.
                    if (key[q] != k0 || (k0 != kMissKey && std::abs(luma[q] - l0) > thr)) {
                      f = 1;
                      break;
                    }
                  }
                }
                flags[p] = f;
              }
            }
          });
    });
    arena->execute([&] {
      tbb::parallel_for(tbb::blocked_range<int>(0, tiles, 1),
                        [&](const tbb::blocked_range<int>& r) {
                          for (int t = r.begin(); t < r.end(); ++t) RenderTile(t, true);
                        });
    });
    primary += refined_pixels.load() * qs.extra_samples;
  }
  stats.primary_rays = primary;
  stats.shadow_rays = shadow_rays.load();
  stats.refined_pixels = refined_pixels.load();
}

void Renderer::Impl::Encode(ImageU8* out) {
  if (out->width != width || out->height != height) *out = ImageU8(width, height);
  uint8_t* dst = out->data.data();
  arena->execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
          for (size_t i = size_t(r.begin()) * width * 3; i < size_t(r.end()) * width * 3; ++i)
            dst[i] = encoder(color[i]);
        });
  });
}

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

Result<std::unique_ptr<Renderer>> Renderer::Create(const SceneConfig& config,
                                                   const RenderOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->width = options.width_px > 0 ? options.width_px : config.width_px;
  impl->height = options.height_px > 0 ? options.height_px : config.height_px;
  if (impl->width < 1 || impl->height < 1 || impl->width > 16384 || impl->height > 16384) {
    return InvalidInput(config.config_path.string(), "image size " + std::to_string(impl->width) +
                                                         "x" + std::to_string(impl->height) +
                                                         " is out of range");
  }
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  impl->threads = options.threads > 0 ? options.threads : hw;
  impl->quality = options.quality.value_or(config.quality);
  impl->qs = SettingsFor(impl->quality);
  HW_ASSIGN_OR_RETURN(impl->scene, LoadGltf(config.gltf));
  HW_RETURN_IF_ERROR(impl->Build());
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

Status Renderer::Render(const Vec3& r, ImageU8* out) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  impl_->SetPose(r);
  impl_->RenderFrame();
  impl_->Encode(out);
  return Status::Ok();
}

Status Renderer::RenderWithLayers(const Vec3& r, RenderLayers* layers) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  Impl& m = *impl_;
  m.SetPose(r);
  m.RenderFrame();
  layers->color = ImageF(m.width, m.height);
  layers->color.data = m.color;
  layers->coverage = m.coverage;
  layers->depth = m.depth;
  layers->normal = m.normal;
  layers->is_head = m.head_flag;
  layers->refined = m.refined;
  return Status::Ok();
}

Status Renderer::TracePrimaryOnly(const Vec3& r, int64_t* hits) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  Impl& m = *impl_;
  m.SetPose(r);
  const int tiles_x = (m.width + kTile - 1) / kTile;
  const int tiles = tiles_x * ((m.height + kTile - 1) / kTile);
  std::atomic<int64_t> count{0};
  m.arena->execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles, 1), [&](const tbb::blocked_range<int>& rg) {
      ScopedFtzDaz ftz;
      int64_t local = 0;
      for (int t = rg.begin(); t < rg.end(); ++t) {
        const int x0 = (t % tiles_x) * kTile, y0 = (t / tiles_x) * kTile;
        const int x1 = std::min(m.width, x0 + kTile), y1 = std::min(m.height, y0 + kTile);
        for (int by = y0; by < y1; by += 4) {
          for (int bx = x0; bx < x1; bx += 4) {
            alignas(64) int valid[16];
            alignas(64) RTCRayHit16 rh;
            int i = 0;
            for (int y = by; y < by + 4; ++y)
              for (int x = bx; x < bx + 4; ++x, ++i) {
                float org[3], dir[3];
                m.PixelRay(x + 0.5f, y + 0.5f, org, dir);
                valid[i] = (x < x1 && y < y1) ? -1 : 0;
                SetPacketLane(rh, i, org, dir);
              }
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
            rtcIntersect16(valid, m.top, &ctx, &rh);
            for (int k = 0; k < 16; ++k)
              local += valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
          }
        }
      }
      count += local;
    });
  });
  *hits = count.load();
  return Status::Ok();
}

int Renderer::width_px() const { return impl_->width; }
int Renderer::height_px() const { return impl_->height; }
Quality Renderer::quality() const { return impl_->quality; }
const RenderStats& Renderer::last_stats() const { return impl_->stats; }
int64_t Renderer::num_triangles() const { return impl_->triangles; }

}  // namespace headwarp::render
