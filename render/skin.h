// Skinning and morphing: where the vertices of a loaded glTF scene are at a pose of its nodes.
//
// A pose is a list of rotations, each about one node's origin and in world axes (the scene's
// glTF axes), applied top-down through the node hierarchy: a node turns about its origin as
// its ancestors' rotations have placed it, and carries its descendants. Stages:
//   morph targets, once (glTF 2.0 §3.7.2.2): p = base + sum_k w_k dp_k (ApplyMorphWeights)
//   -> node world matrices at the pose (PoseScene): W'_n = A_n W_n, A_n = the rigid motion of
//      the rotations of n and its ancestors
//   -> joint matrices J_j = W'(joint j) * inverse_bind_j, per skin
//   -> linear blend skinning (§3.7.3.3, PoseVertex): M = sum_i w_i J_(j_i), p' = M p,
//      n' = normalise(M3^-T n) with M3 the linear part (the inverse transpose keeps normals
//      perpendicular under the blend's non-rigid part); an unskinned primitive uses W'(node).
// All in double; positions come out in world units (metres for the bundled avatar).
//
// The rig (ResolveRig) turns a scene config's `rig` section into poses: a static pose (the
// arms down from a T-pose) and the joints that share the head's rotation, e.g. neck_01 0.4 and
// Head 0.6. Joint j turns by exp(share_j * r) in the torso's axes, r the model-space rotation
// vector; the shares sum to 1 and the joints lie on one chain, so the head's total rotation
// relative to the torso is exp(r), the curve's rotation.
//
//   HW_ASSIGN_OR_RETURN(RigPose rig, ResolveRig(scene, *config.rig, config.config_path));
//   ScenePose pose = PoseScene(scene, rig.Rotations(model_rotvec));
//   PoseVertex(scene.primitives[0], pose, v, pos, nrm);
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/rotation.h"
#include "core/status.h"
#include "render/gltf_scene.h"
#include "render/scene_config.h"

namespace headwarp::render {

struct NodeRotation {
  int node = -1;
  Mat3 rotation = Mat3::Identity();  // world axes, about the node's posed origin
};

struct ScenePose {
  std::vector<Eigen::Matrix4d> node_world;          // per node (rest for nodes off the scene)
  std::vector<std::vector<Eigen::Matrix4d>> joint;  // per skin, per joint: J_j
};

// Node and joint matrices at `rotations` (several for one node compose in list order).
ScenePose PoseScene(const LoadedScene& scene, const std::vector<NodeRotation>& rotations);

// World position and normal (unit) of vertex `v` of `p` at `pose`.
void PoseVertex(const Primitive& p, const ScenePose& pose, size_t v, double pos[3], double nrm[3]);

// Puts every skinned primitive of `scene` at `pose` in world coordinates (positions, normals;
// `world` identity, no skin): how a skinned model without a rig is drawn (its rest pose).
void BakeSkins(const ScenePose& pose, LoadedScene* scene);

// Per node: true when a rotation of one of `nodes` moves it (it or an ancestor is listed).
std::vector<bool> NodesMovedBy(const LoadedScene& scene, const std::vector<int>& nodes);
// Whether rotating the nodes marked in `moved` moves vertex `v` of `p`: a skinned vertex
// when one of its joints with a weight > 0 is marked, an unskinned one when its node is.
bool VertexMoves(const LoadedScene& scene, const Primitive& p, const std::vector<bool>& moved,
                 size_t v);

// Sets `p`'s positions (and normals) to its base shape plus the weighted morph targets;
// normals the file did not give are recomputed from the morphed positions.
void ApplyMorphWeights(const std::vector<double>& weights, Primitive* p);
// The scene config's morph weights by mesh name (`config_file` for messages): an unknown
// mesh, a mesh without targets or a wrong count is an error naming the choices.
Status SetMorphWeights(const std::vector<MorphWeightsConfig>& weights,
                       const std::filesystem::path& config_file, LoadedScene* scene);

// A scene config's rig, resolved against the scene's skins.
struct RigPose {
  std::vector<NodeRotation> static_pose;            // from `pose_deg`, root to tip
  std::vector<std::pair<int, double>> head_joints;  // node, share; root to tip
  Mat3 torso = Mat3::Identity();  // the static pose's rotation of the top head joint's parent
  // The static pose followed by the head joints' shares of `model_rotvec` (radians, model
  // axes), each turned into the torso's axes.
  std::vector<NodeRotation> Rotations(const Vec3& model_rotvec) const;
};
// Errors name the config file: an unknown joint (listing the skins' joint names), head joints
// that are not on one chain.
Result<RigPose> ResolveRig(const LoadedScene& scene, const RigConfig& rig,
                           const std::filesystem::path& config_file);

}  // namespace headwarp::render
