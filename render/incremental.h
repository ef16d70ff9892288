// Incremental frames: trace only what the head can change. The scene without the head is
// rendered once in Create(), through the same stages, into a cache. A frame then traces only
// the blocks whose camera rays may meet the posed head's triangles or whose surface points'
// shadow rays may (the trace mask), recomputes the later stages only within their pixel reach
// of those (the post mask), and takes every other pixel from the cache: those values are the
// ones a full frame would compute, because no ray behind them comes near the head. Which
// blocks are traced depends only on the pose, so the image stays a function of the pose and
// the settings (tests/render check it bit for bit against full frames).
//
//   Create: BuildCache (the head disabled; each block's static surface points, seen along the
//     soft light, and the farthest of them along its camera rays)
//   per frame (incremental.cpp): ComputeMasks (region.h: the head's triangles' pixel boxes,
//     its footprint seen along the light) -> RestoreFromCache (blocks the last frame computed
//     and this one does not) -> pass 1: TakeCachedSample / TraceShadowOnly (head-only rays)
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/image.h"
#include "render/layers.h"
#include "render/region.h"

namespace headwarp::render {

struct Incremental {
  bool enabled = true;    // RenderOptions::incremental
  bool ready = false;     // the cache holds the render without the head
  bool building = false;  // rendering the cache: collect the cache-only layers
  Layers cache;           // the frame's layers of the scene without the head
  // Cache-only layers of the centre samples: the colour with the soft light lit and
  // shadowed, and where its shadow ray starts.
  std::vector<float> cache_lit, cache_shadowed, cache_shadow_org;
  // The soft light's shadow ray of every centre sample of the scene without the head (1 lit,
  // 0 occluded, -1 none needed).
  std::vector<float> cache_ray_vis;
  ImageU8 cache_srgb;                                // the cache's image
  int post_margin_blocks = 0;                        // the later stages' pixel reach, in blocks
  std::vector<Eigen::Vector2f> head_px, head_light;  // per frame: in pixels, in the light plane
  std::vector<float> head_height;                    // per frame: along the light, towards it
  // Per frame, per head vertex: a lower bound on the camera distance of every point of its
  // triangles (its own distance less its longest edge).
  std::vector<float> head_near, head_edge;
  // Per block: the farthest static hit of every camera ray the renderer can cast through it
  // (pixel centres and refinement samples; infinite where one misses). A head triangle
  // nearer than that nowhere is hidden there behind the static scene.
  std::vector<float> block_far;
  std::vector<Eigen::AlignedBox3f> hit_boxes;  // per block: the static surface points it sees
  std::vector<Eigen::AlignedBox2f> hit_light;  // the same in the soft light's plane
  std::vector<float> hit_height;    // and their lowest point along the light (shadow rays rise)
  CoverageGrid shadow_grid;         // the posed head seen along the soft light
  BlockMask prev_trace, prev_post;  // the previous frame's trace and post masks
  BlockMask primary_half;           // the second half of the head's triangles, marked at once
};

}  // namespace headwarp::render
