// A rigged scene split for the tracer: what the head joints move, and what stays put.
//
//   SceneConfig (rig, morph_weights) + LoadedScene
//   -> morph weights applied -> the rig resolved (render/skin.h)
//   -> every primitive posed at the static pose (the arms down) into world coordinates
//   -> its triangles split: a triangle with a vertex that a head joint moves (a weight > 0 on
//      a head joint or a joint below one) goes to a moving piece, the others to a static
//      piece. Vertices of static triangles are never moved, so the pieces meet without a gap.
//   per frame: Pose(rotation) skins only the moving pieces' vertices.
// The static pieces go into the tracer's static BVH once; the moving ones into a dynamic
// geometry that is refitted each frame (renderer.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "core/rotation.h"
#include "core/status.h"
#include "render/gltf_scene.h"
#include "render/scene_config.h"
#include "render/skin.h"

namespace headwarp::render {

class SkinnedScene {
 public:
  // Replaces `scene->primitives` by the pieces, posed at the static pose in world coordinates
  // (`world` identity), moving pieces flagged in moves(). Errors name the config file.
  static Result<SkinnedScene> Prepare(const SceneConfig& config, LoadedScene* scene);

  // Per primitive of the prepared scene: whether the head joints move it.
  const std::vector<bool>& moves() const { return moves_; }
  // Per primitive of the prepared scene: the file's primitive it is a piece of.
  int source(int primitive) const { return source_[primitive]; }
  // Poses the moving piece `primitive` at `model_rotvec` (radians, model axes): world xyz
  // positions and unit normals per vertex, as float (the tracer's format), in the same order
  // as the piece's vertices.
  void PosePiece(int primitive, const ScenePose& pose, float* positions, float* normals) const;
  // The node and joint matrices at `model_rotvec`: the static pose plus the head joints.
  ScenePose Pose(const Vec3& model_rotvec) const;
  int64_t moving_vertices() const;

 private:
  std::vector<Primitive> sources_;  // the file's primitives, morphed, unposed
  LoadedScene skeleton_;            // the scene's nodes and skins (no primitives)
  RigPose rig_;
  std::vector<bool> moves_;
  // Per prepared primitive: its source primitive and the source vertex of each vertex.
  std::vector<int> source_;
  std::vector<std::vector<uint32_t>> source_vertex_;
};

}  // namespace headwarp::render
