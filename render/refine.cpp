#include "render/refine.h"

#include <emmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "render/frame.h"

namespace headwarp::render {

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

// The post mask's pixels: the filtered shadow applied to the centre sample's colour, the
// coverage of the centre sample, the edge measure; refinement comes later.
void Renderer::Impl::Combine() {
  Layers& L = cur;
  const bool blur = soft.Blurs();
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
    const float* depth = L.depth.data();
    const uint8_t* textured = textured_surface.data();
    const uint32_t nsurf = static_cast<uint32_t>(textured_surface.size());
    auto is_textured = [&](uint32_t k) { return k < nsurf && textured[k]; };
    auto mark = [&](int x, int y) {
      const int p = y * width + x;
      const int x0 = std::max(0, x - 1), x1 = std::min(width - 1, x + 1);
      const int y0 = std::max(0, y - 1), y1 = std::min(height - 1, y + 1);
      const uint32_t k0 = key[p];
      const float l0 = luma[p];
      // A textured surface: depth steps (the texture's own detail is filtered).
      const bool tex = is_textured(k0);
      const float dstep = kDepthStep * depth[p];
      uint8_t f = 0;
      for (int yy = y0; yy <= y1 && !f; ++yy) {
        for (int xx = x0; xx <= x1; ++xx) {
          const int q = yy * width + xx;
          // Background pixels only test keys: the gradient never crosses the threshold.
          const bool step = tex ? std::abs(depth[q] - depth[p]) > dstep
                                : k0 != kMissKey && std::abs(luma[q] - l0) > thr;
          if (key[q] != k0 || step) {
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
      for (; x + 4 <= std::min(sx1, width - 1); x += 4) {
        const int p = y * width + x;
        if (is_textured(key[p]) || is_textured(key[p + 1]) || is_textured(key[p + 2]) ||
            is_textured(key[p + 3])) {
          for (int i = 0; i < 4; ++i) mark(x + i, y);
        } else {
          mark4(p);
        }
      }
      for (; x < sx1; ++x) mark(x, y);
    });
  });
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
  std::vector<uint8_t> differs(todo.size(), 0), key_textured(todo.size(), 0);
  for (size_t t = 0; t < todo.size(); ++t) {
    const uint32_t k = L.key[todo[t]];
    key_textured[t] = k < textured_surface.size() && textured_surface[k];
  }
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
        vin[i] = soft.Blurs() ? L.vis_blur[p] : -1.0f;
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
        const bool step = key_textured[t]
                              ? std::abs(out[i].depth - L.depth[p]) > kDepthStep * L.depth[p]
                              : std::abs(luma - L.luma[p]) > thr;
        if (out[i].key != L.key[p] || step) differs[t] = 1;
        if (inc.building && out[i].key != kMissKey)
          inc.hit_boxes[((p / width) / kBlock) * blocks_x + (p % width) / kBlock].extend(
              out[i].pos);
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

}  // namespace headwarp::render
