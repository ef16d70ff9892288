#include "render/shading.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/rotation.h"
#include "render/frame.h"
#include "render/tangent_space.h"

namespace headwarp::render {

Result<Shading> Shading::Create(const SceneConfig& config, const std::vector<Material>& materials,
                                std::vector<Texture> textures, int height_px) {
  Shading s;
  s.textures = std::move(textures);
  // Materials (+ the scene config's overrides and attached texture).
  int attached = -1;
  if (config.base_color_texture) {
    HW_ASSIGN_OR_RETURN(Texture t, LoadTextureFile(*config.base_color_texture));
    if (config.base_color_texture_flip_v) t.FlipRows();
    attached = static_cast<int>(s.textures.size());
    s.textures.push_back(std::move(t));
  }
  for (Texture& t : s.textures) BuildMipLevels(&t);
  s.materials.resize(materials.size() + 1);  // the last is the default material
  for (size_t m = 0; m <= materials.size(); ++m) {
    ShadeMaterial& sm = s.materials[m];
    if (m < materials.size()) {
      const Material& src = materials[m];
      sm.base = src.base_color.head<3>();
      sm.texture = src.base_color_texture;
      sm.texcoord = src.base_color_texcoord;
      sm.roughness = std::clamp(src.roughness, 0.05f, 1.0f);
      sm.metallic = std::clamp(src.metallic, 0.0f, 1.0f);
      sm.mr_texture = src.metallic_roughness_texture;
      sm.mr_texcoord = src.metallic_roughness_texcoord;
      sm.roughness_factor = src.roughness;
      sm.metallic_factor = src.metallic;
      sm.normal_texture = src.normal_texture;
      sm.normal_texcoord = src.normal_texcoord;
      sm.normal_scale = src.normal_scale;
      sm.alpha_mask = src.alpha_mode == AlphaMode::kMask;
      sm.alpha_factor = src.base_color.w();
      sm.alpha_cutoff = src.alpha_cutoff;
      sm.alpha_texture = src.base_color_texture;
    }
    if (config.base_color_override) {
      sm.base = V3(float((*config.base_color_override)[0]), float((*config.base_color_override)[1]),
                   float((*config.base_color_override)[2]));
    }
    if (config.roughness_override >= 0) {
      sm.roughness = std::max(0.05f, float(config.roughness_override));
      sm.mr_texture = -1;  // the override replaces the map too
    }
    if (sm.texture < 0 && attached >= 0) {
      sm.texture = attached;
      sm.texcoord = 0;
    }
    sm.shininess = ShininessOf(sm.roughness);
  }

  for (const LightConfig& lc : config.lights) {
    Light l;
    l.dir = lc.direction_to_light.normalized().cast<float>();
    l.radiance =
        V3(float(lc.color[0]), float(lc.color[1]), float(lc.color[2])) * float(lc.intensity);
    l.shadows = lc.shadows;
    V3 a = std::abs(l.dir.x()) < 0.9f ? V3(1, 0, 0) : V3(0, 1, 0);
    l.t1 = l.dir.cross(a).normalized();
    l.t2 = l.dir.cross(l.t1);
    s.lights.push_back(l);
  }
  s.sky =
      V3(float(config.ambient_sky[0]), float(config.ambient_sky[1]), float(config.ambient_sky[2]));
  s.ground = V3(float(config.ambient_ground[0]), float(config.ambient_ground[1]),
                float(config.ambient_ground[2]));
  s.background_rows.resize(height_px);
  for (int y = 0; y < height_px; ++y) {
    const float t = (y + 0.5f) / height_px;
    for (int c = 0; c < 3; ++c) {
      const float v = float(config.background_top[c] * (1 - t) + config.background_bottom[c] * t);
      s.background_rows[y][c] = SrgbToLinear(v);
    }
  }
  return s;
}

namespace {

// The texel index that the integer-valued coordinate x (in texels) reads along an axis of n
// texels under wrap mode m.
int WrapTexel(float x, int n, WrapMode m) {
  if (std::abs(x) < 16777216.0f) {  // exactly an integer: wrap in integers
    const int64_t i = static_cast<int64_t>(x);
    if (i >= 0 && i < n) return static_cast<int>(i);  // inside: every mode reads texel i
    switch (m) {
      case WrapMode::kClampToEdge:
        return static_cast<int>(std::clamp<int64_t>(i, 0, n - 1));
      case WrapMode::kMirroredRepeat: {
        int64_t p = i % (2 * int64_t(n));
        if (p < 0) p += 2 * int64_t(n);
        return static_cast<int>(p < n ? p : 2 * int64_t(n) - 1 - p);
      }
      case WrapMode::kRepeat:
      default: {
        int64_t p = i % n;
        if (p < 0) p += n;
        return static_cast<int>(p);
      }
    }
  }
  if (!std::isfinite(x)) return 0;  // a coordinate that is not a number reads the first texel
  float p;
  switch (m) {
    case WrapMode::kClampToEdge:
      p = std::clamp(x, 0.0f, float(n - 1));
      break;
    case WrapMode::kMirroredRepeat:
      p = std::fmod(x, 2.0f * n);
      if (p < 0) p += 2.0f * n;
      p = p < n ? p : 2.0f * n - 1 - p;
      break;
    case WrapMode::kRepeat:
    default:
      p = std::fmod(x, float(n));
      if (p < 0) p += n;
  }
  return std::clamp(static_cast<int>(p), 0, n - 1);
}

}  // namespace

namespace {

// The bilinear footprint in a level of width x height texels, into f's entries from f.count,
// each weighted by `scale` (as Footprint's level-0 weights when scale is 1).
void AddBilinear(const Texture& t, int width, int height, int level, float u, float v, float scale,
                 TexelFootprint* f) {
  const float fx = u * width - 0.5f, fy = v * height - 0.5f;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int xs[2] = {WrapTexel(x0f, width, t.wrap_s), WrapTexel(x0f + 1, width, t.wrap_s)};
  const int ys[2] = {WrapTexel(y0f, height, t.wrap_t), WrapTexel(y0f + 1, height, t.wrap_t)};
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int k = f->count++;
      f->texel[k] = size_t(ys[dy]) * width + xs[dx];
      f->weight[k] = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay) * scale;
      f->level[k] = static_cast<uint8_t>(level);
    }
}

}  // namespace

float MipLevel(float pixel_world, float cos_view, float uv_per_unit, int width, int height) {
  const float texels = pixel_world * uv_per_unit *
                       std::sqrt(float(width) * float(height) / std::max(cos_view, 1.0f / 16));
  return texels > 1.0f ? std::log2(texels) : 0.0f;
}

TexelFootprint Footprint(const Texture& t, float u, float v, float lod) {
  TexelFootprint f;
  if (lod > 0 && !t.mips.empty() && std::isfinite(lod)) {
    const int top = static_cast<int>(t.mips.size());
    const float l = std::min(lod, float(top));
    const int l0 = static_cast<int>(l);
    const float frac = l - l0;
    auto size = [&](int level) {
      return level == 0 ? std::array<int, 2>{t.width, t.height}
                        : std::array<int, 2>{t.mips[level - 1].width, t.mips[level - 1].height};
    };
    const auto s0 = size(l0);
    f.count = 0;
    AddBilinear(t, s0[0], s0[1], l0, u, v, frac > 0 ? 1 - frac : 1.0f, &f);
    if (frac > 0 && l0 < top) {
      const auto s1 = size(l0 + 1);
      AddBilinear(t, s1[0], s1[1], l0 + 1, u, v, frac, &f);
    }
    return f;
  }
  if (t.nearest) {  // the sampler's magFilter NEAREST
    const int x = WrapTexel(std::floor(u * t.width), t.width, t.wrap_s);
    const int y = WrapTexel(std::floor(v * t.height), t.height, t.wrap_t);
    f.count = 1;
    f.texel[0] = size_t(y) * t.width + x;
    f.weight[0] = 1;
    return f;
  }
  // Bilinear on texel centres (level 0's weights, as AddBilinear with scale 1 would give
  // them but without its multiplication).
  const float fx = u * t.width - 0.5f, fy = v * t.height - 0.5f;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float ax = fx - x0f, ay = fy - y0f;
  const int xs[2] = {WrapTexel(x0f, t.width, t.wrap_s), WrapTexel(x0f + 1, t.width, t.wrap_s)};
  const int ys[2] = {WrapTexel(y0f, t.height, t.wrap_t), WrapTexel(y0f + 1, t.height, t.wrap_t)};
  f.count = 4;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      f.texel[dy * 2 + dx] = size_t(ys[dy]) * t.width + xs[dx];
      f.weight[dy * 2 + dx] = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
    }
  return f;
}

bool SameFootprint(const Texture& a, const Texture& b) {
  return a.width == b.width && a.height == b.height && a.wrap_s == b.wrap_s &&
         a.wrap_t == b.wrap_t && a.nearest == b.nearest && a.mips.size() == b.mips.size();
}

namespace {

// The code whose value in `table` (non-decreasing) is nearest to x.
template <typename Code>
Code NearestCode(const std::vector<float>& table, float x) {
  const auto it = std::lower_bound(table.begin(), table.end(), x);
  size_t i = static_cast<size_t>(it - table.begin());
  if (i == table.size()) return static_cast<Code>(table.size() - 1);
  if (i > 0 && x - table[i - 1] <= table[i] - x) --i;
  return static_cast<Code>(i);
}

}  // namespace

void BuildMipLevels(Texture* t) {
  t->mips.clear();
  if (!t->mipmaps || (t->width <= 1 && t->height <= 1)) return;
  const bool eight = !t->codes8.empty();
  // Values of the level above (RGBA floats), level 0 from the codes.
  int w = t->width, h = t->height;
  std::vector<float> above(size_t(w) * h * 4);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    const Eigen::Vector4f x = t->Texel(i);
    for (int c = 0; c < 4; ++c) above[i * 4 + c] = x[c];
  }
  while (w > 1 || h > 1) {
    const int nw = std::max(1, w / 2), nh = std::max(1, h / 2);
    std::vector<float> below(size_t(nw) * nh * 4);
    Texture::Level lv;
    lv.width = nw;
    lv.height = nh;
    if (eight) {
      lv.codes8.resize(below.size());
    } else {
      lv.codes16.resize(below.size());
    }
    for (int y = 0; y < nh; ++y)
      for (int x = 0; x < nw; ++x) {
        // The 2x2 texels above (one row or column where that side has a single texel).
        const int xa = std::min(2 * x, w - 1), xb = std::min(2 * x + 1, w - 1);
        const int ya = std::min(2 * y, h - 1), yb = std::min(2 * y + 1, h - 1);
        const size_t o = (size_t(y) * nw + x) * 4;
        for (int c = 0; c < 4; ++c) {
          const float m =
              0.25f * (above[(size_t(ya) * w + xa) * 4 + c] + above[(size_t(ya) * w + xb) * 4 + c] +
                       above[(size_t(yb) * w + xa) * 4 + c] + above[(size_t(yb) * w + xb) * 4 + c]);
          below[o + c] = m;
          const std::vector<float>& table = c < 3 ? t->color_of_code : t->alpha_of_code;
          if (eight) {
            lv.codes8[o + c] = NearestCode<uint8_t>(table, m);
          } else {
            lv.codes16[o + c] = NearestCode<uint16_t>(table, m);
          }
        }
      }
    t->mips.push_back(std::move(lv));
    above = std::move(below);
    w = nw;
    h = nh;
  }
}

Eigen::Vector4f SampleAt(const Texture& t, const TexelFootprint& f) {
  if (f.count == 1) return t.Texel(f.texel[0]);
  Eigen::Vector4f acc(0, 0, 0, 0);
  for (int k = 0; k < f.count; ++k) acc += f.weight[k] * t.Texel(f.texel[k]);
  return acc;
}

namespace {

template <typename Code>
const Code* LevelCodes(const Texture& t, int level);
template <>
const uint8_t* LevelCodes<uint8_t>(const Texture& t, int level) {
  return level == 0 ? t.codes8.data() : t.mips[level - 1].codes8.data();
}
template <>
const uint16_t* LevelCodes<uint16_t>(const Texture& t, int level) {
  return level == 0 ? t.codes16.data() : t.mips[level - 1].codes16.data();
}

// A footprint's entries come in runs of one level (one run, or two for trilinear).
template <typename Code>
Eigen::Vector3f SampleRgbOf(const Texture& t, const TexelFootprint& f) {
  const float* value = t.color_of_code.data();
  const Code* codes = LevelCodes<Code>(t, f.level[0]);
  if (f.count == 1) {
    const Code* c = &codes[f.texel[0] * 4];
    return {value[c[0]], value[c[1]], value[c[2]]};
  }
  float r = 0, g = 0, b = 0;  // SampleAt's sums, channel by channel
  for (int k = 0; k < f.count; ++k) {
    if (k == 4) codes = LevelCodes<Code>(t, f.level[4]);
    const Code* c = &codes[f.texel[k] * 4];
    const float w = f.weight[k];
    r += w * value[c[0]];
    g += w * value[c[1]];
    b += w * value[c[2]];
  }
  return {r, g, b};
}

}  // namespace

Eigen::Vector3f SampleRgb(const Texture& t, const TexelFootprint& f) {
  return t.codes8.empty() ? SampleRgbOf<uint16_t>(t, f) : SampleRgbOf<uint8_t>(t, f);
}

SrgbEncoder::SrgbEncoder() : code(kSize + 1) {
  for (int i = 0; i <= kSize; ++i) {
    code[i] = static_cast<uint8_t>(std::lround(LinearToSrgb(Shoulder(kMax * i / kSize)) * 255.0f));
  }
}

// ---------------------------------------------------------------- one packet of samples
// The stages of TracePacket. The packet's shading runs on 16-lane arrays (Eigen vectorises
// them with SSE): only the look-ups of each hit's mesh data are per lane.
namespace {

// What each lane of a traced packet sees: the surface and its base colour.
struct SurfaceLanes {
  B16 hit = B16::Constant(false), head = B16::Constant(false);
  F16 snx = F16::Zero(), sny = F16::Zero(), snz = F16::Zero();  // shading normal
  F16 gnx, gny, gnz;                                            // geometric normal
  F16 br = F16::Zero(), bg = F16::Zero(), bb = F16::Zero();     // diffuse colour
  F16 shin = F16::Ones();                                       // Blinn-Phong exponent
};

// Stage 1: the camera rays through (px, py) (lanes past n: the image corner, inactive),
// traced against the whole scene, or with `far` against the head alone up to far[i] and a
// little beyond (ties resolved).
void TraceCameraRays(const Renderer::Impl& m, int n, const float* px, const float* py,
                     const float* far, int* valid, RTCRayHit16* rh) {
  F16 fx, fy;
  for (int i = 0; i < 16; ++i) {
    valid[i] = i < n ? -1 : 0;
    fx[i] = i < n ? px[i] : 0.5f;
    fy[i] = i < n ? py[i] : 0.5f;
  }
  F16 dx, dy, dz;
  m.camera.PixelRays16(fx, fy, &dx, &dy, &dz);
  F16 tfar = F16::Constant(kRayInf);
  if (far) {
    for (int i = 0; i < n; ++i) tfar[i] = far[i] * (1 + kTieTolerance);
  }
  const V3& o = m.camera.pos;
  SetRayPacket(rh->ray, F16::Constant(o.x()), F16::Constant(o.y()), F16::Constant(o.z()), dx, dy,
               dz, tfar);
  for (int i = 0; i < 16; ++i) {
    rh->hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  m.embree.Intersect16(valid, far ? EmbreeScene::Target::kHeadOnly : EmbreeScene::Target::kAll, rh);
  if (far) m.embree.ResolveTies(n, far, kTieTolerance, rh);
}

// Stage 2, per lane: what was hit, the interpolated normal, the base colour. Misses get the
// background (and `cached` lanes nothing) in `out` here.
void LookUpHits(const Renderer::Impl& m, int n, const float* py, bool head_only,
                const RTCRayHit16& rh, SampleOut* out, SurfaceLanes* s) {
  NormalMapLanes nm;  // the normal-mapped lanes
  for (int i = 0; i < n; ++i) {
    SampleOut& o = out[i];
    o.key_light = V3::Zero();
    o.vis = 1;
    o.shadow_org = V3::Zero();
    o.cast = false;
    o.ray_vis = -1;
    const bool any_hit = EmbreeScene::Hit(rh, i);
    o.cached = head_only && (!any_hit || !m.embree.HitHead(rh, i));
    if (o.cached) continue;
    s->hit[i] = any_hit;
    if (!s->hit[i]) {
      const int row = std::clamp(static_cast<int>(py[i]), 0, m.height - 1);
      o.color = m.shading.background_rows[row];
      o.key = kMissKey;
      o.depth = kRayInf;
      o.normal = V3::Zero();
      o.color_lit = o.color_shadowed = o.color;
      o.head = false;
      continue;
    }
    s->head[i] = m.embree.HitHead(rh, i);
    const MeshData& g = m.embree.Mesh(
        s->head[i] ? EmbreeScene::Part::kHead : EmbreeScene::Part::kStatic, rh.hit.geomID[i]);
    const uint32_t* tri = &g.indices[size_t(rh.hit.primID[i]) * 3];
    const float u = rh.hit.u[i], v = rh.hit.v[i], w = 1 - u - v;
    const float* n0 = &g.normals[tri[0] * 3];
    const float* n1 = &g.normals[tri[1] * 3];
    const float* n2 = &g.normals[tri[2] * 3];
    s->snx[i] = w * n0[0] + u * n1[0] + v * n2[0];
    s->sny[i] = w * n0[1] + u * n1[1] + v * n2[1];
    s->snz[i] = w * n0[2] + u * n1[2] + v * n2[2];
    const ShadeMaterial& mat = m.shading.materials[g.material];
    // A texture's value at the hit, through its material's TEXCOORD_n set (a texture the
    // primitive has no coordinates for is not drawn). The maps of one material usually share
    // their set, size and sampler: their texels are found once.
    const Texture* last = nullptr;
    int last_set = -1;
    TexelFootprint fp;
    // The pixel's footprint for the mip level: its width at the hit's depth along the view
    // axis, and the cosine between the ray and the surface (found once per lane).
    float pixel_world = -1, cos_view = 1;
    auto lod_of = [&](const Texture& t, int set) {
      if (t.mips.empty() || set >= static_cast<int>(g.uv_per_unit.size()) ||
          g.uv_per_unit[set].empty())
        return 0.0f;
      if (pixel_world < 0) {
        const V3 d(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]);
        V3 ng(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]);
        if (s->head[i]) ng = m.head_rot * ng;
        const float nl = ng.norm(), dl = d.norm();
        cos_view = nl > 0 && dl > 0 ? std::abs(d.dot(ng)) / (nl * dl) : 1.0f;
        pixel_world = rh.ray.tfar[i] * std::abs(d.dot(m.camera.fwd)) * 2.0f * m.camera.tan_half_v /
                      float(m.camera.height_px);
      }
      return MipLevel(pixel_world, cos_view, g.uv_per_unit[set][rh.hit.primID[i]], t.width,
                      t.height);
    };
    auto sample = [&](int texture, int set, V3* value) {
      const std::vector<float>* uv = texture >= 0 ? g.Texcoords(set) : nullptr;
      if (!uv) return false;
      const Texture& t = m.shading.textures[texture];
      if (!last || set != last_set || !SameFootprint(t, *last)) {
        const float* t0 = &(*uv)[tri[0] * 2];
        const float* t1 = &(*uv)[tri[1] * 2];
        const float* t2 = &(*uv)[tri[2] * 2];
        fp = Footprint(t, w * t0[0] + u * t1[0] + v * t2[0], w * t0[1] + u * t1[1] + v * t2[1],
                       lod_of(t, set));
        last = &t;
        last_set = set;
      }
      *value = SampleRgb(t, fp);
      return true;
    };
    V3 base = mat.base, texel;
    if (sample(mat.texture, mat.texcoord, &texel)) base = base.cwiseProduct(texel);
    float metallic = mat.metallic;
    s->shin[i] = mat.shininess;
    if (sample(mat.mr_texture, mat.mr_texcoord, &texel)) {
      s->shin[i] = ShininessOf(std::clamp(mat.roughness_factor * texel.y(), 0.05f, 1.0f));
      metallic = std::clamp(mat.metallic_factor * texel.z(), 0.0f, 1.0f);
    }
    if (!g.tangents.empty() && sample(mat.normal_texture, mat.normal_texcoord, &texel)) {
      const float* t0 = &g.tangents[tri[0] * 4];
      const float* t1 = &g.tangents[tri[1] * 4];
      const float* t2 = &g.tangents[tri[2] * 4];
      // Perturbed for all lanes at once, after the loop.
      nm.on[i] = true;
      nm.tx[i] = w * t0[0] + u * t1[0] + v * t2[0];
      nm.ty[i] = w * t0[1] + u * t1[1] + v * t2[1];
      nm.tz[i] = w * t0[2] + u * t1[2] + v * t2[2];
      nm.tw[i] = t0[3];
      nm.r[i] = texel.x();
      nm.g[i] = texel.y();
      nm.b[i] = texel.z();
      nm.scale[i] = mat.normal_scale;
    }
    s->br[i] = base.x() * (1 - metallic);
    s->bg[i] = base.y() * (1 - metallic);
    s->bb[i] = base.z() * (1 - metallic);
    o.key = g.surface;
    o.depth = rh.ray.tfar[i];
    o.head = s->head[i];
  }
  PerturbNormals16(nm, &s->snx, &s->sny, &s->snz);
}

// Stage 3: the normals in world space at this pose, unit, facing the viewer (direction
// d*), the shading normal bent off the silhouette.
void OrientNormals(const Eigen::Matrix3f& head_rot, const RTCRayHit16& rh, SurfaceLanes* s) {
  const CMap16 dx(rh.ray.dir_x), dy(rh.ray.dir_y), dz(rh.ray.dir_z);
  F16 &snx = s->snx, &sny = s->sny, &snz = s->snz, &gnx = s->gnx, &gny = s->gny, &gnz = s->gnz;
  gnx = CMap16(rh.hit.Ng_x);
  gny = CMap16(rh.hit.Ng_y);
  gnz = CMap16(rh.hit.Ng_z);
  // The head's normals turn with it.
  {
    const Eigen::Matrix3f& R = head_rot;
    const B16& head = s->head;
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
}

// The soft light's per-lane results besides the colour.
struct SoftLanes {
  F16 kl_r = F16::Zero(), kl_g = F16::Zero(), kl_b = F16::Zero();  // its term if unshadowed
  F16 vis = F16::Ones(), unshadowed = F16::Zero(), ray_vis = F16::Constant(-1.0f);
  F16 so_x = F16::Zero(), so_y = F16::Zero(), so_z = F16::Zero();  // its shadow ray's origin
  B16 cast = B16::Constant(false);
};

}  // namespace

// Flattened: without it, GCC -O2 leaves many of the 16-lane Eigen expressions as calls
// (4 % of a frame at default quality, measured); the stages above are inlined into it.
[[gnu::flatten]] void Renderer::Impl::TracePacket(int n, const float* px, const float* py,
                                                  const float* vis_in, const uint32_t* key_in,
                                                  bool defer, SampleOut* out, const float* far) {
  alignas(64) int valid[16];
  alignas(64) RTCRayHit16 rh;
  TraceCameraRays(*this, n, px, py, far, valid, &rh);
  SurfaceLanes s;
  LookUpHits(*this, n, py, far != nullptr, rh, out, &s);
  if (!s.hit.any()) return;
  OrientNormals(head_rot, rh, &s);
  const B16& hit = s.hit;
  const F16 &snx = s.snx, &sny = s.sny, &snz = s.snz, &gnx = s.gnx, &gny = s.gny, &gnz = s.gnz;

  // Stage 4: the hemisphere ambient (sky above, ground below), then each light.
  const Map16 dx(rh.ray.dir_x), dy(rh.ray.dir_y), dz(rh.ray.dir_z);
  const F16 vx = -dx, vy = -dy, vz = -dz;
  const Map16 tfar(rh.ray.tfar);
  const F16 posx = Map16(rh.ray.org_x) + tfar * dx;
  const F16 posy = Map16(rh.ray.org_y) + tfar * dy;
  const F16 posz = Map16(rh.ray.org_z) + tfar * dz;
  const F16 ta = 0.5f + 0.5f * sny;
  const V3 &sky = shading.sky, &ground = shading.ground;
  F16 cr = s.br * (ta * sky.x() + (1 - ta) * ground.x());
  F16 cg = s.bg * (ta * sky.y() + (1 - ta) * ground.y());
  F16 cb = s.bb * (ta * sky.z() + (1 - ta) * ground.z());
  SoftLanes soft_out;
  for (size_t li = 0; li < shading.lights.size(); ++li) {
    const Light& l = shading.lights[li];
    const bool is_soft = static_cast<int>(li) == soft.light;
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
      if (is_soft) {
        soft_out.so_x = cast.select(ox, 0.0f);
        soft_out.so_y = cast.select(oy, 0.0f);
        soft_out.so_z = cast.select(oz, 0.0f);
        soft_out.cast = cast;
      }
      // The lanes whose shadow ray is traced here: not those given a visibility, not those
      // left to the checkerboard (except while building the cache).
      alignas(64) int svalid[16];
      alignas(64) RTCRay16 sr;
      int nshadow = 0;
      B16 deferred = B16::Constant(false), on = B16::Constant(false);
      for (int i = 0; i < 16; ++i) {
        svalid[i] = 0;
        if (!cast[i]) continue;
        if (is_soft && vis_in && vis_in[i] >= 0 && out[i].key == key_in[i]) {
          unshadowed[i] = vis_in[i];
          continue;
        }
        if (is_soft && defer) {
          deferred[i] = true;
          if (!inc.building) continue;
        }
        svalid[i] = -1;
        on[i] = true;
        ++nshadow;
      }
      if (nshadow > 0) {
        // Lanes without a ray: zero length from the origin (SetShadowLane's inactive lanes).
        SetRayPacket(sr, on.select(ox, 0.0f), on.select(oy, 0.0f), on.select(oz, 0.0f),
                     F16::Constant(d.x()), F16::Constant(d.y()), F16::Constant(d.z()),
                     on.select(F16::Constant(kRayInf), 0.0f));
        embree.Occluded16(svalid, EmbreeScene::Target::kAll, &sr);
        shadow_rays.fetch_add(nshadow, std::memory_order_relaxed);
        unshadowed = (on && Map16(sr.tfar) < 0.0f).select(F16::Zero(), unshadowed);
        if (is_soft) soft_out.ray_vis = on.select(unshadowed, -1.0f);
      }
      unshadowed = deferred.select(F16::Zero(), unshadowed);
    }
    F16 tr, tg, tb;
    BrdfCos16(snx, sny, snz, vx, vy, vz, d, s.shin, lit.select(nl, 0.0f), s.br, s.bg, s.bb, &tr,
              &tg, &tb);
    tr *= l.radiance.x();
    tg *= l.radiance.y();
    tb *= l.radiance.z();
    if (is_soft) {  // added last, below, so that colour = (the rest) + term * visibility
      soft_out.kl_r = tr;
      soft_out.kl_g = tg;
      soft_out.kl_b = tb;
      soft_out.vis = hit.select(unshadowed, 1.0f);
      soft_out.unshadowed = unshadowed;
    } else {
      cr += tr * unshadowed;
      cg += tg * unshadowed;
      cb += tb * unshadowed;
    }
  }
  // The same sums a binary visibility gives (x + term * 0 == x); only the cache keeps them.
  F16 lit_r, lit_g, lit_b, sh_r, sh_g, sh_b;
  if (inc.building) {
    sh_r = cr;
    sh_g = cg;
    sh_b = cb;
    lit_r = cr + soft_out.kl_r;
    lit_g = cg + soft_out.kl_g;
    lit_b = cb + soft_out.kl_b;
  }
  if (soft.light >= 0) {
    cr += soft_out.kl_r * soft_out.unshadowed;
    cg += soft_out.kl_g * soft_out.unshadowed;
    cb += soft_out.kl_b * soft_out.unshadowed;
  }
  // Stage 5: the samples.
  for (int i = 0; i < n; ++i) {
    if (!hit[i]) continue;
    SampleOut& o = out[i];
    o.color = V3(cr[i], cg[i], cb[i]);
    o.key_light = V3(soft_out.kl_r[i], soft_out.kl_g[i], soft_out.kl_b[i]);
    o.vis = soft_out.vis[i];
    o.normal = V3(snx[i], sny[i], snz[i]);
    o.pos = V3(posx[i], posy[i], posz[i]);
    o.shadow_org = V3(soft_out.so_x[i], soft_out.so_y[i], soft_out.so_z[i]);
    o.cast = soft_out.cast[i];
    o.ray_vis = soft_out.ray_vis[i];
    if (inc.building) {
      o.color_lit = V3(lit_r[i], lit_g[i], lit_b[i]);
      o.color_shadowed = V3(sh_r[i], sh_g[i], sh_b[i]);
    }
  }
}

}  // namespace headwarp::render
