// The renderer's frame state, shared by its stage files (internal to render/): the
// per-pixel layers of a frame and Renderer::Impl, which holds one object per stage and runs
// them in order. Where each stage lives:
//
//   renderer.cpp      the public API; Build's order (scene, shading, geometry, camera, soft
//                     shadow, refinement, cache); a frame's order (pose, masks, pass 1 over
//                     tiles, shadows, filter, combine, edges, refinement, sRGB)
//   embree_scene.*    Embree's device, scenes and instances; the packets' lane set-up, the
//                     trace and occlusion queries, ties at touching surfaces
//   camera.*          the camera fit, pixel rays, the projection culling and masks share
//   shading.*         materials, lights, textures, the 16-lane BRDF; TracePacket (one
//                     packet of samples: camera rays -> hits -> normals -> lights)
//   soft_shadow.*     the soft shadow's parameters, the checkerboard resolve, the filter
//   refine.*          quality settings, the combined colour, edge marks, refinement
//   incremental.*     the render without the head, the masks of a frame, restoring blocks
#pragma once

#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "render/camera.h"
#include "render/embree_scene.h"
#include "render/incremental.h"
#include "render/layers.h"
#include "render/refine.h"
#include "render/renderer.h"
#include "render/shading.h"
#include "render/skinned_scene.h"
#include "render/soft_shadow.h"

namespace headwarp::render {

// One sample of a packet (TracePacket's output).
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

struct Renderer::Impl {
  // Fixed in Create().
  SceneConfig config;
  int width = 0, height = 0, threads = 1;
  int blocks_x = 0, blocks_y = 0;  // the kBlock grid over the image
  Quality quality = Quality::kDefault;
  QualitySettings qs;        // refine.h
  EmbreeScene embree;        // embree_scene.h
  Camera camera;             // camera.h
  Shading shading;           // shading.h
  SoftShadow soft;           // soft_shadow.h
  float shadow_eps = 1e-4f;  // shadow rays start this far off the surface (world units)
  // Per surface key: != 0 where the material draws a texture map (base colour, metal-rough
  // or normal) through coordinates the surface has. Texture detail is filtered in the
  // lookups (mip levels), so the edge marks there ignore colour steps and look for depth
  // steps instead (refine.cpp).
  std::vector<uint8_t> textured_surface;
  Incremental inc;  // incremental.h: the cache, the masks, the incremental mode
  // A rigged model (config.rig): the moving pieces, skinned per frame (skinned_scene.h).
  std::optional<SkinnedScene> skinned;

  // This frame's pose, culling rectangle and layers.
  Eigen::Matrix3f head_rot = Eigen::Matrix3f::Identity();
  Eigen::Vector3f head_t = Eigen::Vector3f::Zero();
  CullRect cull;
  Layers cur;
  // Blocks whose camera rays may meet the head (primary), those plus the blocks whose shadow
  // rays may (trace), and their reach (post); all blocks in a full frame.
  BlockMask primary_mask, trace_mask, post_mask;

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

  // renderer.cpp: Create's stages, then a frame's.
  Status Build(LoadedScene scene, bool checkerboard_shadows);
  void SetPose(const Vec3& r);
  void RenderFrame();
  void TraceTile(int tile);  // pass 1 over one tile's traced blocks
  // Pass 1's values of the pixels [bx, ex) x [by, ey) where no ray can hit anything.
  void FillBackground(int bx, int ex, int by, int ey);
  [[gnu::always_inline]] inline void StoreSample(int p, int block, bool even, const SampleOut& o,
                                                 std::vector<int>* even_batch);
  void Encode(ImageU8* out);
  // The tiles (row-major over the image) that hold a block of `mask`.
  std::vector<int> TilesWith(const BlockMask& mask) const;
  // Calls fn(x0, x1, y) for each row span of pixels inside the blocks of `mask` on rows
  // [y_begin, y_end).
  template <typename Fn>
  void ForEachSpan(const BlockMask& mask, int y_begin, int y_end, Fn fn) const;

  // shading.cpp. A packet of up to 16 samples at image positions `px`, `py`; writes colour
  // and hit information per sample. `vis_in[i]` >= 0 gives the soft-shadowed light's
  // visibility for lane i (no shadow ray) when the lane hits object `key_in[i]`. `defer`
  // leaves that light's visibility to the checkerboard (vis 0 and `color` without the term
  // for now; TraceShadowBatch and ResolveShadows set it); while building the cache the ray is
  // traced anyway and reported in `ray_vis`. With `far`, the rays are traced against the head
  // alone up to far[i] (the cache's static hit of that pixel centre): a lane that misses the
  // head there is only marked `cached`, since a full trace would find the cache's sample.
  void TracePacket(int n, const float* px, const float* py, const float* vis_in,
                   const uint32_t* key_in, bool defer, SampleOut* out, const float* far = nullptr);

  // soft_shadow.cpp. The checkerboard's head pixels with odd x and odd y (when shadows are
  // deferred): their four diagonal neighbours (even x, even y) are traced first.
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
  bool NeighboursAgree(int p, const std::array<int, 4>& offsets, float* v) const;
  // The soft light's visibility v of centre sample p: colour = base + term * v.
  void SetShadowVis(int p, float v, const float* base);
  // Traces the shadow rays of the centre samples `list` (against the head alone from the
  // cache's origins, or against the whole scene from this frame's) and sets their visibility.
  void TraceShadowBatch(const std::vector<int>& list, bool head_only);
  // The shadow filter's column pass (its row pass runs in ResolveShadows).
  void BlurVisibility();

  // refine.cpp.
  void Combine();
  void MarkEdges();
  void RefineTile(int tile);

  // incremental.cpp.
  void BuildCache();
  void BlockFarthestHits();  // inc.block_far, in BuildCache
  void ComputeMasks();
  void RestoreFromCache();
  // A block whose camera rays miss the head but whose shadow rays may not. With the
  // checkerboard, appends the block's even pixels that need the head-only ray to
  // `head_batch` instead of tracing them.
  void TraceShadowOnly(int bx, int ex, int by, int ey, std::vector<int>* head_batch);
  // A primary block's centre sample p that missed the head (TracePacket's `cached`); even:
  // x + y is even. Appends p to `head_batch` when its head-only shadow ray is needed.
  void TakeCachedSample(int p, bool even, std::vector<int>* head_batch);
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

}  // namespace headwarp::render
