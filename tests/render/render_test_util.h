// Helpers for the render tests: tiny glTF files built in memory (base64-embedded buffers)
// and scene configs with a known camera, so expected pixels can be worked out by hand.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/common/test_support.h"

namespace headwarp::render::testing {

inline std::string Base64(const std::vector<uint8_t>& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], k[v & 63]};
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = bytes[i] << 16;
    out += {k[v >> 18], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (bytes[i] << 16) | (bytes[i + 1] << 8);
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

template <typename T>
void Append(std::vector<uint8_t>& buf, const std::vector<T>& v) {
  const size_t off = buf.size();
  buf.resize(off + v.size() * sizeof(T));
  std::memcpy(buf.data() + off, v.data(), v.size() * sizeof(T));
}

// A mesh as float positions + uint32 indices, written as a one-node glTF with an embedded
// buffer. `extra_nodes_json` and `node_json` let tests build hierarchies and broken files.
struct TestMesh {
  std::vector<float> positions;
  std::vector<uint32_t> indices;
};

// Unit cube centred at the origin, 24 vertices (flat faces), 12 triangles, outward winding.
inline TestMesh UnitBox() {
  TestMesh m;
  const float f[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int a = 0; a < 6; ++a) {
    // Two axes spanning the face, with u x v = n.
    float n[3] = {f[a][0], f[a][1], f[a][2]};
    float u[3] = {0, 0, 0}, v[3] = {0, 0, 0};
    if (n[0] != 0) {
      u[1] = 1;
      v[2] = n[0];
    } else if (n[1] != 0) {
      u[2] = 1;
      v[0] = n[1];
    } else {
      u[0] = 1;
      v[1] = n[2];
    }
    const uint32_t base = static_cast<uint32_t>(m.positions.size() / 3);
    const float s[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
    for (const auto& c : s)
      for (int k = 0; k < 3; ++k) m.positions.push_back(0.5f * (n[k] + c[0] * u[k] + c[1] * v[k]));
    m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
  return m;
}

// UV sphere of radius r at the origin with `seg` segments around and seg/2 rings.
inline TestMesh Sphere(float r, int seg) {
  TestMesh m;
  const int rings = seg / 2;
  for (int i = 0; i <= rings; ++i) {
    const double th = M_PI * i / rings;
    for (int j = 0; j <= seg; ++j) {
      const double ph = 2 * M_PI * j / seg;
      m.positions.push_back(static_cast<float>(r * std::sin(th) * std::cos(ph)));
      m.positions.push_back(static_cast<float>(r * std::cos(th)));
      m.positions.push_back(static_cast<float>(r * std::sin(th) * std::sin(ph)));
    }
  }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < seg; ++j) {
      const uint32_t a = i * (seg + 1) + j, b = a + seg + 1;
      m.indices.insert(m.indices.end(), {a, a + 1, b, a + 1, b + 1, b});
    }
  return m;
}

// glTF JSON for `mesh` as node 0 named `name` (or a custom node list), one material with
// base colour `rgb`; `mode` is the primitive mode (4 triangles).
inline std::string GltfJson(const TestMesh& mesh, const std::string& name = "Head", int mode = 4,
                            const std::string& nodes_json = "",
                            const std::string& rgb = "0.8, 0.8, 0.8") {
  std::vector<uint8_t> buf;
  Append(buf, mesh.indices);
  const size_t pos_off = buf.size();
  Append(buf, mesh.positions);
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], mesh.positions[i]);
    hi[i % 3] = std::max(hi[i % 3], mesh.positions[i]);
  }
  auto num = [](double v) {
    char b[64];
    std::snprintf(b, sizeof(b), "%.9g", std::isfinite(v) ? v : 0.0);
    return std::string(b);
  };
  const std::string nodes =
      nodes_json.empty() ? "[{\"name\": \"" + name + "\", \"mesh\": 0}]" : nodes_json;
  return std::string(
             "{\"asset\": {\"version\": \"2.0\"}, \"scene\": 0, \"scenes\": [{\"nodes\": "
             "[0]}],\n") +
         "\"nodes\": " + nodes + ",\n" +
         "\"meshes\": [{\"primitives\": [{\"attributes\": {\"POSITION\": 1}, \"indices\": 0, "
         "\"mode\": " +
         std::to_string(mode) + ", \"material\": 0}]}],\n" +
         "\"materials\": [{\"pbrMetallicRoughness\": {\"baseColorFactor\": [" + rgb +
         ", 1], \"metallicFactor\": 0, \"roughnessFactor\": 1}}],\n" +
         "\"accessors\": [{\"bufferView\": 0, \"componentType\": 5125, \"count\": " +
         std::to_string(mesh.indices.size()) +
         ", \"type\": \"SCALAR\"},\n {\"bufferView\": 1, \"componentType\": 5126, \"count\": " +
         std::to_string(mesh.positions.size() / 3) + ", \"type\": \"VEC3\", \"min\": [" +
         num(lo[0]) + ", " + num(lo[1]) + ", " + num(lo[2]) + "], \"max\": [" + num(hi[0]) + ", " +
         num(hi[1]) + ", " + num(hi[2]) + "]}],\n" +
         "\"bufferViews\": [{\"buffer\": 0, \"byteOffset\": 0, \"byteLength\": " +
         std::to_string(pos_off) + "}, {\"buffer\": 0, \"byteOffset\": " + std::to_string(pos_off) +
         ", \"byteLength\": " + std::to_string(buf.size() - pos_off) + "}],\n" +
         "\"buffers\": [{\"byteLength\": " + std::to_string(buf.size()) +
         ", \"uri\": \"data:application/octet-stream;base64," + Base64(buf) + "\"}]}\n";
}

// A scene config with an explicit camera at `cam_z` on +Z looking at the origin, no lights
// but a white ambient (so a white surface renders flat), black background.
inline std::string ConfigJson(const std::string& gltf, const std::string& node, double cam_z,
                              double vfov_deg, int w, int h, const std::string& quality = "default",
                              const std::string& pivot = "[0, 0, 0]",
                              const std::string& lights = "[]") {
  return "{\"gltf\": \"" + gltf + "\", \"head\": {\"node\": \"" + node + "\", \"pivot\": " + pivot +
         "},\n \"camera\": {\"mode\": \"look_at\", \"position\": [0, 0, " + std::to_string(cam_z) +
         "], \"target\": [0, 0, 0], \"vfov_deg\": " + std::to_string(vfov_deg) +
         "},\n \"lights\": " + lights +
         ", \"ambient\": {\"sky\": [1, 1, 1], \"ground\": [1, 1, 1]},\n"
         " \"background\": {\"top_srgb\": [0, 0, 0], \"bottom_srgb\": [0, 0, 0]},\n"
         " \"output\": {\"width_px\": " +
         std::to_string(w) + ", \"height_px\": " + std::to_string(h) + ", \"quality\": \"" +
         quality + "\"}}\n";
}

}  // namespace headwarp::render::testing
