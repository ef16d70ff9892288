// Per-vertex tangents from texture coordinates, and normal-map perturbation
// (render/tangent_space.h).
#include "render/tangent_space.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace headwarp::render {
namespace {

Eigen::Vector3d Perpendicular(const Eigen::Vector3d& n) {
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d(0, 1, 0);
  return n.cross(a).normalized();
}

}  // namespace

void ComputeTangents(const float* positions, const float* normals, size_t num_vertices,
                     const float* uvs, const std::vector<uint32_t>& indices,
                     std::vector<float>* tangents) {
  std::vector<Eigen::Vector3d> tan(num_vertices, Eigen::Vector3d::Zero()),
      bit(num_vertices, Eigen::Vector3d::Zero());
  auto p = [&](uint32_t v) {
    return Eigen::Vector3d(positions[v * 3], positions[v * 3 + 1], positions[v * 3 + 2]);
  };
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const uint32_t a = indices[t], b = indices[t + 1], c = indices[t + 2];
    const Eigen::Vector3d e1 = p(b) - p(a), e2 = p(c) - p(a);
    const double du1 = uvs[b * 2] - uvs[a * 2], dv1 = uvs[b * 2 + 1] - uvs[a * 2 + 1];
    const double du2 = uvs[c * 2] - uvs[a * 2], dv2 = uvs[c * 2 + 1] - uvs[a * 2 + 1];
    const double det = du1 * dv2 - du2 * dv1;
    if (!(std::abs(det) > 1e-20)) continue;
    // dP/du and dP/dv times the triangle's texture-space area (the weight of the sum).
    const Eigen::Vector3d su = (e1 * dv2 - e2 * dv1) * (det > 0 ? 1.0 : -1.0);
    const Eigen::Vector3d sv = (e2 * du1 - e1 * du2) * (det > 0 ? 1.0 : -1.0);
    for (const uint32_t v : {a, b, c}) {
      tan[v] += su;
      bit[v] += sv;
    }
  }
  tangents->resize(num_vertices * 4);
  for (size_t v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d n(normals[v * 3], normals[v * 3 + 1], normals[v * 3 + 2]);
    Eigen::Vector3d t = tan[v] - n * n.dot(tan[v]);
    const double len = t.norm();
    t = len > 1e-30 ? Eigen::Vector3d(t / len) : Perpendicular(n);
    // glTF's v runs down the image while the map's +Y is up: the bitangent is -dP/dv, so
    // w = +1 where cross(n, t) points along -dP/dv (an unmirrored mapping).
    const double w = n.cross(t).dot(bit[v]) > 0 ? -1.0 : 1.0;
    for (int c = 0; c < 3; ++c) (*tangents)[v * 4 + c] = static_cast<float>(t[c]);
    (*tangents)[v * 4 + 3] = static_cast<float>(w);
  }
}

void PerturbNormal(const float n[3], const float t[4], const float rgb[3], float scale,
                   float out[3]) {
  const Eigen::Vector3f nn(n[0], n[1], n[2]);
  Eigen::Vector3f tt(t[0], t[1], t[2]);
  tt -= nn * nn.dot(tt);  // the interpolated tangent, perpendicular to the interpolated normal
  const float tl = tt.norm();
  if (!(tl > 1e-12f)) {
    out[0] = n[0];
    out[1] = n[1];
    out[2] = n[2];
    return;
  }
  tt /= tl;
  const Eigen::Vector3f bb = (t[3] < 0 ? -1.0f : 1.0f) * nn.cross(tt);
  const float x = (2 * rgb[0] - 1) * scale, y = (2 * rgb[1] - 1) * scale, z = 2 * rgb[2] - 1;
  Eigen::Vector3f m = x * tt + y * bb + z * nn;
  const float ml = m.norm();
  m = ml > 1e-12f ? Eigen::Vector3f(m / ml) : nn;
  out[0] = m.x();
  out[1] = m.y();
  out[2] = m.z();
}

}  // namespace headwarp::render
