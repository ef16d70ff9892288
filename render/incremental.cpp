#include "render/incremental.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <atomic>
#include <span>

#include "render/frame.h"

namespace headwarp::render {
namespace {

// Pixels [x0, x1) x [y0, y1) of the image, `width` pixels wide.
struct PixelRect {
  int width, x0, x1, y0, y1;
};

// Copies the rectangle of layers `kLayers` (each with kCh values per pixel) from f to t.
template <int kCh, auto... kLayers>
void CopyLayers(const Layers& f, Layers* t, const PixelRect& r) {
  auto copy = [&](const auto& from, auto& to) {
    for (int y = r.y0; y < r.y1; ++y) {
      const size_t a = (size_t(y) * r.width + r.x0) * kCh, b = (size_t(y) * r.width + r.x1) * kCh;
      std::copy(from.begin() + a, from.begin() + b, to.begin() + a);
    }
  };
  (copy(f.*kLayers, t->*kLayers), ...);
}

// Pass 1's layers.
void CopyPass1(const Layers& f, Layers* t, const PixelRect& r) {
  CopyLayers<3, &Layers::color1, &Layers::key_light, &Layers::normal>(f, t, r);
  CopyLayers<1, &Layers::key, &Layers::depth, &Layers::vis, &Layers::head_flag, &Layers::cast>(f, t,
                                                                                               r);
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

// The later stages' layers.
void CopyPost(const Layers& f, Layers* t, const PixelRect& r) {
  CopyLayers<3, &Layers::color>(f, t, r);
  CopyLayers<1, &Layers::vis_tmp, &Layers::vis_blur, &Layers::luma, &Layers::flags,
             &Layers::coverage, &Layers::refined>(f, t, r);
}

}  // namespace

// The render without the head, through the same stages (incremental.h).
void Renderer::Impl::BuildCache() {
  inc.ready = false;
  SetPose(Vec3::Zero());
  embree.SetHeadEnabled(false);
  inc.hit_boxes.assign(size_t(blocks_x) * blocks_y, Eigen::AlignedBox3f());
  const size_t np = size_t(width) * height;
  inc.cache_lit.assign(np * 3, 0);
  inc.cache_shadowed.assign(np * 3, 0);
  inc.cache_shadow_org.assign(np * 3, 0);
  inc.cache_ray_vis.assign(np, -1);
  inc.building = true;
  RenderFrame();
  inc.building = false;
  BlockFarthestHits();
  embree.SetHeadEnabled(true);
  inc.cache = cur;
  // Each block's static surface points as seen along the soft light (its shadow rays start a
  // little off the surface: shadow_eps along the normal).
  inc.hit_light.assign(inc.hit_boxes.size(), Eigen::AlignedBox2f());
  inc.hit_height.assign(inc.hit_boxes.size(), 0.0f);
  if (soft.light >= 0) {
    const Light& l = shading.lights[soft.light];
    const float grow = 2 * shadow_eps + 1e-6f * embree.scene_scale();
    for (size_t b = 0; b < inc.hit_boxes.size(); ++b) {
      if (inc.hit_boxes[b].isEmpty()) continue;
      for (int c = 0; c < 8; ++c) {
        const V3 q = inc.hit_boxes[b].corner(static_cast<Eigen::AlignedBox3f::CornerType>(c));
        inc.hit_light[b].extend(Eigen::Vector2f(q.dot(l.t1), q.dot(l.t2)));
        inc.hit_height[b] = c == 0 ? q.dot(l.dir) : std::min(inc.hit_height[b], q.dot(l.dir));
      }
      inc.hit_light[b].min().array() -= grow;
      inc.hit_light[b].max().array() += grow;
      inc.hit_height[b] -= grow;
    }
  }
  inc.hit_boxes.clear();
  inc.cache_srgb = ImageU8(width, height);
  for (size_t i = 0; i < inc.cache.color.size(); ++i)
    inc.cache_srgb.data[i] = encoder(inc.cache.color[i]);
  inc.prev_trace.Clear();
  inc.prev_post.Clear();
  inc.ready = true;
}

// Per block, the farthest static hit of its pixel centres (pass 1's, in the depth layer) and
// of every refinement sample position of its pixels (traced here with the packets'
// arithmetic, against the static scene; their hit points join the block's box). Blocks with
// a centre that misses are infinite without tracing.
void Renderer::Impl::BlockFarthestHits() {
  inc.block_far.assign(size_t(blocks_x) * blocks_y, kRayInf);
  tbb::parallel_for(tbb::blocked_range<int>(0, blocks_y, 1), [&](const tbb::blocked_range<int>& r) {
    ScopedFtzDaz ftz;
    for (int by = r.begin(); by < r.end(); ++by) {
      for (int bx = 0; bx < blocks_x; ++bx) {
        const int b = by * blocks_x + bx;
        const int x0 = bx * kBlock, x1 = std::min(width, x0 + kBlock);
        const int y0 = by * kBlock, y1 = std::min(height, y0 + kBlock);
        float far = 0;
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) far = std::max(far, cur.depth[size_t(y) * width + x]);
        for (int k = 0; k < qs.extra_samples && far < kRayInf; ++k) {
          const auto off = SubpixelOffset(k);
          alignas(64) int valid[16];
          alignas(64) RTCRayHit16 rh;
          F16 fx, fy;
          int n = 0;
          for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x, ++n) {
              fx[n] = x + off[0];
              fy[n] = y + off[1];
            }
          for (int i = 0; i < 16; ++i) {
            valid[i] = i < n ? -1 : 0;
            if (i >= n) fx[i] = fy[i] = 0.5f;
          }
          F16 dx, dy, dz;
          camera.PixelRays16(fx, fy, &dx, &dy, &dz);
          const V3& o = camera.pos;
          SetRayPacket(rh.ray, F16::Constant(o.x()), F16::Constant(o.y()), F16::Constant(o.z()), dx,
                       dy, dz, F16::Constant(kRayInf));
          for (int i = 0; i < 16; ++i) {
            rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
          }
          embree.Intersect16(valid, EmbreeScene::Target::kAll, &rh);
          for (int i = 0; i < n; ++i) {
            if (!EmbreeScene::Hit(rh, i)) {
              far = kRayInf;
              break;
            }
            far = std::max(far, rh.ray.tfar[i]);
            inc.hit_boxes[b].extend(o + rh.ray.tfar[i] * V3(dx[i], dy[i], dz[i]));
          }
        }
        inc.block_far[b] = far;
      }
    }
  });
}

// The trace mask: the blocks covered by the pixel boxes of the posed head's triangles (camera
// rays), and the blocks whose static surface points fall inside the head's footprint seen
// along the soft light (shadow rays). The post mask adds the later stages' reach.
void Renderer::Impl::ComputeMasks() {
  primary_mask.Clear();
  const std::vector<V3>& head_rest = embree.head_vertices();
  const std::vector<uint32_t>& head_tris = embree.head_triangles();
  const size_t nv = head_rest.size();
  inc.head_px.resize(nv);
  inc.head_light.resize(nv);
  inc.head_height.resize(nv);
  inc.head_near.resize(nv);
  std::atomic<bool> behind{false};
  const Light* l = soft.light >= 0 ? &shading.lights[soft.light] : nullptr;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 2048),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t i = r.begin(); i < r.end(); ++i) {
                        const V3 w = head_rot * head_rest[i] + head_t;
                        if (!camera.Project(w, &inc.head_px[i])) {
                          behind = true;
                          inc.head_px[i] = Eigen::Vector2f::Zero();
                        }
                        if (l) {
                          inc.head_light[i] = Eigen::Vector2f(w.dot(l->t1), w.dot(l->t2));
                          inc.head_height[i] = w.dot(l->dir);
                        }
                        inc.head_near[i] = (w - camera.pos).norm();
                      }
                    });
  // Each vertex's distance less its longest edge: every point of a triangle lies within its
  // longest edge of each of its vertices.
  std::vector<float>& edge = inc.head_edge;
  edge.assign(nv, 0.0f);
  for (size_t t = 0; t + 2 < head_tris.size(); t += 3) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = head_tris[t + k], b = head_tris[t + (k + 1) % 3];
      const float len = (head_rot * (head_rest[a] - head_rest[b])).norm();
      edge[a] = std::max(edge[a], len);
      edge[b] = std::max(edge[b], len);
    }
  }
  for (size_t i = 0; i < nv; ++i) inc.head_near[i] -= edge[i] * (1 + 1e-4f);
  if (behind) {
    primary_mask.SetAll();
    trace_mask = primary_mask;
  } else {
    // The camera's blocks and the light's coverage grid are independent: build both at once,
    // each from two halves of the triangles. One pixel of margin covers rounding in the
    // projection and in the ray directions.
    const std::span<const uint32_t> tris(head_tris);
    const size_t half = 3 * (tris.size() / 6);
    inc.primary_half.Clear();
    tbb::parallel_invoke(
        [&] {
          MarkTriangleBoxes(inc.head_px, tris.first(half), kBlock, 1.0f, &primary_mask,
                            inc.head_near.data(), inc.block_far.data());
        },
        [&] {
          MarkTriangleBoxes(inc.head_px, tris.subspan(half), kBlock, 1.0f, &inc.primary_half,
                            inc.head_near.data(), inc.block_far.data());
        },
        [&] {
          if (l)
            inc.shadow_grid.Build(inc.head_light, head_tris, 128, 1e-4f * embree.scene_scale(), 2,
                                  inc.head_height);
        });
    primary_mask.Add(inc.primary_half);
    trace_mask = primary_mask;
    if (l) {
      tbb::parallel_for(
          tbb::blocked_range<int>(0, blocks_y, 8), [&](const tbb::blocked_range<int>& r) {
            for (int by = r.begin(); by < r.end(); ++by)
              for (int bx = 0; bx < blocks_x; ++bx) {
                const int b = by * blocks_x + bx;
                if (primary_mask.bits()[b] || inc.hit_light[b].isEmpty()) continue;
                if (inc.shadow_grid.AnyInBox(inc.hit_light[b].min(), inc.hit_light[b].max(),
                                             inc.hit_height[b]))
                  trace_mask.Set(bx, by);
              }
          });
    }
  }
  post_mask = trace_mask;
  post_mask.Dilate(inc.post_margin_blocks);
}

// Blocks the previous frame computed that this one does not get their cached values back.
void Renderer::Impl::RestoreFromCache() {
  const BlockMask pass1 = inc.prev_trace.Minus(trace_mask), post = inc.prev_post.Minus(post_mask);
  tbb::parallel_for(tbb::blocked_range<int>(0, blocks_y, 4), [&](const tbb::blocked_range<int>& r) {
    for (int by = r.begin(); by < r.end(); ++by) {
      for (int bx = 0; bx < blocks_x; ++bx) {
        const bool a = pass1.Get(bx, by), b = post.Get(bx, by);
        if (!a && !b) continue;
        const int x0 = bx * kBlock, x1 = std::min(width, x0 + kBlock);
        const int y0 = by * kBlock, y1 = std::min(height, y0 + kBlock);
        if (a) CopyPass1(inc.cache, &cur, {width, x0, x1, y0, y1});
        if (b) CopyPost(inc.cache, &cur, {width, x0, x1, y0, y1});
      }
    }
  });
}

// A pixel-centre ray of a primary block that misses the head: the pass-1 values are the
// cache's, the soft light's shadow ray is tested against the head alone where the static
// scene leaves the pixel lit (as in a shadow-only block; with the checkerboard only for even
// pixels, the odd ones are left to ResolveShadows).
void Renderer::Impl::TakeCachedSample(int p, bool even, std::vector<int>* head_batch) {
  CopyPass1Pixel(inc.cache, &cur, static_cast<size_t>(p));
  if (inc.cache.cast[p] && inc.cache_ray_vis[p] > 0 && (even || !soft.checkerboard))
    head_batch->push_back(p);
}

// A block whose camera rays miss the head but whose shadow rays may not: its pass-1 values
// are the cache's except for the soft light, whose shadow ray (the same ray a full trace
// casts) is tested against the head alone where the static scene leaves the pixel lit.
void Renderer::Impl::TraceShadowOnly(int bx, int ex, int by, int ey, std::vector<int>* head_batch) {
  CopyPass1(inc.cache, &cur, {width, bx, ex, by, ey});
  if (soft.checkerboard) {  // the checkerboard: even pixels to the tile's batch, odd ones later
    for (int y = by; y < ey; ++y)
      for (int x = bx + ((bx + y) & 1); x < ex; x += 2) {
        const int p = y * width + x;
        if (inc.cache.cast[p] && inc.cache_ray_vis[p] > 0) head_batch->push_back(p);
      }
    return;
  }
  alignas(64) int valid[16];
  alignas(64) RTCRay16 sr;
  int pix[16], n = 0, nshadow = 0;
  const V3& d = shading.lights[soft.light].dir;
  for (int y = by; y < ey; ++y)
    for (int x = bx; x < ex; ++x, ++n) {
      const int p = y * width + x;
      pix[n] = p;
      valid[n] = 0;
      if (!(inc.cache.vis[p] > 0) || inc.cache.key[p] == kMissKey) continue;
      valid[n] = -1;
      ++nshadow;
      SetShadowLane(sr, n, V3(&inc.cache_shadow_org[p * 3]), d, kRayInf);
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
    for (int c = 0; c < 3; ++c) cur.color1[p * 3 + c] = inc.cache_shadowed[p * 3 + c];
  }
}

}  // namespace headwarp::render
