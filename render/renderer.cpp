// The renderer's public API and the order of its stages (renderer.h; frame.h says which
// file holds which stage). Layout of the work per frame:
//   - two instanced scenes: the static parts (identity) and the head (rigid transform per
//     frame); each mesh's BVH is built once in Create(), a frame only re-commits the top scene
//     (embree_scene.h);
//   - fixed 32x32 tiles over TBB, in a task arena of `threads` (the caller's when 0); 4x4
//     pixel blocks are traced as 16-wide packets (rtcIntersect16) and their shadow rays as
//     16-wide occlusion packets;
//   - every per-pixel value depends only on that pixel's fixed samples, so the image is the
//     same for any thread count.
#include "render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <string>

#include "core/limits.h"
#include "render/frame.h"
#include "render/gltf_scene.h"

namespace headwarp::render {

// Create's stages in order: which primitives move, shading (materials, lights, background),
// geometry, camera, soft shadow, refinement settings and the block grid, the cache.
Status Renderer::Impl::Build(LoadedScene scene, bool checkerboard_shadows) {
  if (config.rig) {
    HW_ASSIGN_OR_RETURN(SkinnedScene prepared, SkinnedScene::Prepare(config, &scene));
    skinned = std::move(prepared);
  } else {
    HW_RETURN_IF_ERROR(SetMorphWeights(config.morph_weights, config.config_path, &scene));
    BakeSkins(PoseScene(scene, {}), &scene);  // a skinned model without a rig: its rest pose
  }
  // "*" makes the whole scene the moving part (generic models, tests).
  const bool all_move = config.head_node == "*";
  const int head = all_move || skinned ? -1 : scene.FindNode(config.head_node);
  if (head < 0 && !all_move && !skinned) {
    std::string names;
    for (const Node& n : scene.nodes) {
      if (!n.name.empty()) names += (names.empty() ? "" : ", ") + ("'" + n.name + "'");
    }
    return NotFound(
        config.config_path.string(),
        "head.node '" + config.head_node + "' is not a node of " + scene.path.string(),
        "use one of its node names: " + (names.empty() ? std::string("(none named)") : names));
  }
  HW_ASSIGN_OR_RETURN(shading,
                      Shading::Create(config, scene.materials, std::move(scene.textures), height));
  EmbreeBuildOptions geometry;
  geometry.moves.resize(scene.primitives.size());
  geometry.surface.resize(scene.primitives.size());
  for (size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    geometry.moves[pi] =
        skinned ? skinned->moves()[pi] : all_move || scene.IsUnder(scene.primitives[pi].node, head);
    geometry.surface[pi] =
        static_cast<uint32_t>(skinned ? skinned->source(static_cast<int>(pi)) : pi);
  }
  geometry.default_material = shading.default_material();
  textured_surface.assign(scene.primitives.size(), 0);
  for (size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const Primitive& prim = scene.primitives[pi];
    const ShadeMaterial& m =
        shading.materials[prim.material >= 0 ? prim.material : shading.default_material()];
    auto has_set = [&](int texture, int set) {
      if (texture < 0 || set < 0) return false;
      if (set == 0 && !prim.uvs.empty()) return true;
      return set < static_cast<int>(prim.texcoords.size()) && !prim.texcoords[set].empty();
    };
    if (has_set(m.texture, m.texcoord) || has_set(m.mr_texture, m.mr_texcoord) ||
        has_set(m.normal_texture, m.normal_texcoord))
      textured_surface[geometry.surface[pi]] = 1;
  }
  for (const ShadeMaterial& m : shading.materials) {
    geometry.normal_texcoord.push_back(m.normal_texture >= 0 ? m.normal_texcoord : -1);
    AlphaCutout& a = geometry.cutout.emplace_back();
    a.enabled = m.alpha_mask;
    a.factor = m.alpha_factor;
    a.cutoff = m.alpha_cutoff;
    a.texture = m.alpha_texture >= 0 ? &shading.textures[m.alpha_texture] : nullptr;
    a.texcoord = m.texcoord;
  }
  geometry.deforming_head = skinned.has_value();
  HW_ASSIGN_OR_RETURN(embree, EmbreeScene::Build(scene, std::move(geometry)));
  if (embree.head_bounds().isEmpty()) {
    return InvalidInput(
        config.config_path.string(),
        "head.node '" + config.head_node + "' has no triangles under it in " + scene.path.string(),
        "name the node that holds the head mesh (or its parent)");
  }
  shadow_eps = 2e-5f * embree.scene_scale();
  HW_ASSIGN_OR_RETURN(camera, Camera::Create(config.camera, embree.head_bounds(), width, height,
                                             config.config_path.string()));
  HW_ASSIGN_OR_RETURN(soft, SoftShadow::Derive(config, height, quality, checkerboard_shadows));
  cur.Resize(size_t(width) * height);
  // The block grid, and the later stages' reach from a pixel (the checkerboard's neighbours,
  // the shadow filter, the edge marks) in blocks: how far the post mask grows.
  blocks_x = (width + kBlock - 1) / kBlock;
  blocks_y = (height + kBlock - 1) / kBlock;
  const int reach_px = soft.reach_px() + (qs.extra_samples > 0 ? 1 : 0);
  inc.post_margin_blocks = (reach_px + kBlock - 1) / kBlock;
  primary_mask = trace_mask = post_mask = inc.prev_trace = inc.prev_post = inc.primary_half =
      BlockMask(blocks_x, blocks_y);
  if (inc.enabled) BuildCache();
  return Status::Ok();
}

void Renderer::Impl::SetPose(const Vec3& r) {
  const Vec3 model_r = config.gain * (config.axes * r);
  if (skinned) {
    // The moving pieces skinned at this pose into their vertex buffers (refitted); the head
    // instance keeps the identity and the masks project the posed vertices.
    const ScenePose pose = skinned->Pose(model_r);
    embree.SetHeadVertices(
        [&](int primitive, float* positions, float* normals) {
          skinned->PosePiece(primitive, pose, positions, normals);
        },
        /*head_only_too=*/inc.enabled);
    head_rot.setIdentity();
    head_t.setZero();
    cull = CullRectOf(camera, embree.static_bounds(), embree.head_bounds(), Mat3::Identity(),
                      Eigen::Vector3d::Zero());
    return;
  }
  const Mat3 rot = MatrixFromRotVec(model_r);
  const Eigen::Vector3d t = config.pivot - rot * config.pivot;
  // The head alone too (incremental frames), for shadow-only blocks.
  embree.SetHeadTransform(rot, t, /*head_only_too=*/inc.enabled);
  head_rot = rot.cast<float>();
  head_t = t.cast<float>();
  cull = CullRectOf(camera, embree.static_bounds(), embree.head_bounds(), rot, t);
}

// A frame's stages in order.
void Renderer::Impl::RenderFrame() {
  shadow_rays = 0;
  refined_pixels = 0;
  refine_samples = 0;
  traced_pixels = 0;
  if (inc.ready) {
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
  if (soft.Blurs()) BlurVisibility();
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
  inc.prev_trace = trace_mask;
  inc.prev_post = post_mask;
}

// Pass 1 over one tile: the traced blocks' centre samples. Shadow-only blocks and samples
// that miss the head take the cache's values (incremental.cpp); blocks outside the culling
// rectangle the background.
void Renderer::Impl::TraceTile(int tile) {
  ScopedFtzDaz ftz;
  const int tiles_x = (width + kTile - 1) / kTile;
  const int x0 = (tile % tiles_x) * kTile, y0 = (tile / tiles_x) * kTile;
  const int x1 = std::min(width, x0 + kTile), y1 = std::min(height, y0 + kTile);
  float px[16], py[16], far[16];
  int pix[16];
  bool even_lane[16];
  SampleOut out[16];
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
        FillBackground(bx, ex, by, ey);  // no ray of this block can hit anything
        continue;
      }
      int n = 0;
      for (int y = by; y < ey; ++y)
        for (int x = bx; x < ex; ++x) {
          px[n] = x + 0.5f;
          py[n] = y + 0.5f;
          pix[n] = y * width + x;
          even_lane[n] = ((x + y) & 1) == 0;
          if (inc.ready) far[n] = inc.cache.depth[pix[n]];
          ++n;
        }
      TracePacket(n, px, py, nullptr, nullptr, soft.checkerboard, out, inc.ready ? far : nullptr);
      traced += n;
      for (int i = 0; i < n; ++i) {
        const int p = pix[i];
        if (out[i].cached) {
          TakeCachedSample(p, even_lane[i], &even[1]);
          continue;
        }
        StoreSample(p, block, even_lane[i], out[i], &even[0]);
      }
    }
  }
  TraceShadowBatch(even[0], false);
  TraceShadowBatch(even[1], true);
  traced_pixels.fetch_add(traced, std::memory_order_relaxed);
}

void Renderer::Impl::FillBackground(int bx, int ex, int by, int ey) {
  Layers& L = cur;
  for (int y = by; y < ey; ++y)
    for (int x = bx; x < ex; ++x) {
      const int p = y * width + x;
      for (int c = 0; c < 3; ++c) {
        L.color1[p * 3 + c] = shading.background_rows[y][c];
        L.normal[p * 3 + c] = 0;
        L.key_light[p * 3 + c] = 0;
      }
      L.key[p] = kMissKey;
      L.depth[p] = kRayInf;
      L.vis[p] = 1;
      L.head_flag[p] = 0;
      L.cast[p] = 0;
    }
}

// Pass 1's values of centre sample p (in `block`) from its traced sample; with the
// checkerboard, an even pixel's shadow ray joins `even_batch` (traced at the tile's end).
inline void Renderer::Impl::StoreSample(int p, int block, bool even, const SampleOut& o,
                                        std::vector<int>* even_batch) {
  Layers& L = cur;
  // Raw pointers: the byte stores would make the compiler reload every vector's fields.
  float *color1 = L.color1.data(), *normal = L.normal.data(), *kl = L.key_light.data();
  float *depth = L.depth.data(), *vis = L.vis.data(), *sorg = L.shadow_org.data();
  uint32_t* key = L.key.data();
  uint8_t *head_flag = L.head_flag.data(), *cast = L.cast.data();
  for (int c = 0; c < 3; ++c) {
    color1[p * 3 + c] = o.color[c];
    normal[p * 3 + c] = o.normal[c];
    kl[p * 3 + c] = o.key_light[c];
    sorg[p * 3 + c] = o.shadow_org[c];
  }
  key[p] = o.key;
  depth[p] = o.depth;
  vis[p] = o.vis;
  head_flag[p] = o.head ? 1 : 0;
  cast[p] = o.cast ? 1 : 0;
  if (o.cast && soft.checkerboard && even) {
    if (inc.building) {
      SetShadowVis(p, o.ray_vis, &L.color1[p * 3]);
    } else if (!(o.head && SecondLevel(p))) {
      even_batch->push_back(p);
    }
  }
  if (inc.building) {
    inc.cache_ray_vis[p] = o.ray_vis;
    for (int c = 0; c < 3; ++c) {
      inc.cache_lit[p * 3 + c] = o.color_lit[c];
      inc.cache_shadowed[p * 3 + c] = o.color_shadowed[c];
      inc.cache_shadow_org[p * 3 + c] = o.shadow_org[c];
    }
    if (o.key != kMissKey) inc.hit_boxes[block].extend(o.pos);
  }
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

void Renderer::Impl::Encode(ImageU8* out) {
  if (out->width != width || out->height != height) *out = ImageU8(width, height);
  uint8_t* dst = out->data.data();
  const std::vector<float>& color = cur.color;
  if (!inc.ready) {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
          for (size_t i = size_t(r.begin()) * width * 3; i < size_t(r.end()) * width * 3; ++i)
            dst[i] = encoder(color[i]);
        });
    return;
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 16), [&](const tbb::blocked_range<int>& r) {
    const size_t row = size_t(width) * 3;  // the cache's image under everything
    std::copy(inc.cache_srgb.data.begin() + r.begin() * row,
              inc.cache_srgb.data.begin() + r.end() * row, dst + r.begin() * row);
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
  if (impl->width < limits::kMinImageSidePx || impl->height < limits::kMinImageSidePx ||
      impl->width > limits::kMaxImageSidePx || impl->height > limits::kMaxImageSidePx ||
      int64_t{impl->width} * impl->height > limits::kMaxImagePixels) {
    return InvalidInput(config.config_path.string(),
                        "image size " + std::to_string(impl->width) + "x" +
                            std::to_string(impl->height) + " is out of range: each side " +
                            std::to_string(limits::kMinImageSidePx) + " to " +
                            std::to_string(limits::kMaxImageSidePx) + " pixels, at most " +
                            std::to_string(limits::kMaxImagePixels) + " pixels in all");
  }
  impl->threads = std::max(0, options.threads);
  impl->quality = options.quality.value_or(config.quality);
  impl->qs = SettingsFor(impl->quality);
  impl->inc.enabled = options.incremental;
  HW_ASSIGN_OR_RETURN(LoadedScene scene, LoadGltf(config.gltf));
  if (impl->threads > 0) impl->arena = std::make_unique<tbb::task_arena>(impl->threads);
  Status built;
  impl->InArena([&] { built = impl->Build(std::move(scene), options.checkerboard_shadows); });
  HW_RETURN_IF_ERROR(built);
  return std::unique_ptr<Renderer>(new Renderer(std::move(impl)));
}

namespace {

Status CheckPose(const Vec3& r) {
  if (!r.allFinite())
    return InvalidInput("", "the head pose is not finite", "check the rotation curve");
  return CheckCap("", "the head pose's largest rotation component (rad)", r.cwiseAbs().maxCoeff(),
                  limits::kMaxRotationRad, "check the rotation curve");
}

}  // namespace

Status Renderer::Render(const Vec3& r, ImageU8* out) {
  HW_RETURN_IF_ERROR(CheckPose(r));
  impl_->InArena([&] {
    impl_->SetPose(r);
    impl_->RenderFrame();
    impl_->Encode(out);
  });
  return Status::Ok();
}

Status Renderer::RenderWithLayers(const Vec3& r, RenderLayers* layers) {
  HW_RETURN_IF_ERROR(CheckPose(r));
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
  HW_RETURN_IF_ERROR(CheckPose(r));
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
