// Renderer: a CPU ray tracer (Embree 3) that draws a glTF head at a given head rotation.
//
//   SceneConfig -> Renderer::Create (load glTF, build each mesh's BVH once, fit the camera)
//   per frame: Render(rotvec) -> set the head instance's rigid transform (no BVH rebuild)
//     -> pass 1: one primary ray per pixel centre in 16-wide packets, shading with key /
//        fill / rim lights (directional; one shadow ray per hit for the shadowed light)
//        and a hemisphere ambient term, in linear light
//     -> soft shadow (default/high quality): the shadowed light's binary visibility is
//        blurred in the image by a cross-bilateral filter whose radius follows the
//        light's angular_radius_deg and the image height (soft_shadow.h); no ray samples
//        the light's disc
//     -> pass 2 (default/high quality): pixels on silhouette, object and shading edges get
//        a fixed pattern of extra samples, which take the filtered visibility (refine.h)
//     -> sRGB 8-bit.
//   Incremental frames (the default) run these stages only on the 4x4 blocks the posed
//   head or its shadow can reach and take the rest from a render without the head made in
//   Create() (incremental.h, docs/render.md); the images equal a full trace bit for bit.
//   render/frame.h says which file holds which stage.
//
// The rotation is the project's convention (core/curve.h): a rotation vector in radians of
// the head relative to the torso in glTF axes (+X subject's left, +Y up, +Z out of the
// face); the scene config maps it onto the model and turns the head about the neck pivot.
//
// Deterministic: the image depends only on the scene, the options and the pose, never on
// the number of threads (tiles are fixed; every pixel's samples are fixed).
// A Renderer is not thread-safe: one Render() at a time (it parallelises internally).
//
//   HW_ASSIGN_OR_RETURN(auto config, render::LoadSceneConfig("scenes/default.json"));
//   HW_ASSIGN_OR_RETURN(auto renderer, render::Renderer::Create(config, {}));
//   ImageU8 frame;
//   HW_RETURN_IF_ERROR(renderer->Render(Vec3(0, DegToRad(20), 0), &frame));
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/image.h"
#include "core/rotation.h"
#include "core/status.h"
#include "render/scene_config.h"

namespace headwarp::render {

struct RenderOptions {
  int width_px = 0;   // 0: the scene config's width
  int height_px = 0;  // 0: the scene config's height
  // > 0: the renderer's own TBB arena of that many threads. 0: none, it runs in the caller's
  // (all hardware threads unless the caller chose fewer), so renderers called from parallel
  // tasks share the caller's threads.
  int threads = 0;
  std::optional<Quality> quality;  // unset: the scene config's quality
  // Incremental frames (incremental.h): trace only the blocks the head can change and take the
  // rest from a render of the scene without the head. The images are the same as with
  // false (tests/render check it bit for bit); false traces every pixel of every frame.
  bool incremental = true;
  // Shadow rays on a checkerboard where the shadow is filtered (default and high quality):
  // pixels with odd x + y take their four neighbours' visibility when those agree, and the
  // head's pixels with odd x and odd y their four diagonal neighbours' (soft_shadow.h).
  // false traces every pixel's ray; the images differ in a few pixels by a
  // level or so (tests/render check it).
  bool checkerboard_shadows = true;
};

// Per-pixel layers for tests and tools, all at the final resolution.
struct RenderLayers {
  ImageF color;                  // linear RGB, before sRGB encoding
  std::vector<float> coverage;   // fraction of the pixel's samples that hit geometry
  std::vector<float> depth;      // hit distance of the pixel-centre ray, +inf on a miss
  std::vector<float> normal;     // world shading normal (xyz) at the pixel centre, 0 on a miss
  std::vector<uint8_t> is_head;  // 1 when the pixel-centre ray hit a part that moves
  std::vector<uint8_t> refined;  // 1 when pass 2 added samples to the pixel
};

// What the last frame traced (incremental frames trace only part of the image).
struct RenderStats {
  int64_t primary_rays = 0;
  int64_t shadow_rays = 0;
  int64_t refined_pixels = 0;
  int64_t traced_blocks = 0;  // 4x4 pixel blocks traced in pass 1
  int64_t total_blocks = 0;
};

class Renderer {
 public:
  static Result<std::unique_ptr<Renderer>> Create(const SceneConfig& config,
                                                  const RenderOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the head at `head_rotvec_rad` into `out_srgb` (resized as needed). A non-finite
  // pose is an error and leaves `out_srgb` untouched.
  Status Render(const Vec3& head_rotvec_rad, ImageU8* out_srgb);
  // The same with the per-pixel layers (slower: copies them out).
  Status RenderWithLayers(const Vec3& head_rotvec_rad, RenderLayers* layers);

  // Pass 1 only: one primary ray per pixel, no shading, no shadows. The reference loop of
  // the benchmark (bench/render_bench.cpp); `hits` counts pixels that hit geometry.
  Status TracePrimaryOnly(const Vec3& head_rotvec_rad, int64_t* hits);

  int width_px() const;
  int height_px() const;
  Quality quality() const;
  const RenderStats& last_stats() const;
  // Triangles in the scene (all meshes).
  int64_t num_triangles() const;

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace headwarp::render
