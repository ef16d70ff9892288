// make_default_head: generates scenes/default_head.glb, the project's mannequin head, neck and
// shoulders, by signed-distance modelling and surface extraction.
//
//   SDF of the head (cranium, jaw, chin, brow, nose, eye hollows, ears, neck) and of the
//   torso (chest, shoulders, neck socket; cut flat below and at the upper arms)
//   -> sampled on a regular grid (3.5 mm head, 5 mm torso)
//   -> surface nets (the dual form of marching cubes: one vertex per cell the surface
//      crosses, one quad per crossed grid edge; no 256-case table, well-shaped triangles)
//   -> each vertex projected onto the zero level set by Newton steps along the gradient
//   -> normals from the SDF gradient -> glTF 2.0 through render::WriteGltf.
// Units are metres in glTF axes (+Y up, +Z out of the face, +X the subject's left). The head
// node "Head" is a child of "Torso"; the scene config turns it about the neck pivot.
//
//   make_default_head scenes/default_head.glb
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "render/gltf_scene.h"

namespace {

using V = Eigen::Vector3d;
using Sdf = std::function<double(const V&)>;

double SMin(double a, double b, double k) {
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}
double SMax(double a, double b, double k) { return -SMin(-a, -b, k); }

// Approximate distance to an ellipsoid (exact on the axes, good near the surface).
double Ellipsoid(const V& p, const V& c, const V& r) {
  const V q = p - c;
  const double k0 = q.cwiseQuotient(r).norm();
  const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
  if (k1 == 0) return -r.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}
double Capsule(const V& p, const V& a, const V& b, double r) {
  const V pa = p - a, ba = b - a;
  const double h = std::clamp(pa.dot(ba) / ba.dot(ba), 0.0, 1.0);
  return (pa - ba * h).norm() - r;
}
double Sphere(const V& p, const V& c, double r) { return (p - c).norm() - r; }

double HeadSdf(const V& p) {
  // Cranium and face mass.
  double d = Ellipsoid(p, V(0, 1.655, -0.012), V(0.076, 0.086, 0.098));
  d = SMin(d, Ellipsoid(p, V(0, 1.600, 0.02), V(0.064, 0.07, 0.074)), 0.035);
  // Jaw and chin.
  d = SMin(d, Ellipsoid(p, V(0, 1.556, 0.028), V(0.056, 0.042, 0.062)), 0.03);
  d = SMin(d, Sphere(p, V(0, 1.530, 0.066), 0.017), 0.02);
  // Brow ridge.
  d = SMin(d, Capsule(p, V(-0.036, 1.643, 0.079), V(0.036, 1.643, 0.079), 0.011), 0.022);
  // Nose: a tapered wedge from the bridge to the tip, with a small tip ball.
  d = SMin(d, Capsule(p, V(0, 1.633, 0.086), V(0, 1.589, 0.108), 0.0095), 0.012);
  d = SMin(d, Sphere(p, V(0, 1.588, 0.104), 0.013), 0.01);
  // Cheekbones.
  d = SMin(d, Sphere(p, V(-0.041, 1.605, 0.058), 0.022), 0.025);
  d = SMin(d, Sphere(p, V(0.041, 1.605, 0.058), 0.022), 0.025);
  // Shallow eye hollows (a mannequin has no eyes; the hollows make the gaze direction read).
  d = SMax(d, -Sphere(p, V(-0.031, 1.626, 0.101), 0.017), 0.012);
  d = SMax(d, -Sphere(p, V(0.031, 1.626, 0.101), 0.017), 0.012);
  // Ears.
  d = SMin(d, Ellipsoid(p, V(-0.079, 1.615, -0.008), V(0.011, 0.029, 0.018)), 0.01);
  d = SMin(d, Ellipsoid(p, V(0.079, 1.615, -0.008), V(0.011, 0.029, 0.018)), 0.01);
  // Neck: runs down into the torso's socket, below the pivot.
  d = SMin(d, Capsule(p, V(0, 1.39, -0.02), V(0, 1.57, -0.008), 0.052), 0.035);
  return d;
}

double TorsoSdf(const V& p) {
  double d = Ellipsoid(p, V(0, 1.29, -0.02), V(0.16, 0.135, 0.105));
  d = SMin(d, Capsule(p, V(-0.16, 1.392, -0.03), V(0.16, 1.392, -0.03), 0.05), 0.07);
  // Neck socket: a short collar the head's neck disappears into.
  d = SMin(d, Capsule(p, V(0, 1.38, -0.024), V(0, 1.435, -0.022), 0.061), 0.04);
  d = SMax(d, 1.17 - p.y(), 0.01);             // flat cut below the chest
  d = SMax(d, std::abs(p.x()) - 0.222, 0.01);  // cut at the upper arms
  return d;
}

V Gradient(const Sdf& f, const V& p) {
  const double h = 1e-4;
  return V(f(p + V(h, 0, 0)) - f(p - V(h, 0, 0)), f(p + V(0, h, 0)) - f(p - V(0, h, 0)),
           f(p + V(0, 0, h)) - f(p - V(0, 0, h))) /
         (2 * h);
}

// Surface nets over [lo, hi] with cell size `cell`.
headwarp::render::MeshToWrite Extract(const Sdf& f, const V& lo, const V& hi, double cell) {
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  const int nz = static_cast<int>(std::ceil((hi.z() - lo.z()) / cell)) + 1;
  auto at = [&](int x, int y, int z) { return (size_t(z) * ny + y) * nx + x; };
  std::vector<double> val(size_t(nx) * ny * nz);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) val[at(x, y, z)] = f(lo + cell * V(x, y, z));
  auto pt = [&](int x, int y, int z) { return V(lo + cell * V(x, y, z)); };
  std::unordered_map<size_t, uint32_t> vert_of_cell;
  headwarp::render::MeshToWrite m;
  // One vertex per crossed cell.
  for (int z = 0; z + 1 < nz; ++z)
    for (int y = 0; y + 1 < ny; ++y)
      for (int x = 0; x + 1 < nx; ++x) {
        int inside = 0;
        for (int k = 0; k < 8; ++k)
          inside += val[at(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1))] < 0;
        if (inside == 0 || inside == 8) continue;
        V sum(0, 0, 0);
        int n = 0;
        static const int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                          {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
        for (const auto& e : kEdges) {
          const int a = e[0], b = e[1];
          const int ax = x + (a & 1), ay = y + ((a >> 1) & 1), az = z + ((a >> 2) & 1);
          const int bx = x + (b & 1), by = y + ((b >> 1) & 1), bz = z + ((b >> 2) & 1);
          const double va = val[at(ax, ay, az)], vb = val[at(bx, by, bz)];
          if ((va < 0) == (vb < 0)) continue;
          const double t = va / (va - vb);
          sum += pt(ax, ay, az) + t * (pt(bx, by, bz) - pt(ax, ay, az));
          ++n;
        }
        V p = sum / n;
        for (int it = 0; it < 3; ++it) {  // Newton steps onto the zero level set
          const V g = Gradient(f, p);
          const double g2 = g.squaredNorm();
          if (g2 < 1e-12) break;
          const V step = f(p) * g / g2;
          if (step.norm() > cell) break;
          p -= step;
        }
        const V nrm = Gradient(f, p).normalized();
        vert_of_cell[at(x, y, z)] = static_cast<uint32_t>(m.positions.size() / 3);
        for (int c = 0; c < 3; ++c) {
          m.positions.push_back(static_cast<float>(p[c]));
          m.normals.push_back(static_cast<float>(nrm[c]));
        }
      }
  // One quad per crossed grid edge, between the four cells around it, facing outwards.
  auto quad = [&](size_t c0, size_t c1, size_t c2, size_t c3, bool flip) {
    uint32_t q[4] = {vert_of_cell.at(c0), vert_of_cell.at(c1), vert_of_cell.at(c2),
                     vert_of_cell.at(c3)};
    if (flip) std::swap(q[1], q[3]);
    auto P = [&](uint32_t i) {
      return V(m.positions[i * 3], m.positions[i * 3 + 1], m.positions[i * 3 + 2]);
    };
    // Split along the shorter diagonal.
    if ((P(q[0]) - P(q[2])).squaredNorm() <= (P(q[1]) - P(q[3])).squaredNorm()) {
      m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
    } else {
      m.indices.insert(m.indices.end(), {q[0], q[1], q[3], q[1], q[2], q[3]});
    }
  };
  for (int z = 1; z + 1 < nz; ++z)
    for (int y = 1; y + 1 < ny; ++y)
      for (int x = 1; x + 1 < nx; ++x) {
        const bool in0 = val[at(x, y, z)] < 0;
        // Edge along +x from (x,y,z): cells sharing it are (x, y-1..y, z-1..z).
        if (x + 1 < nx && in0 != (val[at(x + 1, y, z)] < 0)) {
          quad(at(x, y - 1, z - 1), at(x, y, z - 1), at(x, y, z), at(x, y - 1, z), !in0);
        }
        if (y + 1 < ny && in0 != (val[at(x, y + 1, z)] < 0)) {
          quad(at(x - 1, y, z - 1), at(x - 1, y, z), at(x, y, z), at(x, y, z - 1), !in0);
        }
        if (z + 1 < nz && in0 != (val[at(x, y, z + 1)] < 0)) {
          quad(at(x - 1, y - 1, z), at(x, y - 1, z), at(x, y, z), at(x - 1, y, z), !in0);
        }
      }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_default_head OUT.glb\n");
    return 1;
  }
  using headwarp::render::MeshToWrite;
  MeshToWrite torso = Extract(TorsoSdf, V(-0.235, 1.15, -0.145), V(0.235, 1.51, 0.105), 0.005);
  torso.name = "Torso";
  torso.base_color = Eigen::Vector4f(0.11f, 0.13f, 0.17f, 1.0f);
  torso.roughness = 0.85f;
  MeshToWrite head = Extract(HeadSdf, V(-0.1, 1.32, -0.125), V(0.1, 1.755, 0.13), 0.0035);
  head.name = "Head";
  head.parent = "Torso";
  head.base_color = Eigen::Vector4f(0.50f, 0.43f, 0.37f, 1.0f);
  head.roughness = 0.5f;
  const headwarp::Status s =
      headwarp::render::WriteGltf(argv[1], {torso, head}, "headwarp make_default_head");
  if (!s.ok()) {
    std::fprintf(stderr, "make_default_head: %s\n", s.ToString().c_str());
    return 2;
  }
  std::printf("%s: torso %zu vertices %zu triangles, head %zu vertices %zu triangles\n", argv[1],
              torso.positions.size() / 3, torso.indices.size() / 3, head.positions.size() / 3,
              head.indices.size() / 3);
  return 0;
}
