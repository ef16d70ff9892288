// Tangent frames for normal maps, and the map's perturbed normal.
//
// glTF's normal maps are tangent-space (RGB -> [-1, 1]^3: x along the texture's +u, y up the
// image, z along the surface normal). A file without TANGENT gets per-vertex tangents here:
// each triangle's tangent from its positions and texture coordinates (the direction in which
// u grows on the surface; the bitangent, the map's +Y, points where v falls, since glTF's v
// runs down the image), summed over the vertex's triangles weighted by their texture-space
// area, made perpendicular to the vertex normal (Gram-Schmidt). For a skinned piece they are
// recomputed from the posed vertices each frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "render/lanes.h"

namespace headwarp::render {

// xyzw per vertex: unit tangent perpendicular to the normal, w = +1 or -1 (bitangent =
// w * cross(normal, tangent)). Vertices without a usable tangent get one perpendicular to
// their normal.
void ComputeTangents(const float* positions, const float* normals, size_t num_vertices,
                     const float* uvs, const std::vector<uint32_t>& indices,
                     std::vector<float>* tangents);

// The normal-mapped shading normal: `n` (unit), tangent `t` with sign `w`, the map's texel
// `rgb` in [0, 1], `scale` for its x and y. Writes a unit vector to `out`.
void PerturbNormal(const float n[3], const float t[4], const float rgb[3], float scale,
                   float out[3]);

// PerturbNormal in 16 lanes, bit for bit (the same operations in the same order, with SSE's
// IEEE square root and division): the normal (nx, ny, nz) is normalised first (the lanes
// whose length is 0 are left alone), then perturbed, in the lanes of `on`; the tangent is
// (tx, ty, tz) with sign tw, the texel (r, g, b), the scale per lane.
struct NormalMapLanes {
  B16 on = B16::Constant(false);
  F16 tx = F16::Zero(), ty = F16::Zero(), tz = F16::Zero(), tw = F16::Ones();
  F16 r = F16::Zero(), g = F16::Zero(), b = F16::Zero(), scale = F16::Ones();
};
void PerturbNormals16(const NormalMapLanes& in, F16* nx, F16* ny, F16* nz);

}  // namespace headwarp::render
