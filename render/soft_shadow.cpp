#include "render/soft_shadow.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "render/frame.h"

namespace headwarp::render {

Result<SoftShadow> SoftShadow::Derive(const SceneConfig& config, int height_px, Quality quality,
                                      bool checkerboard_option) {
  SoftShadow s;
  for (size_t i = 0; i < config.lights.size(); ++i) {
    if (!config.lights[i].shadows) continue;
    if (s.light >= 0) {
      return InvalidInput(config.config_path.string(),
                          "more than one light casts shadows (lights[" + std::to_string(s.light) +
                              "] and lights[" + std::to_string(i) + "])",
                          "let only the key light cast shadows");
    }
    s.light = static_cast<int>(i);
    // The penumbra is drawn by filtering the shadow in the image: its radius follows the
    // light's angular size (6 degrees -> 6 px at 720 rows) and the image height.
    s.radius_px =
        static_cast<int>(std::lround(config.lights[i].angular_radius_deg * height_px / 720.0));
  }
  if (quality == Quality::kDraft) s.radius_px = 0;
  const int rad = s.radius_px;
  s.sigma_px = std::max(0.5f, rad / 2.0f);
  const float sigma = s.sigma_px;
  s.weights.resize(2 * rad + 1);
  for (int k = -rad; k <= rad; ++k) s.weights[k + rad] = std::exp(-0.5f * k * k / (sigma * sigma));
  s.checkerboard = checkerboard_option && s.Blurs();
  return s;
}

namespace {

// Soft shadow edges without noise: the key light's binary visibility from pass 1 is
// filtered in the image with a separable Gaussian that only mixes pixels of the same object
// at similar depth and orientation (a cross-bilateral filter), and the colour takes the
// difference. Windows that are all lit or all shadowed (most of the image) are skipped by a
// prefix-sum test, so the cost is proportional to the penumbra area. Only the post mask's
// pixels are filtered; the others keep their values.
//
// One line (a row, or a column) of the filter, src -> dst, over the blocks of `mask`, guided
// by the centre samples' object, depth and normal in `guide`; `sum` and `frac` are scratch of
// at least the line's length + 1.
template <bool kRow>
void BlurLine(const SoftShadow& ss, const Layers& guide, const BlockMask& mask, int width,
              int height, const float* src, float* dst, int line, std::vector<double>& sum,
              std::vector<double>& frac) {
  const int rad = ss.radius_px;
  const float* wts = ss.weights.data();
  const float max_depth_difference = ss.max_depth_difference, min_cos = ss.min_normal_cos;
  // Locals: dst's stores could alias the layers' own fields.
  const uint32_t* key = guide.key.data();
  const float *depth = guide.depth.data(), *normal = guide.normal.data();
  double *psum = sum.data(), *pfrac = frac.data();
  auto similar = [&](int p, int q) {
    if (key[q] != key[p] || key[p] == kMissKey) return false;
    if (std::abs(depth[q] - depth[p]) > max_depth_difference * depth[p]) return false;
    const float dn = normal[p * 3] * normal[q * 3] + normal[p * 3 + 1] * normal[q * 3 + 1] +
                     normal[p * 3 + 2] * normal[q * 3 + 2];
    return dn > min_cos;
  };
  // Each run of masked blocks along the line is filtered with prefix sums over the run plus
  // the filter's reach.
  const int len = kRow ? width : height, nb = kRow ? mask.width() : mask.height(), w = width;
  auto idx = [&](int i) { return kRow ? line * w + i : i * w + line; };
  const int bl = line / kBlock;
  auto masked = [&](int b) { return kRow ? mask.Get(b, bl) : mask.Get(bl, b); };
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

}  // namespace

bool Renderer::Impl::NeighboursAgree(int p, const std::array<int, 4>& offsets, float* v) const {
  const Layers& L = cur;
  const uint32_t k = L.key[p];
  const float v0 = L.vis[p + offsets[0]];
  for (const int o : offsets) {
    if (!L.cast[p + o] || L.key[p + o] != k || L.vis[p + o] != v0) return false;
  }
  *v = v0;
  return true;
}

void Renderer::Impl::SetShadowVis(int p, float v, const float* base) {
  cur.vis[p] = v;
  for (int c = 0; c < 3; ++c) cur.color1[p * 3 + c] = base[c] + cur.key_light[p * 3 + c] * v;
}

void Renderer::Impl::TraceShadowBatch(const std::vector<int>& list, bool head_only) {
  if (list.empty()) return;  // also every scene without a shadowed light (soft.light < 0)
  const V3& d = shading.lights[soft.light].dir;
  const std::vector<float>& org = head_only ? inc.cache_shadow_org : cur.shadow_org;
  const std::vector<float>& base = head_only ? inc.cache_shadowed : cur.color1;
  for (size_t s0 = 0; s0 < list.size(); s0 += 16) {
    const int n = static_cast<int>(std::min<size_t>(16, list.size() - s0));
    alignas(64) int valid[16];
    alignas(64) RTCRay16 sr;
    for (int i = 0; i < 16; ++i) {
      valid[i] = i < n ? -1 : 0;
      if (i < n) {
        const float* o = &org[list[s0 + i] * 3];
        SetShadowLane(sr, i, V3(o[0], o[1], o[2]), d, kRayInf);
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
  if (inc.ready) {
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
  if (!soft.checkerboard && !soft.Blurs()) return;
  Layers& L = cur;
  // The second level first: the odd pixels below read it. Each band reads the rows around
  // it, whose even-even pixels no band writes.
  if (soft.checkerboard && !inc.building) {
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
      ScopedFtzDaz ftz;
      ResolveSecondLevel(r.begin(), r.end());
    });
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
    ScopedFtzDaz ftz;
    auto blur_rows = [&] {
      if (!soft.Blurs()) return;
      std::vector<double> sum(width + 1), frac(width + 1);
      for (int y = r.begin(); y < r.end(); ++y)
        BlurLine<true>(soft, L, post_mask, width, height, L.vis.data(), L.vis_tmp.data(), y, sum,
                       frac);
    };
    if (!soft.checkerboard) {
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
        const bool fresh = !inc.ready || head_flag[p];
        const float* base = fresh ? &L.color1[p * 3] : &inc.cache_shadowed[p * 3];
        float v;
        if (x > 0 && y > 0 && x + 1 < width && y + 1 < height && NeighboursAgree(p, beside, &v)) {
          SetShadowVis(p, v, base);
          continue;
        }
        if (inc.building) {
          SetShadowVis(p, inc.cache_ray_vis[p], base);
        } else if (fresh) {
          pending[0].push_back(p);
        } else if (trace_mask.Get(bx, by) && inc.cache_ray_vis[p] > 0) {
          pending[1].push_back(p);
        } else {
          SetShadowVis(p, std::max(0.0f, inc.cache_ray_vis[p]), base);
        }
      }
    };
    if (inc.ready) {
      ForEachSpan(post_mask, r.begin(), r.end(), visit);
    } else {
      for (int y = r.begin(); y < r.end(); ++y) visit(0, width, y);
    }
    TraceShadowBatch(pending[0], false);
    TraceShadowBatch(pending[1], true);
    blur_rows();
  });
}

void Renderer::Impl::BlurVisibility() {
  Layers& L = cur;
  tbb::parallel_for(tbb::blocked_range<int>(0, width, 4), [&](const tbb::blocked_range<int>& r) {
    std::vector<double> sum(height + 1), frac(height + 1);
    for (int x = r.begin(); x < r.end(); ++x)
      BlurLine<false>(soft, L, post_mask, width, height, L.vis_tmp.data(), L.vis_blur.data(), x,
                      sum, frac);
  });
}

}  // namespace headwarp::render
