// The Embree tracer. Layout of the work per frame (see renderer.h for the stages):
//   - two instanced scenes: the static parts (identity) and the head (rigid transform per
//     frame); each mesh's BVH is built once in Create(), a frame only re-commits the top scene;
//   - fixed 32x32 tiles over TBB, in a task arena of `threads` (the caller's when 0); 4x4
//     pixel blocks are traced as 16-wide packets (rtcIntersect16) and their shadow rays as
//     16-wide occlusion packets;
//   - every per-pixel value depends only on that pixel's fixed samples, so the image is the
//     same for any thread count.
#include "render/renderer.h"

#include <emmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>
#include <xmmintrin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <span>
#include <thread>

#include "core/log.h"
#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/gltf_scene.h"
#include "render/lanes.h"
#include "render/region.h"

namespace headwarp::render {
namespace {

using V3 = Eigen::Vector3f;
constexpr int kTile = 32;
constexpr int kBlock = 4;  // pixels per side of a block: one 16-ray packet in pass 1
constexpr uint32_t kMissKey = 0xFFFFFFFFu;
constexpr float kInf = std::numeric_limits<float>::infinity();
// Relative distance within which a head hit and the cache's static hit count as a tie
// (Embree's distance test rounds at about 1e-7; see EmbreeScene::ResolveTies).
constexpr float kTieTolerance = 4e-6f;

// Sub-pixel offsets of the refinement samples: the R2 low-discrepancy sequence (a fixed,
// well-spread pattern; the pixel centre is sample 0 of pass 1).
std::array<float, 2> SubpixelOffset(int k) {
  const double a1 = 0.7548776662466927, a2 = 0.5698402909980532;
  double x = 0.5 + a1 * (k + 1), y = 0.5 + a2 * (k + 1);
  x -= std::floor(x);
  y -= std::floor(y);
  return {static_cast<float>(x), static_cast<float>(y)};
}

struct ShadeMaterial {
  V3 base{0.8f, 0.8f, 0.8f};
  int texture = -1;
  float roughness = 0.6f;
  float metallic = 0.0f;
  float shininess = 1;  // the Blinn-Phong exponent that follows from the roughness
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
  // The lookup through a raw pointer (copy it into a local before a loop of byte stores).
  struct Table {
    const uint8_t* code;
    uint8_t operator()(float v) const {
      if (!(v > 0.0f)) return 0;
      if (v >= kMax) return code[kSize];
      if (v < 0.002f) return static_cast<uint8_t>(std::lround(LinearToSrgb(v) * 255.0f));
      return code[static_cast<int>(v * (kSize / kMax) + 0.5f)];
    }
  };
  Table table() const { return Table{code.data()}; }
  uint8_t operator()(float v) const { return table()(v); }
};

// Every per-pixel value of a frame. Pass 1 writes the first group for each traced block;
// the later stages (the shadow filter, edge marks, refinement) derive the second.
struct Layers {
  // Pass 1.
  std::vector<float> color1;     // rgb of the pixel-centre sample (unfiltered shadow)
  std::vector<float> key_light;  // rgb: the soft-shadowed light's term if unshadowed
  std::vector<float> normal;     // xyz: world shading normal at the centre, 0 on a miss
  std::vector<uint32_t> key;     // object key of the centre sample
  std::vector<float> depth;      // hit distance of the centre sample
  std::vector<float> vis;        // the soft-shadowed light's visibility at the centre
  std::vector<uint8_t> head_flag;
  std::vector<uint8_t> cast;      // the soft light's shadow ray is needed at the centre
  std::vector<float> shadow_org;  // xyz: where it starts (written by pass 1 only)
  // Later stages.
  std::vector<float> vis_tmp, vis_blur;  // the visibility filtered along rows, then columns
  std::vector<float> luma;               // sqrt of luminance after the filter (edge measure)
  std::vector<uint8_t> flags;            // pixels marked for refinement
  std::vector<float> color;              // final linear rgb
  std::vector<float> coverage;           // fraction of the pixel's samples that hit
  std::vector<uint8_t> refined;

  void Resize(size_t np) {
    color1.assign(np * 3, 0);
    key_light.assign(np * 3, 0);
    normal.assign(np * 3, 0);
    key.assign(np, kMissKey);
    depth.assign(np, kInf);
    vis.assign(np, 1);
    head_flag.assign(np, 0);
    cast.assign(np, 0);
    shadow_org.assign(np * 3, 0);
    vis_tmp.assign(np, 1);
    vis_blur.assign(np, 1);
    luma.assign(np, 0);
    flags.assign(np, 0);
    color.assign(np * 3, 0);
    coverage.assign(np, 0);
    refined.assign(np, 0);
  }
};

// Copies pixels [x0, x1) x [y0, y1) of a layer with `ch` values per pixel.
template <typename T>
void CopyRect(const std::vector<T>& from, std::vector<T>* to, int ch, int width, int x0, int x1,
              int y0, int y1) {
  for (int y = y0; y < y1; ++y) {
    const size_t a = (size_t(y) * width + x0) * ch, b = (size_t(y) * width + x1) * ch;
    std::copy(from.begin() + a, from.begin() + b, to->begin() + a);
  }
}

void CopyPass1(const Layers& f, Layers* t, int width, int x0, int x1, int y0, int y1) {
  CopyRect(f.color1, &t->color1, 3, width, x0, x1, y0, y1);
  CopyRect(f.key_light, &t->key_light, 3, width, x0, x1, y0, y1);
  CopyRect(f.normal, &t->normal, 3, width, x0, x1, y0, y1);
  CopyRect(f.key, &t->key, 1, width, x0, x1, y0, y1);
  CopyRect(f.depth, &t->depth, 1, width, x0, x1, y0, y1);
  CopyRect(f.vis, &t->vis, 1, width, x0, x1, y0, y1);
  CopyRect(f.head_flag, &t->head_flag, 1, width, x0, x1, y0, y1);
  CopyRect(f.cast, &t->cast, 1, width, x0, x1, y0, y1);
}

// The same for one pixel p.
void CopyPass1Pixel(const Layers& f, Layers* t, size_t p) {
  for (size_t c = 0; c < 3; ++c) {
    t->color1[p * 3 + c] = f.color1[p * 3 + c];
    t->key_light[p * 3 + c] = f.key_light[p * 3 + c];
    t->normal[p * 3 + c] = f.normal[p * 3 + c];
  }
  t->key[p] = f.key[p];
  t->depth[p] = f.depth[p];
  t->vis[p] = f.vis[p];
  t->head_flag[p] = f.head_flag[p];
  t->cast[p] = f.cast[p];
}

void CopyPost(const Layers& f, Layers* t, int width, int x0, int x1, int y0, int y1) {
  CopyRect(f.vis_tmp, &t->vis_tmp, 1, width, x0, x1, y0, y1);
  CopyRect(f.vis_blur, &t->vis_blur, 1, width, x0, x1, y0, y1);
  CopyRect(f.luma, &t->luma, 1, width, x0, x1, y0, y1);
  CopyRect(f.flags, &t->flags, 1, width, x0, x1, y0, y1);
  CopyRect(f.color, &t->color, 3, width, x0, x1, y0, y1);
  CopyRect(f.coverage, &t->coverage, 1, width, x0, x1, y0, y1);
  CopyRect(f.refined, &t->refined, 1, width, x0, x1, y0, y1);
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

  EmbreeScene embree;
  Camera camera;
  CullRect cull;  // this frame's: rays through pixels outside it hit nothing

  // Frame state: the layers of the current frame, and (incremental frames) the same layers
  // of the scene without the head, rendered once in Create().
  Eigen::Matrix3f head_rot = Eigen::Matrix3f::Identity();
  Eigen::Vector3f head_t = Eigen::Vector3f::Zero();
  Layers cur, cache;
  int soft_light = -1;  // index of the light whose shadow is softened, or -1
  int soft_radius_px = 0;
  std::vector<float> blur_weights;  // the filter's Gaussian, 2 * soft_radius_px + 1 taps
  bool incremental = true;
  bool checkerboard_shadows = true;
  bool cache_ready = false;
  bool building_cache = false;  // while rendering the cache: collect the cache-only layers
  // Cache-only layers of the centre samples: the colour with the soft light lit and
  // shadowed, and where its shadow ray starts.
  std::vector<float> cache_lit, cache_shadowed, cache_shadow_org;
  // The soft light's shadow ray of every centre sample of the scene without the head (1 lit,
  // 0 occluded, -1 none needed).
  std::vector<float> cache_ray_vis;
  // Shadow rays on a checkerboard: with a filtered (soft) shadow, the centre samples with
  // odd x + y take their visibility from their four neighbours when those agree
  // (ResolveShadows); only where they do not is the ray traced.
  bool defer_shadows = false;
  int blocks_x = 0, blocks_y = 0, post_margin_blocks = 0;
  std::vector<Eigen::Vector2f> head_px, head_light;  // per frame: in pixels, in the light plane
  std::vector<Eigen::AlignedBox3f> hit_boxes;        // per block: the static surface points it sees
  std::vector<Eigen::AlignedBox2f> hit_light;        // the same in the soft light's plane
  CoverageGrid shadow_grid;
  // Blocks whose camera rays may meet the head (primary), those plus the blocks whose shadow
  // rays may (trace), and their reach (post); the same of the previous frame.
  BlockMask primary_mask, trace_mask, post_mask, prev_trace, prev_post;
  BlockMask primary_half;  // the second half of the head's triangles, marked at once
  ImageU8 cache_srgb;
  // threads > 0: an arena of that many; 0: none, the caller's own (so that renderers called
  // from parallel tasks share one pool and steal each other's work). Each public entry point
  // runs its whole call in it (InArena), so everything below, Embree's builds included, uses
  // its threads.
  std::unique_ptr<tbb::task_arena> arena;
  template <class F>
  void InArena(const F& f) {
    if (arena) {
      arena->execute(f);
    } else {
      f();
    }
  }
  SrgbEncoder encoder;
  RenderStats stats;
  std::atomic<int64_t> shadow_rays{0}, refined_pixels{0}, refine_samples{0}, traced_pixels{0};

  Status Build();
  void SetPose(const Vec3& r);

  // A packet of up to 16 samples at image positions `px`, `py`; writes colour and hit
  // information per sample.
  struct SampleOut {
    V3 color;      // everything, the soft-shadowed light at visibility `vis`
    V3 key_light;  // that light's direct term if unshadowed
    float vis;     // its visibility (0 or 1; 1 when not traced)
    uint32_t key;
    float depth;
    V3 normal;
    V3 pos;                        // the hit point (world)
    V3 shadow_org;                 // where the soft-shadowed light's shadow ray starts
    V3 color_lit, color_shadowed;  // `color` with that light at visibility 1 and 0 (cache only)
    bool head;
    bool cached;    // traced against the head alone and missed it: the cache's sample holds
    bool cast;      // the soft-shadowed light needs a shadow ray here (lit, facing it)
    float ray_vis;  // that ray's result when it was traced, else -1
  };
  // `vis_in[i]` >= 0 gives the soft-shadowed light's visibility for lane i (no shadow ray)
  // when the lane hits object `key_in[i]`. `defer` leaves that light's visibility to the
  // checkerboard (vis 0 and `color` without the term for now; TraceShadowBatch and
  // ResolveShadows set it); while building the cache the ray is traced anyway and reported in
  // `ray_vis`. With `far`, the rays are traced against the head alone up to far[i] (the
  // cache's static hit of that pixel centre): a lane that misses the head there is only
  // marked `cached`, since a full trace would find the cache's sample.
  void TracePacket(int n, const float* px, const float* py, const float* vis_in,
                   const uint32_t* key_in, bool defer, SampleOut* out, const float* far = nullptr);
  // The checkerboard's head pixels with odd x and odd y (when shadows are deferred): their
  // four diagonal neighbours (even x, even y) are traced first (ResolveShadows).
  bool SecondLevel(int p) const { return ((p % width) & 1) && ((p / width) & 1); }
  // The checkerboard's second-level pixels, then its odd pixels (when shadows are deferred),
  // then the shadow filter's row pass on the same rows: a row's filter reads only that row's
  // visibility.
  void ResolveShadows();
  // The second-level pixels of rows [y0, y1): the diagonal neighbours' visibility where all
  // four need a ray, hit the same object and agree, else a ray against the whole scene.
  void ResolveSecondLevel(int y0, int y1);
  // Whether the four centre samples p + offsets[i] all need the soft light's ray, hit the
  // object p hit and have the same visibility, which goes to *v: the checkerboard's test.
  bool NeighboursAgree(int p, const std::array<int, 4>& offsets, float* v) const {
    const Layers& L = cur;
    const uint32_t k = L.key[p];
    const float v0 = L.vis[p + offsets[0]];
    for (const int o : offsets) {
      if (!L.cast[p + o] || L.key[p + o] != k || L.vis[p + o] != v0) return false;
    }
    *v = v0;
    return true;
  }
  // The soft light's visibility v of centre sample p: colour = base + term * v.
  void SetShadowVis(int p, float v, const float* base);
  // Traces the shadow rays of the centre samples `list` (against the head alone from the
  // cache's origins, or against the whole scene from this frame's) and sets their visibility.
  void TraceShadowBatch(const std::vector<int>& list, bool head_only);
  bool Blurs() const { return soft_light >= 0 && soft_radius_px > 0; }
  // One line (a row, or a column) of the shadow filter, src -> dst, over the post mask's
  // blocks; `sum` and `frac` are scratch of at least the line's length + 1.
  template <bool kRow>
  void BlurLine(const float* src, float* dst, int line, std::vector<double>& sum,
                std::vector<double>& frac) const;
  // The shadow filter's column pass (its row pass runs in ResolveShadows).
  void BlurVisibility();
  V3 SampleTexture(const Texture& t, float u, float v) const;
  void TraceTile(int tile);
  // With the checkerboard, appends the block's even pixels that need the head-only ray to
  // `head_batch` instead of tracing them.
  void TraceShadowOnly(int bx, int ex, int by, int ey, std::vector<int>* head_batch);
  // A primary block's centre sample p that missed the head (TracePacket's `cached`); even:
  // x + y is even. Appends p to `head_batch` when its head-only shadow ray is needed.
  void TakeCachedSample(int p, bool even, std::vector<int>* head_batch);
  void RefineTile(int tile);
  void Combine();
  void MarkEdges();
  void BuildCache();
  void ComputeMasks();
  void RestoreFromCache();
  void RenderFrame();
  // The tiles (row-major over the image) that hold a block of `mask`.
  std::vector<int> TilesWith(const BlockMask& mask) const;
  void Encode(ImageU8* out);
  // Calls fn(x0, x1, y) for each row span of pixels inside the blocks of `mask` on rows
  // [y_begin, y_end).
  template <typename Fn>
  void ForEachSpan(const BlockMask& mask, int y_begin, int y_end, Fn fn) const;
};

template <typename Fn>
void Renderer::Impl::ForEachSpan(const BlockMask& mask, int y_begin, int y_end, Fn fn) const {
  for (int y = y_begin; y < y_end; ++y) {
    const int by = y / kBlock;
    int bx = 0;
    while (bx < blocks_x) {
      if (!mask.Get(bx, by)) {
        ++bx;
        continue;
      }
      const int start = bx;
      while (bx < blocks_x && mask.Get(bx, by)) ++bx;
      fn(start * kBlock, std::min(width, bx * kBlock), y);
    }
  }
}

Status Renderer::Impl::Build() {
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
    const float a = sm.roughness * sm.roughness;
    sm.shininess = std::max(1.0f, 2.0f / (a * a) - 2.0f);
  }

  std::vector<uint8_t> moves(scene.primitives.size());
  for (size_t pi = 0; pi < moves.size(); ++pi)
    moves[pi] = all_move || scene.IsUnder(scene.primitives[pi].node, head);
  HW_ASSIGN_OR_RETURN(embree, EmbreeScene::Build(scene, moves, int(materials.size()) - 1));
  if (embree.head_bounds().isEmpty()) {
    return InvalidInput(
        config.config_path.string(),
        "head.node '" + config.head_node + "' has no triangles under it in " + scene.path.string(),
        "name the node that holds the head mesh (or its parent)");
  }
  scene_scale = embree.scene_scale();
  shadow_eps = 2e-5f * scene_scale;
  pivot = config.pivot;
  HW_ASSIGN_OR_RETURN(camera, Camera::Create(config.camera, embree.head_bounds(), width, height,
                                             config.config_path.string()));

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
  {
    const int rad = soft_radius_px;
    const float sigma = std::max(0.5f, rad / 2.0f);
    blur_weights.resize(2 * rad + 1);
    for (int k = -rad; k <= rad; ++k)
      blur_weights[k + rad] = std::exp(-0.5f * k * k / (sigma * sigma));
  }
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
  cur.Resize(np);

  // Incremental frames: the block grid and the pixel reach of the later stages (the shadow
  // filter's radius, one more pixel for the edge marks).
  blocks_x = (width + kBlock - 1) / kBlock;
  blocks_y = (height + kBlock - 1) / kBlock;
  defer_shadows = checkerboard_shadows && Blurs();
  // Each later stage reads this far from a pixel: the checkerboard's neighbours, the shadow
  // filter, the edge marks.
  const int reach_px = (defer_shadows ? 1 : 0) + (soft_radius_px > 0 ? soft_radius_px : 0) +
                       (qs.extra_samples > 0 ? 1 : 0);
  post_margin_blocks = (reach_px + kBlock - 1) / kBlock;
  primary_mask = trace_mask = post_mask = prev_trace = prev_post = primary_half =
      BlockMask(blocks_x, blocks_y);
  if (incremental) BuildCache();
  return Status::Ok();
}

void Renderer::Impl::SetPose(const Vec3& r) {
  const Vec3 model_r = config.gain * (config.axes * r);
  const Mat3 rot = MatrixFromRotVec(model_r);
  const Eigen::Vector3d t = pivot - rot * pivot;
  // The head alone too (incremental frames), for shadow-only blocks.
  embree.SetHeadTransform(rot, t, /*head_only_too=*/incremental);
  head_rot = rot.cast<float>();
  head_t = t.cast<float>();
  cull = CullRectOf(camera, embree.static_bounds(), embree.head_bounds(), rot, t);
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

// The packet's shading runs on 16-lane arrays (Eigen vectorises them with SSE): only the
// lookups of each hit's mesh data are per lane.
// Flattened: without it, GCC -O2 leaves many of the 16-lane Eigen expressions as calls
// (4 % of a frame at default quality, measured).
[[gnu::flatten]] void Renderer::Impl::TracePacket(int n, const float* px, const float* py,
                                                  const float* vis_in, const uint32_t* key_in,
                                                  bool defer, SampleOut* out, const float* far) {
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  {
    F16 fx, fy;
    for (int i = 0; i < 16; ++i) {
      valid[i] = i < n ? -1 : 0;
      fx[i] = i < n ? px[i] : 0.5f;
      fy[i] = i < n ? py[i] : 0.5f;
    }
    F16 dx, dy, dz;
    camera.PixelRays16(fx, fy, &dx, &dy, &dz);
    for (int i = 0; i < 16; ++i) {
      const float tfar = far && i < n ? far[i] * (1 + kTieTolerance) : kInf;
      SetPacketLane(rh, i, camera.pos, V3(dx[i], dy[i], dz[i]), tfar);
    }
  }
  embree.Intersect16(valid, far ? EmbreeScene::Target::kHeadOnly : EmbreeScene::Target::kAll, &rh);
  if (far) embree.ResolveTies(n, far, kTieTolerance, &rh);

  // Per lane: what was hit, the interpolated normal, the base colour.
  B16 hit = B16::Constant(false), head = B16::Constant(false);
  F16 snx = F16::Zero(), sny = F16::Zero(), snz = F16::Zero();
  F16 br = F16::Zero(), bg = F16::Zero(), bb = F16::Zero(), shin = F16::Ones();
  for (int i = 0; i < n; ++i) {
    SampleOut& o = out[i];
    o.key_light = V3::Zero();
    o.vis = 1;
    o.shadow_org = V3::Zero();
    o.cast = false;
    o.ray_vis = -1;
    const bool any_hit = EmbreeScene::Hit(rh, i);
    o.cached = far && (!any_hit || !embree.HitHead(rh, i));
    if (o.cached) continue;
    hit[i] = any_hit;
    if (!hit[i]) {
      const int row = std::clamp(static_cast<int>(py[i]), 0, height - 1);
      o.color = background_rows[row];
      o.key = kMissKey;
      o.depth = kInf;
      o.normal = V3::Zero();
      o.color_lit = o.color_shadowed = o.color;
      o.head = false;
      continue;
    }
    head[i] = embree.HitHead(rh, i);
    const MeshData& g = embree.Mesh(head[i] ? EmbreeScene::Part::kHead : EmbreeScene::Part::kStatic,
                                    rh.hit.geomID[i]);
    const uint32_t* tri = &g.indices[size_t(rh.hit.primID[i]) * 3];
    const float u = rh.hit.u[i], v = rh.hit.v[i], w = 1 - u - v;
    const float* n0 = &g.normals[tri[0] * 3];
    const float* n1 = &g.normals[tri[1] * 3];
    const float* n2 = &g.normals[tri[2] * 3];
    snx[i] = w * n0[0] + u * n1[0] + v * n2[0];
    sny[i] = w * n0[1] + u * n1[1] + v * n2[1];
    snz[i] = w * n0[2] + u * n1[2] + v * n2[2];
    const ShadeMaterial& m = materials[g.material];
    V3 base = m.base;
    if (m.texture >= 0 && !g.uvs.empty()) {
      const float tu = w * g.uvs[tri[0] * 2] + u * g.uvs[tri[1] * 2] + v * g.uvs[tri[2] * 2];
      const float tv =
          w * g.uvs[tri[0] * 2 + 1] + u * g.uvs[tri[1] * 2 + 1] + v * g.uvs[tri[2] * 2 + 1];
      base = base.cwiseProduct(SampleTexture(scene.textures[m.texture], tu, tv));
    }
    br[i] = base.x() * (1 - m.metallic);
    bg[i] = base.y() * (1 - m.metallic);
    bb[i] = base.z() * (1 - m.metallic);
    shin[i] = m.shininess;
    o.key = (head[i] ? 0x80000000u : 0u) | (rh.hit.geomID[i] & 0x7FFFFFFFu);
    o.depth = rh.ray.tfar[i];
    o.head = head[i];
  }
  if (!hit.any()) return;

  const Map16 dx(rh.ray.dir_x), dy(rh.ray.dir_y), dz(rh.ray.dir_z);
  F16 gnx = Map16(rh.hit.Ng_x), gny = Map16(rh.hit.Ng_y), gnz = Map16(rh.hit.Ng_z);
  // The head's normals turn with it.
  {
    const Eigen::Matrix3f& R = head_rot;
    auto rotate = [&](F16& x, F16& y, F16& z) {
      const F16 rx = R(0, 0) * x + R(0, 1) * y + R(0, 2) * z;
      const F16 ry = R(1, 0) * x + R(1, 1) * y + R(1, 2) * z;
      const F16 rz = R(2, 0) * x + R(2, 1) * y + R(2, 2) * z;
      x = head.select(rx, x);
      y = head.select(ry, y);
      z = head.select(rz, z);
    };
    if (head.any()) {
      rotate(snx, sny, snz);
      rotate(gnx, gny, gnz);
    }
  }
  const F16 gl2 = gnx * gnx + gny * gny + gnz * gnz;
  const F16 ginv = (gl2 > 0.0f).select(InvSqrt(gl2), F16::Ones());
  gnx *= ginv;
  gny *= ginv;
  gnz *= ginv;
  const F16 sl2 = snx * snx + sny * sny + snz * snz;
  const B16 has_sn = sl2 > 0.0f;
  const F16 sinv = has_sn.select(InvSqrt(sl2), F16::Zero());
  snx = has_sn.select(snx * sinv, gnx);
  sny = has_sn.select(sny * sinv, gny);
  snz = has_sn.select(snz * sinv, gnz);
  // Double-sided: face both normals towards the viewer.
  const F16 gflip = ((gnx * dx + gny * dy + gnz * dz) > 0.0f).select(F16::Constant(-1.0f), 1.0f);
  gnx *= gflip;
  gny *= gflip;
  gnz *= gflip;
  const F16 sflip = ((snx * gnx + sny * gny + snz * gnz) < 0.0f).select(F16::Constant(-1.0f), 1.0f);
  snx *= sflip;
  sny *= sflip;
  snz *= sflip;
  // Keep the shading normal from facing away from the viewer (bent normals at silhouettes).
  const F16 vx = -dx, vy = -dy, vz = -dz;
  const F16 vn = snx * vx + sny * vy + snz * vz;
  const B16 bend = vn < 0.02f;
  if (bend.any()) {
    const F16 k = (0.02f - vn).max(0.0f);
    const F16 bx = snx + k * vx, by = sny + k * vy, bz = snz + k * vz;
    const F16 binv = 1.0f / (bx * bx + by * by + bz * bz).sqrt();
    snx = bend.select(bx * binv, snx);
    sny = bend.select(by * binv, sny);
    snz = bend.select(bz * binv, snz);
  }
  const Map16 tfar(rh.ray.tfar);
  const F16 posx = Map16(rh.ray.org_x) + tfar * dx;
  const F16 posy = Map16(rh.ray.org_y) + tfar * dy;
  const F16 posz = Map16(rh.ray.org_z) + tfar * dz;
  // Hemisphere ambient: sky above, ground below.
  const F16 ta = 0.5f + 0.5f * sny;
  F16 cr = br * (ta * sky.x() + (1 - ta) * ground.x());
  F16 cg = bg * (ta * sky.y() + (1 - ta) * ground.y());
  F16 cb = bb * (ta * sky.z() + (1 - ta) * ground.z());
  F16 lit_r, lit_g, lit_b, sh_r, sh_g, sh_b;
  F16 kl_r = F16::Zero(), kl_g = F16::Zero(), kl_b = F16::Zero(), vis = F16::Ones();
  F16 so_x = F16::Zero(), so_y = F16::Zero(), so_z = F16::Zero();
  F16 soft_unshadowed = F16::Zero(), ray_vis = F16::Constant(-1.0f);
  B16 soft_cast = B16::Constant(false);

  for (size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    const bool soft = static_cast<int>(li) == soft_light;
    const V3& d = l.dir;
    const F16 nl = snx * d.x() + sny * d.y() + snz * d.z();
    const B16 lit = hit && nl > 0.0f;
    F16 unshadowed = lit.cast<float>();
    if (l.shadows) {
      // A face that turns away from the light is in shadow; the others cast a ray.
      const B16 faces = (gnx * d.x() + gny * d.y() + gnz * d.z()) > 0.0f;
      unshadowed = faces.select(unshadowed, 0.0f);
      const F16 ox = posx + gnx * shadow_eps, oy = posy + gny * shadow_eps,
                oz = posz + gnz * shadow_eps;
      const B16 cast = lit && faces;
      if (soft) {
        so_x = cast.select(ox, 0.0f);
        so_y = cast.select(oy, 0.0f);
        so_z = cast.select(oz, 0.0f);
        soft_cast = cast;
      }
      alignas(64) int svalid[16];
      alignas(64) RTCRay16 sr;
      int nshadow = 0;
      B16 deferred = B16::Constant(false);
      for (int i = 0; i < 16; ++i) {
        svalid[i] = 0;
        if (!cast[i]) continue;
        if (soft && vis_in && vis_in[i] >= 0 && out[i].key == key_in[i]) {
          unshadowed[i] = vis_in[i];
          continue;
        }
        if (soft && defer) {
          deferred[i] = true;
          if (!building_cache) continue;
        }
        svalid[i] = -1;
        ++nshadow;
      }
      if (nshadow > 0) {
        B16 on;
        for (int i = 0; i < 16; ++i) {
          on[i] = svalid[i] != 0;
          if (on[i]) {
            SetShadowLane(sr, i, V3(ox[i], oy[i], oz[i]), d, kInf);
          } else {
            SetShadowLane(sr, i, V3::Zero(), d, 0.0f);
          }
        }
        embree.Occluded16(svalid, EmbreeScene::Target::kAll, &sr);
        shadow_rays.fetch_add(nshadow, std::memory_order_relaxed);
        unshadowed = (on && Map16(sr.tfar) < 0.0f).select(F16::Zero(), unshadowed);
        if (soft) ray_vis = on.select(unshadowed, -1.0f);
      }
      unshadowed = deferred.select(F16::Zero(), unshadowed);
    }
    // Diffuse plus a normalised Blinn-Phong lobe for a dielectric (F0 = 0.04) whose exponent
    // follows the roughness: a documented simplification of glTF's BRDF.
    const F16 hx = d.x() + vx, hy = d.y() + vy, hz = d.z() + vz;
    const F16 h2 = hx * hx + hy * hy + hz * hz;
    const F16 hinv = (h2 > 0.0f).select(InvSqrt(h2), F16::Zero());
    const F16 nh = ((snx * hx + sny * hy + snz * hz) * hinv).max(0.0f);
    const F16 vh = ((vx * hx + vy * hy + vz * hz) * hinv).max(0.0f);
    const F16 m1 = 1.0f - vh, m2 = m1 * m1;
    const F16 fres = 0.04f + 0.96f * m2 * m2 * m1;  // Schlick's Fresnel
    // Schlick's rational approximation of nh^shin (no pow in the inner loop).
    const F16 lobe = nh / (shin - shin * nh + nh);
    const F16 spec = fres * (shin + 8.0f) * 0.125f * lobe;
    const F16 nlc = lit.select(nl, 0.0f);
    const F16 tr = (br * nlc + spec * nlc) * l.radiance.x();
    const F16 tg = (bg * nlc + spec * nlc) * l.radiance.y();
    const F16 tb = (bb * nlc + spec * nlc) * l.radiance.z();
    if (soft) {  // added last, below, so that colour = (the rest) + term * visibility
      kl_r = tr;
      kl_g = tg;
      kl_b = tb;
      vis = hit.select(unshadowed, 1.0f);
      soft_unshadowed = unshadowed;
    } else {
      cr += tr * unshadowed;
      cg += tg * unshadowed;
      cb += tb * unshadowed;
    }
  }
  // The same sums a binary visibility gives (x + term * 0 == x); only the cache keeps them.
  if (building_cache) {
    sh_r = cr;
    sh_g = cg;
    sh_b = cb;
    lit_r = cr + kl_r;
    lit_g = cg + kl_g;
    lit_b = cb + kl_b;
  }
  if (soft_light >= 0) {
    cr += kl_r * soft_unshadowed;
    cg += kl_g * soft_unshadowed;
    cb += kl_b * soft_unshadowed;
  }
  for (int i = 0; i < n; ++i) {
    if (!hit[i]) continue;
    SampleOut& o = out[i];
    o.color = V3(cr[i], cg[i], cb[i]);
    o.key_light = V3(kl_r[i], kl_g[i], kl_b[i]);
    o.vis = vis[i];
    o.normal = V3(snx[i], sny[i], snz[i]);
    o.pos = V3(posx[i], posy[i], posz[i]);
    o.shadow_org = V3(so_x[i], so_y[i], so_z[i]);
    o.cast = soft_cast[i];
    o.ray_vis = ray_vis[i];
    if (building_cache) {
      o.color_lit = V3(lit_r[i], lit_g[i], lit_b[i]);
      o.color_shadowed = V3(sh_r[i], sh_g[i], sh_b[i]);
    }
  }
}

void Renderer::Impl::TraceTile(int tile) {
  ScopedFtzDaz ftz;
  const int tiles_x = (width + kTile - 1) / kTile;
  const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
  const int x1 = std::min(width, x0 + kTile), y1 = std::min(height, y0 + kTile);
  float px[16], py[16], far[16];
  int pix[16];
  bool even_lane[16];
  SampleOut out[16];
  Layers& L = cur;
  int64_t traced = 0;
  // The soft light's shadow rays of the samples with even x + y, traced at the end of the
  // tile in full packets (ResolveShadows does the others).
  std::vector<int> even[2];  // against the whole scene, against the head alone
  for (int by = y0; by < y1; by += kBlock) {
    for (int bx = x0; bx < x1; bx += kBlock) {
      const int block = (by / kBlock) * blocks_x + bx / kBlock;
      if (!trace_mask.bits()[block]) continue;
      const int ex = std::min(bx + kBlock, x1), ey = std::min(by + kBlock, y1);
      if (!primary_mask.bits()[block]) {
        TraceShadowOnly(bx, ex, by, ey, &even[1]);
        continue;
      }
      if (cull.Outside(bx, ex, by, ey)) {
        // No ray of this block can hit anything: background without tracing.
        for (int y = by; y < ey; ++y)
          for (int x = bx; x < ex; ++x) {
            const int p = y * width + x;
            for (int c = 0; c < 3; ++c) {
              L.color1[p * 3 + c] = background_rows[y][c];
              L.normal[p * 3 + c] = 0;
              L.key_light[p * 3 + c] = 0;
            }
            L.key[p] = kMissKey;
            L.depth[p] = kInf;
            L.vis[p] = 1;
            L.head_flag[p] = 0;
            L.cast[p] = 0;
          }
        continue;
      }
      int n = 0;
      for (int y = by; y < ey; ++y)
        for (int x = bx; x < ex; ++x) {
          px[n] = x + 0.5f;
          py[n] = y + 0.5f;
          pix[n] = y * width + x;
          even_lane[n] = ((x + y) & 1) == 0;
          if (cache_ready) far[n] = cache.depth[pix[n]];
          ++n;
        }
      TracePacket(n, px, py, nullptr, nullptr, defer_shadows, out, cache_ready ? far : nullptr);
      traced += n;
      // Raw pointers: the byte stores would make the compiler reload every vector's fields.
      float *color1 = L.color1.data(), *normal = L.normal.data(), *kl = L.key_light.data();
      float *depth = L.depth.data(), *vis = L.vis.data(), *sorg = L.shadow_org.data();
      uint32_t* key = L.key.data();
      uint8_t *head_flag = L.head_flag.data(), *cast = L.cast.data();
      for (int i = 0; i < n; ++i) {
        const int p = pix[i];
        if (out[i].cached) {
          TakeCachedSample(p, even_lane[i], &even[1]);
          continue;
        }
        for (int c = 0; c < 3; ++c) {
          color1[p * 3 + c] = out[i].color[c];
          normal[p * 3 + c] = out[i].normal[c];
          kl[p * 3 + c] = out[i].key_light[c];
          sorg[p * 3 + c] = out[i].shadow_org[c];
        }
        key[p] = out[i].key;
        depth[p] = out[i].depth;
        vis[p] = out[i].vis;
        head_flag[p] = out[i].head ? 1 : 0;
        cast[p] = out[i].cast ? 1 : 0;
        if (out[i].cast && defer_shadows && even_lane[i]) {
          if (building_cache) {
            SetShadowVis(p, out[i].ray_vis, &L.color1[p * 3]);
          } else if (!(out[i].head && SecondLevel(p))) {
            even[0].push_back(p);
          }
        }
        if (building_cache) {
          cache_ray_vis[p] = out[i].ray_vis;
          for (int c = 0; c < 3; ++c) {
            cache_lit[p * 3 + c] = out[i].color_lit[c];
            cache_shadowed[p * 3 + c] = out[i].color_shadowed[c];
            cache_shadow_org[p * 3 + c] = out[i].shadow_org[c];
          }
          if (out[i].key != kMissKey) hit_boxes[block].extend(out[i].pos);
        }
      }
    }
  }
  TraceShadowBatch(even[0], false);
  TraceShadowBatch(even[1], true);
  traced_pixels.fetch_add(traced, std::memory_order_relaxed);
}

// A pixel-centre ray of a primary block that misses the head: the pass-1 values are the
// cache's, the soft light's shadow ray is tested against the head alone where the static
// scene leaves the pixel lit (as in a shadow-only block; with the checkerboard only for even
// pixels, the odd ones are left to ResolveShadows).
void Renderer::Impl::TakeCachedSample(int p, bool even, std::vector<int>* head_batch) {
  CopyPass1Pixel(cache, &cur, static_cast<size_t>(p));
  if (cache.cast[p] && cache_ray_vis[p] > 0 && (even || !defer_shadows)) head_batch->push_back(p);
}

// A block whose camera rays miss the head but whose shadow rays may not: its pass-1 values
// are the cache's except for the soft light, whose shadow ray (the same ray a full trace
// casts) is tested against the head alone where the static scene leaves the pixel lit.
void Renderer::Impl::TraceShadowOnly(int bx, int ex, int by, int ey, std::vector<int>* head_batch) {
  CopyPass1(cache, &cur, width, bx, ex, by, ey);
  if (defer_shadows) {  // the checkerboard: even pixels to the tile's batch, odd ones later
    for (int y = by; y < ey; ++y)
      for (int x = bx + ((bx + y) & 1); x < ex; x += 2) {
        const int p = y * width + x;
        if (cache.cast[p] && cache_ray_vis[p] > 0) head_batch->push_back(p);
      }
    return;
  }
  alignas(64) int valid[16];
  alignas(64) RTCRay16 sr;
  int pix[16], n = 0, nshadow = 0;
  const V3& d = lights[soft_light].dir;
  for (int y = by; y < ey; ++y)
    for (int x = bx; x < ex; ++x, ++n) {
      const int p = y * width + x;
      pix[n] = p;
      valid[n] = 0;
      if (!(cache.vis[p] > 0) || cache.key[p] == kMissKey) continue;
      valid[n] = -1;
      ++nshadow;
      SetShadowLane(sr, n, V3(&cache_shadow_org[p * 3]), d, kInf);
    }
  for (int i = 0; i < 16; ++i) {
    if (i >= n) valid[i] = 0;
    if (!valid[i]) SetShadowLane(sr, i, V3::Zero(), d, 0.0f);
  }
  if (nshadow == 0) return;
  embree.Occluded16(valid, EmbreeScene::Target::kHeadOnly, &sr);
  shadow_rays.fetch_add(nshadow, std::memory_order_relaxed);
  for (int i = 0; i < n; ++i) {
    if (!valid[i] || !(sr.tfar[i] < 0)) continue;
    const int p = pix[i];
    cur.vis[p] = 0;
    for (int c = 0; c < 3; ++c) cur.color1[p * 3 + c] = cache_shadowed[p * 3 + c];
  }
}

// Refinement: the marked pixels (an edge in object, depth or colour) of the tile's blocks
// in the post mask get a fixed pattern of extra samples, adaptively: the first half of the
// pattern everywhere, the second half only where those samples disagree with the pixel's
// centre (another object, or a colour farther than the edge threshold). A pixel marked only
// because its neighbour lies across an edge stops after the first half.
void Renderer::Impl::RefineTile(int tile) {
  ScopedFtzDaz ftz;
  const int tiles_x = (width + kTile - 1) / kTile;
  const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
  const int x1 = std::min(width, x0 + kTile), y1 = std::min(height, y0 + kTile);
  Layers& L = cur;
  const int ns = qs.extra_samples, first = (ns + 1) / 2;
  std::vector<int> todo;
  const uint8_t* flags = L.flags.data();
  for (int y = y0; y < y1; ++y) {
    const int by = y / kBlock;
    for (int bx = x0 / kBlock; bx * kBlock < x1; ++bx) {
      if (!post_mask.Get(bx, by)) continue;
      for (int x = bx * kBlock, xe = std::min(x1, x + kBlock); x < xe; ++x)
        if (flags[y * width + x]) todo.push_back(y * width + x);
    }
  }
  if (todo.empty()) return;
  // Every pixel's samples go through packets in a fixed order; accumulate per pixel.
  std::vector<V3> sum(todo.size(), V3::Zero());
  std::vector<int> hits(todo.size(), 0), taken(todo.size(), 0);
  std::vector<uint8_t> differs(todo.size(), 0);
  const float thr = qs.edge_threshold;
  // Samples k0..k1-1 of the pixels todo[which[j]].
  auto run = [&](const std::vector<int>& which, int k0, int k1) {
    const int per = k1 - k0, total = static_cast<int>(which.size()) * per;
    float px[16], py[16], vin[16];
    uint32_t kin[16];
    int owner[16];
    SampleOut out[16];
    for (int s0 = 0; s0 < total; s0 += 16) {
      const int n = std::min(16, total - s0);
      for (int i = 0; i < n; ++i) {
        const int s = s0 + i, t = which[s / per], k = k0 + s % per;
        const int p = todo[t];
        const auto off = SubpixelOffset(k);
        px[i] = (p % width) + off[0];
        py[i] = (p / width) + off[1];
        vin[i] = Blurs() ? L.vis_blur[p] : -1.0f;
        kin[i] = L.key[p];
        owner[i] = t;
      }
      TracePacket(n, px, py, vin, kin, /*defer=*/false, out);
      for (int i = 0; i < n; ++i) {
        const int t = owner[i], p = todo[t];
        sum[t] += out[i].color;
        hits[t] += out[i].key != kMissKey;
        ++taken[t];
        const V3& c = out[i].color;
        const float luma = std::sqrt(std::max(0.0f, c[0] * 0.3f + c[1] * 0.59f + c[2] * 0.11f));
        if (out[i].key != L.key[p] || std::abs(luma - L.luma[p]) > thr) differs[t] = 1;
        if (building_cache && out[i].key != kMissKey)
          hit_boxes[((p / width) / kBlock) * blocks_x + (p % width) / kBlock].extend(out[i].pos);
      }
    }
  };
  std::vector<int> all(todo.size());
  for (size_t t = 0; t < todo.size(); ++t) all[t] = static_cast<int>(t);
  run(all, 0, first);
  std::vector<int> more;
  for (size_t t = 0; t < todo.size(); ++t)
    if (differs[t]) more.push_back(static_cast<int>(t));
  if (first < ns) run(more, first, ns);
  int64_t samples = 0;
  for (size_t t = 0; t < todo.size(); ++t) {
    const int p = todo[t];
    const float inv = 1.0f / (taken[t] + 1);
    for (int c = 0; c < 3; ++c) L.color[p * 3 + c] = (L.color[p * 3 + c] + sum[t][c]) * inv;
    L.coverage[p] = (L.coverage[p] + hits[t]) * inv;
    L.refined[p] = 1;
    samples += taken[t];
  }
  refined_pixels.fetch_add(static_cast<int64_t>(todo.size()), std::memory_order_relaxed);
  refine_samples.fetch_add(samples, std::memory_order_relaxed);
}

void Renderer::Impl::SetShadowVis(int p, float v, const float* base) {
  cur.vis[p] = v;
  for (int c = 0; c < 3; ++c) cur.color1[p * 3 + c] = base[c] + cur.key_light[p * 3 + c] * v;
}

void Renderer::Impl::TraceShadowBatch(const std::vector<int>& list, bool head_only) {
  if (list.empty()) return;  // also every scene without a shadowed light (soft_light < 0)
  const V3& d = lights[soft_light].dir;
  const std::vector<float>& org = head_only ? cache_shadow_org : cur.shadow_org;
  const std::vector<float>& base = head_only ? cache_shadowed : cur.color1;
  for (size_t s0 = 0; s0 < list.size(); s0 += 16) {
    const int n = static_cast<int>(std::min<size_t>(16, list.size() - s0));
    alignas(64) int valid[16];
    alignas(64) RTCRay16 sr;
    for (int i = 0; i < 16; ++i) {
      valid[i] = i < n ? -1 : 0;
      if (i < n) {
        const float* o = &org[list[s0 + i] * 3];
        SetShadowLane(sr, i, V3(o[0], o[1], o[2]), d, kInf);
      } else {
        SetShadowLane(sr, i, V3::Zero(), d, 0.0f);
      }
    }
    embree.Occluded16(valid, head_only ? EmbreeScene::Target::kHeadOnly : EmbreeScene::Target::kAll,
                      &sr);
    for (int i = 0; i < n; ++i) {
      const int p = list[s0 + i];
      SetShadowVis(p, sr.tfar[i] < 0 ? 0.0f : 1.0f, &base[p * 3]);
    }
    shadow_rays.fetch_add(n, std::memory_order_relaxed);
  }
}

// The checkerboard's second level: the head's pixels with odd x and odd y, whose four
// diagonal neighbours (even x, even y) pass 1 traced. They are the dearest shadow rays (they
// start on the head's surface and walk its BVH), so they are inferred where the neighbours
// agree; the static pixels keep one level, as the cache was made.
void Renderer::Impl::ResolveSecondLevel(int y0, int y1) {
  Layers& L = cur;
  std::vector<int> pending;
  const uint8_t* cast = L.cast.data();
  const uint8_t* head_flag = L.head_flag.data();
  const std::array<int, 4> diagonal = {-width - 1, -width + 1, width - 1, width + 1};
  auto visit = [&](int x0, int x1, int y) {
    if (!(y & 1)) return;
    for (int x = x0 | 1; x < x1; x += 2) {  // odd x, odd y
      const int p = y * width + x;
      if (!cast[p] || !head_flag[p]) continue;
      float v;
      if (x + 1 < width && y + 1 < height && NeighboursAgree(p, diagonal, &v)) {
        SetShadowVis(p, v, &L.color1[p * 3]);
        continue;
      }
      pending.push_back(p);
    }
  };
  if (cache_ready) {
    ForEachSpan(post_mask, y0, y1, visit);
  } else {
    for (int y = y0; y < y1; ++y) visit(0, width, y);
  }
  TraceShadowBatch(pending, false);
}

// The soft light's shadow rays of the centre samples run on a checkerboard (when the shadow
// is filtered): those with even x + y are traced at the end of each tile of pass 1, in full
// packets, except the head's pixels with odd x and odd y (ResolveSecondLevel, first); those
// with odd x + y take the visibility of their four neighbours here when all of them need a
// ray too, hit the same object and agree. Elsewhere the ray decides: traced against the whole
// scene in the blocks where the camera may see the head, against the head alone in the
// blocks only its shadow may reach (the static part is known from the cache), and taken from
// the cache in the rest, which the head cannot change.
void Renderer::Impl::ResolveShadows() {
  if (!defer_shadows && !Blurs()) return;
  Layers& L = cur;
  // The second level first: the odd pixels below read it. Each band reads the rows around
  // it, whose even-even pixels no band writes.
  if (defer_shadows && !building_cache) {
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
      ScopedFtzDaz ftz;
      ResolveSecondLevel(r.begin(), r.end());
    });
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
    ScopedFtzDaz ftz;
    auto blur_rows = [&] {
      if (!Blurs()) return;
      std::vector<double> sum(width + 1), frac(width + 1);
      for (int y = r.begin(); y < r.end(); ++y)
        BlurLine<true>(L.vis.data(), L.vis_tmp.data(), y, sum, frac);
    };
    if (!defer_shadows) {
      blur_rows();
      return;
    }
    std::vector<int> pending[2];  // against the whole scene, against the head alone
    const uint8_t* cast = L.cast.data();
    const uint8_t* head_flag = L.head_flag.data();
    const std::array<int, 4> beside = {-1, 1, -width, width};
    auto visit = [&](int x0, int x1, int y) {
      for (int x = x0 + ((x0 + y + 1) & 1); x < x1; x += 2) {  // odd x + y
        const int p = y * width + x;
        if (!cast[p]) continue;
        const int bx = x / kBlock, by = y / kBlock;
        // Traced this frame against the whole scene: only the head's pixels (the others'
        // pass-1 values are the cache's, even in primary blocks).
        const bool fresh = !cache_ready || head_flag[p];
        const float* base = fresh ? &L.color1[p * 3] : &cache_shadowed[p * 3];
        float v;
        if (x > 0 && y > 0 && x + 1 < width && y + 1 < height && NeighboursAgree(p, beside, &v)) {
          SetShadowVis(p, v, base);
          continue;
        }
        if (building_cache) {
          SetShadowVis(p, cache_ray_vis[p], base);
        } else if (fresh) {
          pending[0].push_back(p);
        } else if (trace_mask.Get(bx, by) && cache_ray_vis[p] > 0) {
          pending[1].push_back(p);
        } else {
          SetShadowVis(p, std::max(0.0f, cache_ray_vis[p]), base);
        }
      }
    };
    if (cache_ready) {
      ForEachSpan(post_mask, r.begin(), r.end(), visit);
    } else {
      for (int y = r.begin(); y < r.end(); ++y) visit(0, width, y);
    }
    TraceShadowBatch(pending[0], false);
    TraceShadowBatch(pending[1], true);
    blur_rows();
  });
}

// Soft shadow edges without noise: the key light's binary visibility from pass 1 is
// filtered in the image with a separable Gaussian that only mixes pixels of the same object
// at similar depth and orientation (a cross-bilateral filter), and the colour takes the
// difference. Windows that are all lit or all shadowed (most of the image) are skipped by a
// prefix-sum test, so the cost is proportional to the penumbra area. Only the post mask's
// pixels are filtered; the others keep their values.
template <bool kRow>
void Renderer::Impl::BlurLine(const float* src, float* dst, int line, std::vector<double>& sum,
                              std::vector<double>& frac) const {
  const int rad = soft_radius_px;
  const float* wts = blur_weights.data();
  // Locals: dst's stores could alias the layers' own fields.
  const uint32_t* key = cur.key.data();
  const float *depth = cur.depth.data(), *normal = cur.normal.data();
  double *psum = sum.data(), *pfrac = frac.data();
  auto similar = [&](int p, int q) {
    if (key[q] != key[p] || key[p] == kMissKey) return false;
    if (std::abs(depth[q] - depth[p]) > 0.02f * depth[p]) return false;
    const float dn = normal[p * 3] * normal[q * 3] + normal[p * 3 + 1] * normal[q * 3 + 1] +
                     normal[p * 3 + 2] * normal[q * 3 + 2];
    return dn > 0.7f;
  };
  // Each run of masked blocks along the line is filtered with prefix sums over the run plus
  // the filter's reach.
  const int len = kRow ? width : height, nb = kRow ? blocks_x : blocks_y, w = width;
  auto idx = [&](int i) { return kRow ? line * w + i : i * w + line; };
  const int bl = line / kBlock;
  auto masked = [&](int b) { return kRow ? post_mask.Get(b, bl) : post_mask.Get(bl, b); };
  for (int b = 0; b < nb;) {
    if (!masked(b)) {
      ++b;
      continue;
    }
    const int first = b;
    while (b < nb && masked(b)) ++b;
    const int a0 = first * kBlock, a1 = std::min(len, b * kBlock);
    const int lo = std::max(0, a0 - rad), hi = std::min(len, a1 + rad);
    psum[0] = pfrac[0] = 0;
    for (int i = lo; i < hi; ++i) {
      const float v = src[idx(i)];
      psum[i - lo + 1] = psum[i - lo] + v;
      pfrac[i - lo + 1] = pfrac[i - lo] + (v > 0.0f && v < 1.0f ? 1 : 0);
    }
    for (int i = a0; i < a1; ++i) {
      const int p = idx(i);
      const int a = std::max(0, i - rad), e = std::min(len - 1, i + rad);
      const double s = psum[e + 1 - lo] - psum[a - lo];
      const double nfrac = pfrac[e + 1 - lo] - pfrac[a - lo];
      if (nfrac == 0 && (s == 0 || s == e - a + 1)) {
        dst[p] = src[p];
        continue;
      }
      float acc = 0, wsum = 0;
      for (int k = a; k <= e; ++k) {
        const int q = idx(k);
        if (q != p && !similar(p, q)) continue;
        const float wk = wts[k - i + rad];
        acc += wk * src[q];
        wsum += wk;
      }
      dst[p] = acc / wsum;
    }
  }
}

void Renderer::Impl::BlurVisibility() {
  Layers& L = cur;
  tbb::parallel_for(tbb::blocked_range<int>(0, width, 4), [&](const tbb::blocked_range<int>& r) {
    std::vector<double> sum(height + 1), frac(height + 1);
    for (int x = r.begin(); x < r.end(); ++x)
      BlurLine<false>(L.vis_tmp.data(), L.vis_blur.data(), x, sum, frac);
  });
}

// The post mask's pixels: the filtered shadow applied to the centre sample's colour, the
// coverage of the centre sample, the edge measure; refinement comes later.
void Renderer::Impl::Combine() {
  Layers& L = cur;
  const bool blur = Blurs();
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
    // Raw pointers: the byte stores below could alias the vectors' own fields.
    const float *vis_blur = L.vis_blur.data(), *vis = L.vis.data();
    const float *color1 = L.color1.data(), *key_light = L.key_light.data();
    const uint32_t* key = L.key.data();
    float *color = L.color.data(), *luma = L.luma.data(), *coverage = L.coverage.data();
    uint8_t *refined = L.refined.data(), *flags = L.flags.data();
    ForEachSpan(post_mask, r.begin(), r.end(), [&](int x0, int x1, int y) {
      for (int p = y * width + x0; p < y * width + x1; ++p) {
        const float dv = blur ? vis_blur[p] - vis[p] : 0.0f;
        for (int c = 0; c < 3; ++c) {
          float v = color1[p * 3 + c];
          if (dv != 0) v += dv * key_light[p * 3 + c];
          color[p * 3 + c] = v;
        }
        const float* c = &color[p * 3];
        luma[p] = std::sqrt(std::max(0.0f, c[0] * 0.3f + c[1] * 0.59f + c[2] * 0.11f));
        coverage[p] = key[p] == kMissKey ? 0.0f : 1.0f;
        refined[p] = 0;
        flags[p] = 0;
      }
    });
  });
}

// Marks pixels whose 3x3 neighbourhood holds another object (or background), or whose
// colour differs from a neighbour by more than the threshold in sqrt space (roughly
// perceptual). Both sides of an edge are marked.
void Renderer::Impl::MarkEdges() {
  Layers& L = cur;
  const float thr = qs.edge_threshold;
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
    const uint32_t* key = L.key.data();  // locals: the flag stores could alias the vectors
    const float* luma = L.luma.data();
    uint8_t* flags = L.flags.data();
    // One pixel, its neighbourhood clipped at the image's border.
    auto mark = [&](int x, int y) {
      const int p = y * width + x;
      const int x0 = std::max(0, x - 1), x1 = std::min(width - 1, x + 1);
      const int y0 = std::max(0, y - 1), y1 = std::min(height - 1, y + 1);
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
    };
    // Four pixels away from the border at once (SSE2), the same test.
    const __m128i miss = _mm_set1_epi32(static_cast<int>(kMissKey));
    const __m128 vthr = _mm_set1_ps(thr);
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7FFFFFFF));
    const __m128i all = _mm_set1_epi32(-1);  // x ^ all = ~x
    const int offsets[8] = {-width - 1, -width, -width + 1, -1, 1, width - 1, width, width + 1};
    auto mark4 = [&](int p) {
      const __m128i k0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(key + p));
      const __m128 l0 = _mm_loadu_ps(luma + p);
      const __m128i hit = _mm_xor_si128(_mm_cmpeq_epi32(k0, miss), all);
      __m128i any = _mm_setzero_si128();
      for (const int o : offsets) {
        const __m128i kq = _mm_loadu_si128(reinterpret_cast<const __m128i*>(key + p + o));
        const __m128 d = _mm_and_ps(_mm_sub_ps(_mm_loadu_ps(luma + p + o), l0), abs_mask);
        const __m128i step = _mm_and_si128(_mm_castps_si128(_mm_cmpgt_ps(d, vthr)), hit);
        const __m128i other = _mm_xor_si128(_mm_cmpeq_epi32(kq, k0), all);
        any = _mm_or_si128(any, _mm_or_si128(step, other));
      }
      const int bits = _mm_movemask_ps(_mm_castsi128_ps(any));
      for (int i = 0; i < 4; ++i) flags[p + i] = (bits >> i) & 1;
    };
    ForEachSpan(post_mask, r.begin(), r.end(), [&](int sx0, int sx1, int y) {
      if (y == 0 || y == height - 1) {
        for (int x = sx0; x < sx1; ++x) mark(x, y);
        return;
      }
      int x = sx0;
      if (x == 0) mark(x++, y);
      for (; x + 4 <= std::min(sx1, width - 1); x += 4) mark4(y * width + x);
      for (; x < sx1; ++x) mark(x, y);
    });
  });
}

// Incremental frames. The scene without the head is rendered once, through the same stages,
// into `cache`. A frame then traces only the blocks whose camera rays may meet the head's
// bounding spheres or whose surface points' shadow rays may (trace mask), recomputes the
// later stages only within their pixel reach of those (post mask), and takes every other
// pixel from the cache: those values are the ones a full frame would compute, because no ray
// behind them comes near the head. Which blocks are traced depends only on the pose, so the
// image stays a function of the pose and the settings.
void Renderer::Impl::BuildCache() {
  cache_ready = false;
  SetPose(Vec3::Zero());
  embree.SetHeadEnabled(false);
  hit_boxes.assign(size_t(blocks_x) * blocks_y, Eigen::AlignedBox3f());
  const size_t np = size_t(width) * height;
  cache_lit.assign(np * 3, 0);
  cache_shadowed.assign(np * 3, 0);
  cache_shadow_org.assign(np * 3, 0);
  cache_ray_vis.assign(np, -1);
  building_cache = true;
  RenderFrame();
  building_cache = false;
  embree.SetHeadEnabled(true);
  cache = cur;
  // Each block's static surface points as seen along the soft light (its shadow rays start a
  // little off the surface: shadow_eps along the normal).
  hit_light.assign(hit_boxes.size(), Eigen::AlignedBox2f());
  if (soft_light >= 0) {
    const Light& l = lights[soft_light];
    const float grow = 2 * shadow_eps + 1e-6f * scene_scale;
    for (size_t b = 0; b < hit_boxes.size(); ++b) {
      if (hit_boxes[b].isEmpty()) continue;
      for (int c = 0; c < 8; ++c) {
        const V3 q = hit_boxes[b].corner(static_cast<Eigen::AlignedBox3f::CornerType>(c));
        hit_light[b].extend(Eigen::Vector2f(q.dot(l.t1), q.dot(l.t2)));
      }
      hit_light[b].min().array() -= grow;
      hit_light[b].max().array() += grow;
    }
  }
  hit_boxes.clear();
  cache_srgb = ImageU8(width, height);
  for (size_t i = 0; i < cache.color.size(); ++i) cache_srgb.data[i] = encoder(cache.color[i]);
  prev_trace.Clear();
  prev_post.Clear();
  cache_ready = true;
}

// The trace mask: the blocks covered by the pixel boxes of the posed head's triangles (camera
// rays), and the blocks whose static surface points fall inside the head's footprint seen
// along the soft light (shadow rays). The post mask adds the later stages' reach.
void Renderer::Impl::ComputeMasks() {
  primary_mask.Clear();
  const std::vector<V3>& head_rest = embree.head_vertices();
  const std::vector<uint32_t>& head_tris = embree.head_triangles();
  const size_t nv = head_rest.size();
  head_px.resize(nv);
  head_light.resize(nv);
  std::atomic<bool> behind{false};
  const Light* l = soft_light >= 0 ? &lights[soft_light] : nullptr;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 2048),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i < r.end(); ++i) {
                        const V3 w = head_rot * head_rest[i] + head_t;
                        if (!camera.Project(w, &head_px[i])) {
                          behind = true;
                          head_px[i] = Eigen::Vector2f::Zero();
                        }
                        if (l) head_light[i] = Eigen::Vector2f(w.dot(l->t1), w.dot(l->t2));
                      }
                    });
  if (behind) {
    primary_mask.SetAll();
    trace_mask = primary_mask;
  } else {
    // The camera's blocks and the light's coverage grid are independent: build both at once,
    // each from two halves of the triangles. One pixel of margin covers rounding in the
    // projection and in the ray directions.
    const std::span<const uint32_t> tris(head_tris);
    const size_t half = 3 * (tris.size() / 6);
    primary_half.Clear();
    tbb::parallel_invoke(
        [&] { MarkTriangleBoxes(head_px, tris.first(half), kBlock, 1.0f, &primary_mask); },
        [&] { MarkTriangleBoxes(head_px, tris.subspan(half), kBlock, 1.0f, &primary_half); },
        [&] {
          if (l) shadow_grid.Build(head_light, head_tris, 128, 1e-4f * scene_scale, 2);
        });
    primary_mask.Add(primary_half);
    trace_mask = primary_mask;
    if (l) {
      tbb::parallel_for(tbb::blocked_range<int>(0, blocks_y, 8),
                        [&](const tbb::blocked_range<int>& r) {
                          for (int by = r.begin(); by < r.end(); ++by)
                            for (int bx = 0; bx < blocks_x; ++bx) {
                              const int b = by * blocks_x + bx;
                              if (primary_mask.bits()[b] || hit_light[b].isEmpty()) continue;
                              if (shadow_grid.AnyInBox(hit_light[b].min(), hit_light[b].max()))
                                trace_mask.Set(bx, by);
                            }
                        });
    }
  }
  post_mask = trace_mask;
  post_mask.Dilate(post_margin_blocks);
}

// Blocks the previous frame computed that this one does not get their cached values back.
void Renderer::Impl::RestoreFromCache() {
  const BlockMask pass1 = prev_trace.Minus(trace_mask), post = prev_post.Minus(post_mask);
  tbb::parallel_for(tbb::blocked_range<int>(0, blocks_y, 4), [&](const tbb::blocked_range<int>& r) {
    for (int by = r.begin(); by < r.end(); ++by) {
      for (int bx = 0; bx < blocks_x; ++bx) {
        const bool a = pass1.Get(bx, by), b = post.Get(bx, by);
        if (!a && !b) continue;
        const int x0 = bx * kBlock, x1 = std::min(width, x0 + kBlock);
        const int y0 = by * kBlock, y1 = std::min(height, y0 + kBlock);
        if (a) CopyPass1(cache, &cur, width, x0, x1, y0, y1);
        if (b) CopyPost(cache, &cur, width, x0, x1, y0, y1);
      }
    }
  });
}

std::vector<int> Renderer::Impl::TilesWith(const BlockMask& mask) const {
  constexpr int kPer = kTile / kBlock;  // blocks per tile side
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  std::vector<uint8_t> any(size_t(tiles_x) * tiles_y, 0);
  const uint8_t* bits = mask.bits().data();
  for (int by = 0; by < blocks_y; ++by)
    for (int bx = 0; bx < blocks_x; ++bx)
      if (bits[by * blocks_x + bx]) any[(by / kPer) * tiles_x + bx / kPer] = 1;
  std::vector<int> list;
  for (int t = 0; t < tiles_x * tiles_y; ++t)
    if (any[t]) list.push_back(t);
  return list;
}

void Renderer::Impl::RenderFrame() {
  shadow_rays = 0;
  refined_pixels = 0;
  refine_samples = 0;
  traced_pixels = 0;
  if (cache_ready) {
    ComputeMasks();
    RestoreFromCache();
  } else {
    primary_mask.SetAll();
    trace_mask.SetAll();
    post_mask.SetAll();
  }
  // Only the tiles with work in them are scheduled (a sixth of them at 640x720): the order
  // of tiles does not change any pixel.
  auto for_tiles = [&](const BlockMask& mask, auto fn) {
    const std::vector<int> list = TilesWith(mask);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, list.size(), 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t k = r.begin(); k < r.end(); ++k) fn(list[k]);
                      });
  };
  for_tiles(trace_mask, [&](int t) { TraceTile(t); });
  ResolveShadows();
  if (Blurs()) BlurVisibility();
  Combine();
  if (qs.extra_samples > 0) {
    MarkEdges();
    for_tiles(post_mask, [&](int t) { RefineTile(t); });
  }
  stats.primary_rays = traced_pixels.load() + refine_samples.load();
  stats.shadow_rays = shadow_rays.load();
  stats.refined_pixels = refined_pixels.load();
  stats.traced_blocks = trace_mask.Count();
  stats.total_blocks = int64_t(blocks_x) * blocks_y;
  prev_trace = trace_mask;
  prev_post = post_mask;
}

void Renderer::Impl::Encode(ImageU8* out) {
  if (out->width != width || out->height != height) *out = ImageU8(width, height);
  uint8_t* dst = out->data.data();
  const std::vector<float>& color = cur.color;
  if (!cache_ready) {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
          for (size_t i = size_t(r.begin()) * width * 3; i < size_t(r.end()) * width * 3; ++i)
            dst[i] = encoder(color[i]);
        });
    return;
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
    const size_t row = size_t(width) * 3;  // the cache's image under everything
    std::copy(cache_srgb.data.begin() + r.begin() * row, cache_srgb.data.begin() + r.end() * row,
              dst + r.begin() * row);
    const SrgbEncoder::Table lut = encoder.table();  // locals: dst's bytes alias the rest
    const float* src = color.data();
    ForEachSpan(post_mask, r.begin(), r.end(), [&](int x0, int x1, int y) {
      for (size_t i = (size_t(y) * width + x0) * 3; i < (size_t(y) * width + x1) * 3; ++i)
        dst[i] = lut(src[i]);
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
  impl->threads = std::max(0, options.threads);
  impl->quality = options.quality.value_or(config.quality);
  impl->qs = SettingsFor(impl->quality);
  impl->incremental = options.incremental;
  impl->checkerboard_shadows = options.checkerboard_shadows;
  HW_ASSIGN_OR_RETURN(impl->scene, LoadGltf(config.gltf));
  if (impl->threads > 0) impl->arena = std::make_unique<tbb::task_arena>(impl->threads);
  Status built;
  impl->InArena([&] { built = impl->Build(); });
  HW_RETURN_IF_ERROR(built);
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

Status Renderer::Render(const Vec3& r, ImageU8* out) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  impl_->InArena([&] {
    impl_->SetPose(r);
    impl_->RenderFrame();
    impl_->Encode(out);
  });
  return Status::Ok();
}

Status Renderer::RenderWithLayers(const Vec3& r, RenderLayers* layers) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  Impl& m = *impl_;
  m.InArena([&] {
    m.SetPose(r);
    m.RenderFrame();
  });
  layers->color = ImageF(m.width, m.height);
  layers->color.data = m.cur.color;
  layers->coverage = m.cur.coverage;
  layers->depth = m.cur.depth;
  layers->normal = m.cur.normal;
  layers->is_head = m.cur.head_flag;
  layers->refined = m.cur.refined;
  return Status::Ok();
}

Status Renderer::TracePrimaryOnly(const Vec3& r, int64_t* hits) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  Impl& m = *impl_;
  std::atomic<int64_t> count{0};
  m.InArena([&] {
    m.SetPose(r);
    const int tiles_x = (m.width + kTile - 1) / kTile;
    const int tiles = tiles_x * ((m.height + kTile - 1) / kTile);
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
                valid[i] = (x < x1 && y < y1) ? -1 : 0;
                SetPacketLane(rh, i, m.camera.pos, m.camera.PixelRay(x + 0.5f, y + 0.5f));
              }
            m.embree.Intersect16(valid, EmbreeScene::Target::kAll, &rh);
            for (int k = 0; k < 16; ++k) local += valid[k] && EmbreeScene::Hit(rh, k);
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
int64_t Renderer::num_triangles() const { return impl_->embree.num_triangles(); }

}  // namespace headwarp::render
