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

namespace {

// sqrt per lane with SSE's IEEE square root (Eigen's vectorised sqrt is an approximation
// under EIGEN_FAST_MATH).
F16 Sqrt16(const F16& x) {
  F16 r;
  for (int k = 0; k < 16; k += 4) _mm_storeu_ps(&r[k], _mm_sqrt_ps(_mm_loadu_ps(&x[k])));
  return r;
}

// Eigen's order for the sum of a fixed 3-vector's coefficients: a0 + (a1 + a2).
F16 Sum3(const F16& a0, const F16& a1, const F16& a2) { return a0 + (a1 + a2); }

}  // namespace

void PerturbNormals16(const NormalMapLanes& in, F16* nx, F16* ny, F16* nz) {
  if (!in.on.any()) return;
  // The caller's normalisation (explicit order: (x x + y y) + z z, then a division).
  const F16 len = Sqrt16((*nx * *nx + *ny * *ny) + *nz * *nz);
  const B16 on = in.on && len > 0.0f;
  if (!on.any()) return;
  const F16 n0 = *nx / len, n1 = *ny / len, n2 = *nz / len;
  // PerturbNormal, with Eigen's fixed-size 3-vector arithmetic spelled out.
  const F16 d = Sum3(n0 * in.tx, n1 * in.ty, n2 * in.tz);
  F16 t0 = in.tx - n0 * d, t1 = in.ty - n1 * d, t2 = in.tz - n2 * d;
  const F16 tl = Sqrt16(Sum3(t0 * t0, t1 * t1, t2 * t2));
  const B16 has_t = tl > 1e-12f;
  t0 /= tl;
  t1 /= tl;
  t2 /= tl;
  const F16 sgn = (in.tw < 0.0f).select(F16::Constant(-1.0f), F16::Ones());
  const F16 b0 = sgn * (n1 * t2 - n2 * t1), b1 = sgn * (n2 * t0 - n0 * t2),
            b2 = sgn * (n0 * t1 - n1 * t0);
  const F16 x = (2 * in.r - 1) * in.scale, y = (2 * in.g - 1) * in.scale, z = 2 * in.b - 1;
  F16 m0 = x * t0 + y * b0 + z * n0, m1 = x * t1 + y * b1 + z * n1, m2 = x * t2 + y * b2 + z * n2;
  const F16 ml = Sqrt16(Sum3(m0 * m0, m1 * m1, m2 * m2));
  const B16 has_m = has_t && ml > 1e-12f;
  m0 = has_m.select(m0 / ml, n0);
  m1 = has_m.select(m1 / ml, n1);
  m2 = has_m.select(m2 / ml, n2);
  *nx = on.select(m0, *nx);
  *ny = on.select(m1, *ny);
  *nz = on.select(m2, *nz);
}

}  // namespace headwarp::render
