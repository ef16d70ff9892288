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

}  // namespace headwarp::render
