// Splitting a rigged scene into static and moving pieces (render/skinned_scene.h).
#include "render/skinned_scene.h"

#include <tbb/parallel_for.h>

#include <numeric>

namespace headwarp::render {
namespace {

// The triangles of `src` whose `in_piece` flag is `want`, with their vertices compacted;
// `source_vertex` gets each new vertex's index in `src`.
Primitive Piece(const Primitive& src, const std::vector<uint8_t>& tri_moves, bool want,
                std::vector<uint32_t>* source_vertex) {
  Primitive out;
  out.node = src.node;
  out.mesh = src.mesh;
  out.mesh_primitive = src.mesh_primitive;
  out.material = src.material;
  std::vector<int64_t> remap(src.num_vertices(), -1);
  for (size_t t = 0; t < src.num_triangles(); ++t) {
    if (bool(tri_moves[t]) != want) continue;
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = src.indices[t * 3 + k];
      if (remap[v] < 0) {
        remap[v] = static_cast<int64_t>(source_vertex->size());
        source_vertex->push_back(v);
      }
      out.indices.push_back(static_cast<uint32_t>(remap[v]));
    }
  }
  for (const std::vector<float>& set : src.texcoords) {
    std::vector<float>& uv = out.texcoords.emplace_back();
    for (const uint32_t v : *source_vertex) uv.insert(uv.end(), {set[v * 2], set[v * 2 + 1]});
  }
  if (!out.texcoords.empty()) out.uvs = out.texcoords[0];
  out.positions.resize(source_vertex->size() * 3);
  out.normals.resize(source_vertex->size() * 3);
  return out;
}

}  // namespace

Result<SkinnedScene> SkinnedScene::Prepare(const SceneConfig& config, LoadedScene* scene) {
  HW_CHECK(config.rig.has_value());
  HW_RETURN_IF_ERROR(SetMorphWeights(config.morph_weights, config.config_path, scene));
  SkinnedScene s;
  HW_ASSIGN_OR_RETURN(s.rig_, ResolveRig(*scene, *config.rig, config.config_path));
  s.skeleton_.path = scene->path;
  s.skeleton_.nodes = scene->nodes;
  s.skeleton_.skins = scene->skins;
  s.skeleton_.mesh_names = scene->mesh_names;
  std::vector<int> head_nodes;
  for (const auto& [node, share] : s.rig_.head_joints) head_nodes.push_back(node);
  const std::vector<bool> moved = NodesMovedBy(*scene, head_nodes);
  const ScenePose rest = s.Pose(Vec3::Zero());
  s.sources_ = std::move(scene->primitives);
  scene->primitives.clear();
  for (size_t pi = 0; pi < s.sources_.size(); ++pi) {
    const Primitive& src = s.sources_[pi];
    std::vector<uint8_t> vert_moves(src.num_vertices());
    for (size_t v = 0; v < src.num_vertices(); ++v)
      vert_moves[v] = VertexMoves(*scene, src, moved, v);
    std::vector<uint8_t> tri_moves(src.num_triangles());
    for (size_t t = 0; t < src.num_triangles(); ++t) {
      const uint32_t* tri = &src.indices[t * 3];
      tri_moves[t] = vert_moves[tri[0]] | vert_moves[tri[1]] | vert_moves[tri[2]];
    }
    for (const bool want : {false, true}) {
      std::vector<uint32_t> source_vertex;
      Primitive piece = Piece(src, tri_moves, want, &source_vertex);
      if (piece.indices.empty()) continue;
      s.source_.push_back(static_cast<int>(pi));
      s.source_vertex_.push_back(std::move(source_vertex));
      s.moves_.push_back(want);
      scene->primitives.push_back(std::move(piece));
      s.PosePiece(static_cast<int>(scene->primitives.size() - 1), rest,
                  scene->primitives.back().positions.data(),
                  scene->primitives.back().normals.data());
    }
  }
  if (std::find(s.moves_.begin(), s.moves_.end(), true) == s.moves_.end()) {
    return InvalidInput(config.config_path.string(),
                        "no vertex of " + scene->path.string() +
                            " has a weight on the rig's head joints, so nothing would turn",
                        "name the joints the head is skinned to in rig.head_joints");
  }
  return s;
}

ScenePose SkinnedScene::Pose(const Vec3& model_rotvec) const {
  return PoseScene(skeleton_, rig_.Rotations(model_rotvec));
}

void SkinnedScene::PosePiece(int primitive, const ScenePose& pose, float* positions,
                             float* normals) const {
  const Primitive& src = sources_[source_[primitive]];
  const std::vector<uint32_t>& verts = source_vertex_[primitive];
  tbb::parallel_for(tbb::blocked_range<size_t>(0, verts.size(), 1024),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t k = r.begin(); k < r.end(); ++k) {
                        double p[3], n[3];
                        PoseVertex(src, pose, verts[k], p, n);
                        for (int c = 0; c < 3; ++c) {
                          positions[k * 3 + c] = static_cast<float>(p[c]);
                          normals[k * 3 + c] = static_cast<float>(n[c]);
                        }
                      }
                    });
}

int64_t SkinnedScene::moving_vertices() const {
  int64_t n = 0;
  for (size_t i = 0; i < moves_.size(); ++i)
    if (moves_[i]) n += static_cast<int64_t>(source_vertex_[i].size());
  return n;
}

}  // namespace headwarp::render
