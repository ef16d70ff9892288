// Shading: what a hit point looks like. Materials (glTF's base colour, roughness and
// metallic factors, the scene config's overrides and attached texture), directional lights,
// the hemisphere ambient, the background gradient, bilinear and mip-mapped (trilinear)
// textures, the BRDF evaluated 16 lanes at a time, and the tone curve to sRGB.
//
//   SceneConfig + the glTF's materials and textures -> Shading::Create
//   per packet (shading.cpp, Renderer::Impl::TracePacket): base colour and maps (Footprint,
//   SampleAt) ->
//     ambient (sky above, ground below) -> per light: BRDF x visibility -> linear RGB
//   per pixel: SrgbEncoder (a highlight shoulder, then sRGB 8-bit)
//
// The BRDF is a documented simplification of glTF's: Lambertian diffuse plus a normalised
// Blinn-Phong lobe for a dielectric (F0 = 0.04, Schlick's Fresnel) whose exponent follows
// the roughness. Lights are directional; a light's angular_radius_deg does not enter the
// shading (it sets the soft shadow's filter, soft_shadow.h).
#pragma once

#include <algorithm>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/image.h"
#include "core/status.h"
#include "render/gltf_scene.h"
#include "render/lanes.h"
#include "render/scene_config.h"

namespace headwarp::render {

// Where a lookup at (u, v) (texture units) reads: the four texels of the bilinear filter on
// texel centres with the texture's wrap modes, or one for magFilter NEAREST. Textures of the
// same size and sampler (SameFootprint) read the same texels at the same (u, v).
//
// With a mip level `lod` > 0 (log2 of the texels a pixel's footprint spans, MipLevel) and a
// texture with mips, the lookup is trilinear: bilinear in levels floor(lod) and the next,
// blended by the fraction (eight texels); lod <= 0 (magnified) reads level 0 as above.
struct TexelFootprint {
  size_t texel[8];  // x + y * width of its level
  float weight[8];
  uint8_t level[8] = {};  // 0: the texture's codes, l > 0: mips[l - 1]
  int count = 0;
};
TexelFootprint Footprint(const Texture& t, float u, float v, float lod = 0);
bool SameFootprint(const Texture& a, const Texture& b);
// Linear RGB and alpha, filtered over a footprint of level 0 (lod 0).
Eigen::Vector4f SampleAt(const Texture& t, const TexelFootprint& f);
// Linear RGB, filtered over the footprint (SampleAt's sums on level 0, without the alpha).
Eigen::Vector3f SampleRgb(const Texture& t, const TexelFootprint& f);
// Fills t.mips (nothing when !t.mipmaps or for a 1x1 texture).
void BuildMipLevels(Texture* t);
// The mip level of a lookup whose pixel footprint is `pixel_world` world units wide on a
// surface seen at cosine `cos_view` from the ray, where the texture coordinates run
// `uv_per_unit` per world unit, in a texture of width x height texels: log2 of the side of
// the footprint's area in texels (the equal-area square: isotropic, the geometric mean of
// the foreshortened and the other axis), the cosine clamped at 1/16.
float MipLevel(float pixel_world, float cos_view, float uv_per_unit, int width, int height);

struct ShadeMaterial {
  Eigen::Vector3f base{0.8f, 0.8f, 0.8f};  // linear base colour factor
  int texture = -1;                        // index into Shading::textures, or -1
  int texcoord = 0;                        // the TEXCOORD_n set of `texture`
  float roughness = 0.6f;
  float metallic = 0.0f;
  float shininess = 1;  // the Blinn-Phong exponent that follows from the roughness
  // Metal-rough map (G roughness, B metalness, times the factors) and normal map.
  int mr_texture = -1, mr_texcoord = 0;
  float roughness_factor = 1, metallic_factor = 0;
  int normal_texture = -1, normal_texcoord = 0;
  float normal_scale = 1;
  // alphaMode MASK: the alpha (factor times `alpha_texture`'s, the file's base colour
  // texture, through `texcoord`) below which a hit is cut out (embree_scene.h AlphaCutout).
  bool alpha_mask = false;
  float alpha_factor = 1, alpha_cutoff = 0.5f;
  int alpha_texture = -1;
};

// The Blinn-Phong exponent of a roughness (alpha = roughness^2).
inline float ShininessOf(float roughness) {
  const float a = roughness * roughness;
  return std::max(1.0f, 2.0f / (a * a) - 2.0f);
}

struct Light {
  Eigen::Vector3f dir;       // towards the light, unit
  Eigen::Vector3f radiance;  // colour * intensity
  bool shadows = false;
  Eigen::Vector3f t1, t2;  // basis perpendicular to dir (the light's image plane)
};

struct Shading {
  std::vector<Texture> textures;         // the glTF's, then the attached one
  std::vector<ShadeMaterial> materials;  // the glTF's, then the default material
  std::vector<Light> lights;
  Eigen::Vector3f sky{0, 0, 0}, ground{0, 0, 0};  // ambient radiance from above and below
  std::vector<Eigen::Vector3f> background_rows;   // linear, per image row

  // Takes `textures` over; the attached texture of `config` (if any) is loaded and added.
  static Result<Shading> Create(const SceneConfig& config, const std::vector<Material>& materials,
                                std::vector<Texture> textures, int height_px);
  int default_material() const { return static_cast<int>(materials.size()) - 1; }
};

// The BRDF times the cosine for one light direction d and view direction v (towards the
// viewer) at shading normal n, 16 lanes; `diffuse` is the base colour times (1 - metallic),
// `nl` the clamped cosine (0 where the light is below the surface). Writes the term per
// channel before the light's radiance.
inline void BrdfCos16(const F16& nx, const F16& ny, const F16& nz, const F16& vx, const F16& vy,
                      const F16& vz, const Eigen::Vector3f& d, const F16& shininess, const F16& nl,
                      const F16& dr, const F16& dg, const F16& db, F16* tr, F16* tg, F16* tb) {
  const F16 hx = d.x() + vx, hy = d.y() + vy, hz = d.z() + vz;
  const F16 h2 = hx * hx + hy * hy + hz * hz;
  const F16 hinv = (h2 > 0.0f).select(InvSqrt(h2), F16::Zero());
  const F16 nh = ((nx * hx + ny * hy + nz * hz) * hinv).max(0.0f);
  const F16 vh = ((vx * hx + vy * hy + vz * hz) * hinv).max(0.0f);
  const F16 m1 = 1.0f - vh, m2 = m1 * m1;
  const F16 fres = 0.04f + 0.96f * m2 * m2 * m1;  // Schlick's Fresnel
  // Schlick's rational approximation of nh^shin (no pow in the inner loop).
  const F16 lobe = nh / (shininess - shininess * nh + nh);
  const F16 spec = fres * (shininess + 8.0f) * 0.125f * lobe;
  *tr = dr * nl + spec * nl;
  *tg = dg * nl + spec * nl;
  *tb = db * nl + spec * nl;
}

// Highlights roll off smoothly above 0.8 instead of clipping (identity below).
inline float Shoulder(float v) {
  return v < 0.8f ? v : 0.8f + 0.2f * (1.0f - std::exp(-(v - 0.8f) / 0.2f));
}

// Linear [0, 4] -> shoulder -> sRGB 8-bit by a fine table (deterministic, within one code
// value of the direct formula); the steep toe near black is evaluated exactly.
struct SrgbEncoder {
  static constexpr int kSize = 65536;
  static constexpr float kMax = 4.0f;
  std::vector<uint8_t> code;
  SrgbEncoder();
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

}  // namespace headwarp::render
