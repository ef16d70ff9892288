// Linear blend skinning, morph weights and the rig's poses (render/skin.h).
#include "render/skin.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <set>

namespace headwarp::render {
namespace {

// Nodes of the scene ordered so that every parent comes before its children.
std::vector<int> TopDownOrder(const LoadedScene& scene) {
  const int n = static_cast<int>(scene.nodes.size());
  std::vector<int> depth(n, 0);
  for (int i = 0; i < n; ++i) {
    for (int p = scene.nodes[i].parent; p >= 0 && depth[i] <= n; p = scene.nodes[p].parent) {
      ++depth[i];
    }
  }
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  return order;
}

std::string JointNames(const LoadedScene& scene) {
  std::set<int> seen;
  std::string names;
  for (const Skin& skin : scene.skins) {
    for (const int j : skin.joints) {
      if (!seen.insert(j).second) continue;
      names += (names.empty() ? "'" : ", '") + scene.nodes[j].name + "'";
    }
  }
  return names;
}

}  // namespace

ScenePose PoseScene(const LoadedScene& scene, const std::vector<NodeRotation>& rotations) {
  const size_t n = scene.nodes.size();
  std::vector<Eigen::Matrix4d> motion(n, Eigen::Matrix4d::Identity());  // A_n
  std::vector<std::vector<const Mat3*>> turns(n);
  for (const NodeRotation& r : rotations) {
    if (r.node >= 0 && r.node < static_cast<int>(n)) turns[r.node].push_back(&r.rotation);
  }
  ScenePose pose;
  pose.node_world.resize(n);
  for (const int i : TopDownOrder(scene)) {
    const Node& node = scene.nodes[i];
    Eigen::Matrix4d a =
        node.parent >= 0 ? motion[node.parent] : Eigen::Matrix4d(Eigen::Matrix4d::Identity());
    for (const Mat3* rot : turns[i]) {
      // About the node's origin where the motion so far has put it.
      const Eigen::Vector3d q = (a * node.world.col(3)).head<3>();
      Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
      t.block<3, 3>(0, 0) = *rot;
      t.block<3, 1>(0, 3) = q - *rot * q;
      a = t * a;
    }
    motion[i] = a;
    pose.node_world[i] = node.in_scene ? Eigen::Matrix4d(a * node.world) : node.world;
  }
  pose.joint.resize(scene.skins.size());
  for (size_t s = 0; s < scene.skins.size(); ++s) {
    const Skin& skin = scene.skins[s];
    pose.joint[s].resize(skin.joints.size());
    for (size_t j = 0; j < skin.joints.size(); ++j)
      pose.joint[s][j] = pose.node_world[skin.joints[j]] * skin.inverse_bind[j];
  }
  return pose;
}

void PoseVertex(const Primitive& p, const ScenePose& pose, size_t v, double pos[3], double nrm[3]) {
  Eigen::Matrix<double, 3, 4> m;
  if (p.skin < 0) {
    m = pose.node_world[p.node].topRows<3>();
  } else {
    m.setZero();
    const std::vector<Eigen::Matrix4d>& joints = pose.joint[p.skin];
    for (int i = 0; i < p.influences; ++i) {
      const float w = p.weights[v * p.influences + i];
      if (w != 0) m += double(w) * joints[p.joints[v * p.influences + i]].topRows<3>();
    }
  }
  const Eigen::Vector3d x(p.positions[v * 3], p.positions[v * 3 + 1], p.positions[v * 3 + 2]);
  const Eigen::Vector3d y = m.leftCols<3>() * x + m.col(3);
  // The cofactor matrix is det * inverse transpose: the same direction without a division,
  // and defined for a singular blend.
  const Eigen::Matrix3d l = m.leftCols<3>();
  Eigen::Matrix3d cof;
  cof.col(0) = l.col(1).cross(l.col(2));
  cof.col(1) = l.col(2).cross(l.col(0));
  cof.col(2) = l.col(0).cross(l.col(1));
  if (l.determinant() < 0) cof = -cof;
  Eigen::Vector3d n =
      cof * Eigen::Vector3d(p.normals[v * 3], p.normals[v * 3 + 1], p.normals[v * 3 + 2]);
  const double len = n.norm();
  n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d(0, 1, 0);
  for (int c = 0; c < 3; ++c) {
    pos[c] = y[c];
    nrm[c] = n[c];
  }
}

void BakeSkins(const ScenePose& pose, LoadedScene* scene) {
  for (Primitive& p : scene->primitives) {
    if (p.skin < 0) continue;
    std::vector<float> pos(p.positions.size()), nrm(p.normals.size());
    for (size_t v = 0; v < p.num_vertices(); ++v) {
      double x[3], n[3];
      PoseVertex(p, pose, v, x, n);
      for (int c = 0; c < 3; ++c) {
        pos[v * 3 + c] = static_cast<float>(x[c]);
        nrm[v * 3 + c] = static_cast<float>(n[c]);
      }
    }
    p.positions = std::move(pos);
    p.normals = std::move(nrm);
    p.world = Eigen::Matrix4d::Identity();
    p.skin = -1;
  }
}

std::vector<bool> NodesMovedBy(const LoadedScene& scene, const std::vector<int>& nodes) {
  std::vector<bool> moved(scene.nodes.size(), false);
  for (size_t i = 0; i < scene.nodes.size(); ++i) {
    for (const int n : nodes) {
      if (scene.IsUnder(static_cast<int>(i), n)) moved[i] = true;
    }
  }
  return moved;
}

bool VertexMoves(const LoadedScene& scene, const Primitive& p, const std::vector<bool>& moved,
                 size_t v) {
  if (p.skin < 0) return moved[p.node];
  const std::vector<int>& joints = scene.skins[p.skin].joints;
  for (int i = 0; i < p.influences; ++i) {
    if (p.weights[v * p.influences + i] > 0 && moved[joints[p.joints[v * p.influences + i]]])
      return true;
  }
  return false;
}

void ApplyMorphWeights(const std::vector<double>& weights, Primitive* p) {
  const size_t n = p->base_positions.size();
  bool morph_normals = false;
  for (size_t i = 0; i < n; ++i) {
    double x = p->base_positions[i];
    for (size_t k = 0; k < p->targets.size(); ++k) {
      if (!p->targets[k].positions.empty()) x += weights[k] * p->targets[k].positions[i];
    }
    p->positions[i] = static_cast<float>(x);
  }
  for (const MorphTarget& t : p->targets) morph_normals |= !t.normals.empty();
  if (p->normals_computed) {
    ComputeNormals(*p);
  } else if (morph_normals) {
    for (size_t v = 0; v < n / 3; ++v) {
      Eigen::Vector3d nv;
      for (int c = 0; c < 3; ++c) {
        double x = p->base_normals[v * 3 + c];
        for (size_t k = 0; k < p->targets.size(); ++k) {
          if (!p->targets[k].normals.empty()) x += weights[k] * p->targets[k].normals[v * 3 + c];
        }
        nv[c] = x;
      }
      const double len = nv.norm();
      if (len > 0) nv /= len;
      for (int c = 0; c < 3; ++c) p->normals[v * 3 + c] = static_cast<float>(nv[c]);
    }
  }
  p->morph_weights = weights;
}

Status SetMorphWeights(const std::vector<MorphWeightsConfig>& weights,
                       const std::filesystem::path& config_file, LoadedScene* scene) {
  const std::string file = config_file.string();
  for (const MorphWeightsConfig& mw : weights) {
    int mesh = -1;
    std::string names;
    for (size_t m = 0; m < scene->mesh_names.size(); ++m) {
      if (scene->mesh_names[m] == mw.mesh) mesh = static_cast<int>(m);
      names += (names.empty() ? "'" : ", '") + scene->mesh_names[m] + "'";
    }
    if (mesh < 0) {
      return NotFound(file,
                      "morph_weights names mesh '" + mw.mesh + "', which " + scene->path.string() +
                          " does not have",
                      "use one of its mesh names: " + (names.empty() ? "(none)" : names));
    }
    int applied = 0;
    for (Primitive& p : scene->primitives) {
      if (p.mesh != mesh || p.targets.empty()) continue;
      if (p.targets.size() != mw.weights.size()) {
        return InvalidInput(file,
                            "morph_weights gives " + std::to_string(mw.weights.size()) +
                                " weights for mesh '" + mw.mesh + "', which has " +
                                std::to_string(p.targets.size()) + " morph targets",
                            "give one weight per target");
      }
      ApplyMorphWeights(mw.weights, &p);
      ++applied;
    }
    if (applied == 0) {
      return InvalidInput(file,
                          "morph_weights names mesh '" + mw.mesh +
                              "', which has no morph "
                              "targets",
                          "remove the entry");
    }
  }
  return Status::Ok();
}

std::vector<NodeRotation> RigPose::Rotations(const Vec3& model_rotvec) const {
  std::vector<NodeRotation> out = static_pose;
  for (const auto& [node, share] : head_joints) {
    out.push_back({node, torso * MatrixFromRotVec(share * model_rotvec) * torso.transpose()});
  }
  return out;
}

Result<RigPose> ResolveRig(const LoadedScene& scene, const RigConfig& rig,
                           const std::filesystem::path& config_file) {
  const std::string file = config_file.string();
  if (scene.skins.empty() || std::none_of(scene.skins.begin(), scene.skins.end(),
                                          [](const Skin& s) { return !s.joints.empty(); })) {
    return InvalidInput(file, "has a 'rig' section but " + scene.path.string() + " has no skin",
                        "remove 'rig' and name the head node in 'head.node'");
  }
  auto find_joint = [&](const std::string& name, const std::string& key) -> Result<int> {
    for (const Skin& skin : scene.skins) {
      for (const int j : skin.joints) {
        if (scene.nodes[j].name == name) return j;
      }
    }
    return NotFound(file,
                    "key '" + key + "' names joint '" + name + "', which no skin of " +
                        scene.path.string() + " has",
                    "use one of its joints: " + JointNames(scene));
  };
  const std::vector<int> order = TopDownOrder(scene);
  std::vector<int> rank(scene.nodes.size());
  for (size_t i = 0; i < order.size(); ++i) rank[order[i]] = static_cast<int>(i);
  RigPose out;
  for (const auto& [name, deg] : rig.pose_deg) {
    HW_ASSIGN_OR_RETURN(int j, find_joint(name, "rig.pose_deg." + name));
    out.static_pose.push_back({j, MatrixFromRotVec(deg * (M_PI / 180.0))});
  }
  std::stable_sort(
      out.static_pose.begin(), out.static_pose.end(),
      [&](const NodeRotation& a, const NodeRotation& b) { return rank[a.node] < rank[b.node]; });
  for (const auto& [name, share] : rig.head_joints) {
    HW_ASSIGN_OR_RETURN(int j, find_joint(name, "rig.head_joints." + name));
    out.head_joints.push_back({j, share});
  }
  std::stable_sort(out.head_joints.begin(), out.head_joints.end(),
                   [&](const auto& a, const auto& b) { return rank[a.first] < rank[b.first]; });
  for (size_t i = 1; i < out.head_joints.size(); ++i) {
    const int lo = out.head_joints[i].first, hi = out.head_joints[i - 1].first;
    if (lo == hi || !scene.IsUnder(lo, hi)) {
      return InvalidInput(file,
                          "rig.head_joints '" + scene.nodes[hi].name + "' and '" +
                              scene.nodes[lo].name +
                              "' are not one above the other in the skeleton, so their "
                              "rotations would not add up to the head's",
                          "list joints of one chain, e.g. the neck and the head");
    }
  }
  // The torso: the top head joint's parent, as the static pose leaves it.
  const int top = out.head_joints.front().first;
  const int torso = scene.nodes[top].parent;
  if (torso >= 0) {
    const ScenePose pose = PoseScene(scene, out.static_pose);
    const Eigen::Matrix3d posed = pose.node_world[torso].block<3, 3>(0, 0);
    const Eigen::Matrix3d rest = scene.nodes[torso].world.block<3, 3>(0, 0);
    // posed = A * rest with A a rotation: A = posed * rest^-1 (rest may carry scale).
    const Eigen::Matrix3d a = posed * rest.inverse();
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
    out.torso = svd.matrixU() * svd.matrixV().transpose();
  }
  return out;
}

}  // namespace headwarp::render
