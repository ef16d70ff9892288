// Helpers of the skin tests. The independent numpy reference (skin_reference.py) run on a
// model and a pose, and the comparison of our posed vertices with it.
//
// A small skinned glTF for the skin tests: a vertical ribbon from y = 0 to 2 (x in {0, 1})
// bound to three joints root (y = 0) -> neck (y = 1) -> head (y = 1.5) with two JOINTS /
// WEIGHTS sets, normals, one morph target, and knobs that break it in the ways the reader
// must catch.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "render/skin.h"
#include "tests/render/render_test_util.h"

namespace headwarp::render::testing {

struct RibbonOptions {
  bool inverse_bind = true;             // write inverseBindMatrices
  int ibm_count = 3;                    // how many matrices the accessor holds
  int bad_joint_vertex = -1;            // >= 0: that vertex's first joint index becomes 9
  int light_vertex = -1;                // >= 0: that vertex's weights are halved (sum 0.5)
  bool second_set = true;               // JOINTS_1 / WEIGHTS_1
  bool weights_without_joints = false;  // drop JOINTS_1 but keep WEIGHTS_1
  double morph_weight = 0.0;  // mesh.weights[0] of the morph target (+0.1 z on every vertex)
};

constexpr int kRibbonRows = 9;  // y = 0, 0.25, ..., 2

// Weights of row i over root, neck, head: root below y = 1, blends up the neck, head above 1.5.
inline void RibbonWeights(int row, float w[3]) {
  const double y = row * 0.25;
  w[0] = w[1] = w[2] = 0;
  if (y <= 0.5) {
    w[0] = 1;
  } else if (y <= 1.0) {
    w[0] = static_cast<float>((1.0 - y) / 0.5);
    w[1] = 1 - w[0];
  } else if (y <= 1.5) {
    w[1] = static_cast<float>((1.5 - y) / 0.5);
    w[2] = 1 - w[1];
  } else {
    w[2] = 1;
  }
}

inline std::string RibbonGltf(const RibbonOptions& o = {}) {
  std::vector<float> pos, nrm, w0, w1, dz;
  std::vector<uint16_t> j0, j1, idx;
  for (int r = 0; r < kRibbonRows; ++r) {
    for (int x = 0; x < 2; ++x) {
      const int v = r * 2 + x;
      pos.insert(pos.end(), {float(x), float(r * 0.25), 0.0f});
      nrm.insert(nrm.end(), {0.0f, 0.0f, 1.0f});
      dz.insert(dz.end(), {0.0f, 0.0f, 0.1f});
      float w[3];
      RibbonWeights(r, w);
      // Set 0: root and neck; set 1: head (the rest zero).
      float s = v == o.light_vertex ? 0.5f : 1.0f;
      j0.insert(j0.end(), {uint16_t(v == o.bad_joint_vertex ? 9 : 0), 1, 0, 0});
      w0.insert(w0.end(), {w[0] * s, w[1] * s, 0, 0});
      j1.insert(j1.end(), {2, 0, 0, 0});
      w1.insert(w1.end(), {w[2] * s, 0, 0, 0});
      if (!o.second_set) {
        j0[v * 4 + 2] = 2;
        w0[v * 4 + 2] = w[2] * s;
      }
    }
  }
  for (int r = 0; r + 1 < kRibbonRows; ++r) {
    const uint16_t a = uint16_t(r * 2), b = uint16_t(a + 1), c = uint16_t(a + 2),
                   d = uint16_t(a + 3);
    idx.insert(idx.end(), {a, b, d, a, d, c});
  }
  // Inverse bind matrices: the inverse of each joint's rest world transform (translations).
  std::vector<float> ibm;
  const float ty[3] = {0.0f, 1.0f, 1.5f};
  for (int j = 0; j < o.ibm_count; ++j) {
    const float t = ty[j % 3];
    ibm.insert(ibm.end(), {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -t, 0, 1});
  }
  std::vector<uint8_t> buf;
  std::vector<std::pair<size_t, size_t>> views;  // offset, length
  auto add = [&](auto v) {
    while (buf.size() % 4) buf.push_back(0);
    const size_t off = buf.size();
    Append(buf, v);
    views.push_back({off, buf.size() - off});
    return static_cast<int>(views.size() - 1);
  };
  const int v_idx = add(idx), v_pos = add(pos), v_nrm = add(nrm), v_j0 = add(j0), v_w0 = add(w0),
            v_j1 = add(j1), v_w1 = add(w1), v_ibm = add(ibm), v_dz = add(dz);
  const int nv = kRibbonRows * 2;
  auto acc = [](int view, int ctype, int count, const std::string& type,
                const std::string& extra = "") {
    return "{\"bufferView\": " + std::to_string(view) +
           ", \"componentType\": " + std::to_string(ctype) +
           ", \"count\": " + std::to_string(count) + ", \"type\": \"" + type + "\"" + extra + "}";
  };
  std::string accessors =
      "[" + acc(v_idx, 5123, int(idx.size()), "SCALAR") + ",\n" +
      acc(v_pos, 5126, nv, "VEC3", ", \"min\": [0, 0, 0], \"max\": [1, 2, 0]") + ",\n" +
      acc(v_nrm, 5126, nv, "VEC3") + ",\n" + acc(v_j0, 5123, nv, "VEC4") + ",\n" +
      acc(v_w0, 5126, nv, "VEC4") + ",\n" + acc(v_j1, 5123, nv, "VEC4") + ",\n" +
      acc(v_w1, 5126, nv, "VEC4") + ",\n" + acc(v_ibm, 5126, o.ibm_count, "MAT4") + ",\n" +
      acc(v_dz, 5126, nv, "VEC3", ", \"min\": [0, 0, 0.1], \"max\": [0, 0, 0.1]") + "]";
  std::string attributes = "\"POSITION\": 1, \"NORMAL\": 2, \"JOINTS_0\": 3, \"WEIGHTS_0\": 4";
  if (o.second_set) {
    attributes +=
        o.weights_without_joints ? ", \"WEIGHTS_1\": 6" : ", \"JOINTS_1\": 5, \"WEIGHTS_1\": 6";
  }
  std::string views_json = "[";
  for (size_t i = 0; i < views.size(); ++i) {
    views_json += (i ? ", " : "") + std::string("{\"buffer\": 0, \"byteOffset\": ") +
                  std::to_string(views[i].first) +
                  ", \"byteLength\": " + std::to_string(views[i].second) + "}";
  }
  views_json += "]";
  char weight[32];
  std::snprintf(weight, sizeof(weight), "%.9g", o.morph_weight);
  return std::string("{\"asset\": {\"version\": \"2.0\"}, \"scene\": 0, ") +
         "\"scenes\": [{\"nodes\": [0, 1]}],\n"
         "\"nodes\": [{\"name\": \"Body\", \"mesh\": 0, \"skin\": 0},\n"
         " {\"name\": \"root\", \"children\": [2]},\n"
         " {\"name\": \"neck\", \"translation\": [0, 1, 0], \"children\": [3]},\n"
         " {\"name\": \"head\", \"translation\": [0, 0.5, 0]}],\n"
         "\"skins\": [{\"name\": \"Rig\", \"joints\": [1, 2, 3]" +
         (o.inverse_bind ? ", \"inverseBindMatrices\": 7" : "") +
         "}],\n"
         "\"meshes\": [{\"name\": \"Ribbon\", \"weights\": [" +
         weight + "], \"primitives\": [{\"attributes\": {" + attributes +
         "}, \"indices\": 0, \"targets\": [{\"POSITION\": 8}]}]}],\n"
         "\"accessors\": " +
         accessors + ",\n\"bufferViews\": " + views_json +
         ",\n\"buffers\": [{\"byteLength\": " + std::to_string(buf.size()) +
         ", \"uri\": \"data:application/octet-stream;base64," + Base64(buf) + "\"}]}\n";
}

// The numpy reference's world positions and normals of `model` at `pose_json` (its format:
// tests/render/skin_reference.py); files go to `dir`.
inline nlohmann::json SkinReference(const std::filesystem::path& model,
                                    const std::string& pose_json,
                                    const std::filesystem::path& dir) {
  headwarp::testing::WriteText(dir / "pose.json", pose_json);
  // Debian's interpreter (python3-numpy) before whatever else is on PATH.
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const auto r = headwarp::testing::RunCommand(
      python + " '" + (headwarp::testing::SourceDir() / "tests/render/skin_reference.py").string() +
      "' '" + model.string() + "' '" + (dir / "pose.json").string() + "' '" +
      (dir / "ref.json").string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "ref.json");
  std::stringstream ss;
  ss << in.rdbuf();
  return nlohmann::json::parse(ss.str(), nullptr, false);
}

// Largest coordinate difference between our posed vertices and the reference's over every
// primitive: positions in model units, normals as unit vectors.
inline void CompareWithReference(const LoadedScene& scene, const ScenePose& pose,
                                 const nlohmann::json& ref, double* max_pos, double* max_nrm) {
  *max_pos = *max_nrm = 0;
  ASSERT_TRUE(ref.is_object() && ref.contains("primitives")) << "no reference output";
  size_t matched = 0;
  for (const nlohmann::json& rp : ref["primitives"]) {
    const Primitive* p = nullptr;
    for (const Primitive& q : scene.primitives) {
      if (q.node == rp["node"].get<int>() && q.mesh_primitive == rp["primitive"].get<int>()) p = &q;
    }
    ASSERT_NE(p, nullptr) << "reference primitive of node " << rp["node"] << " not loaded";
    const auto& pos = rp["positions"];
    ASSERT_EQ(pos.size(), p->num_vertices() * 3);
    for (size_t v = 0; v < p->num_vertices(); ++v) {
      double x[3], n[3];
      PoseVertex(*p, pose, v, x, n);
      for (int c = 0; c < 3; ++c) {
        *max_pos = std::max(*max_pos, std::abs(x[c] - pos[v * 3 + c].get<double>()));
        if (rp.contains("normals"))
          *max_nrm = std::max(*max_nrm, std::abs(n[c] - rp["normals"][v * 3 + c].get<double>()));
      }
    }
    ++matched;
  }
  EXPECT_EQ(matched, scene.primitives.size());
}

}  // namespace headwarp::render::testing
