// EmbreeScene: the renderer's geometry in Embree 3, and every ray query it makes.
//
//   LoadedScene + which primitives move -> Build (one BVH per part, built once)
//   per frame: SetHeadTransform (the rigid head instance; re-commits only the top scenes)
//   per packet: rays set lane by lane (SetRayLane, the one lane set-up) -> Intersect16 /
//     Occluded16 against the whole scene or the head alone -> ResolveTies after a head-only
//     trace bounded by a static hit.
//
// Parts. The static meshes live in one scene instanced with the identity, the meshes that
// move with the head in another, instanced with a rigid transform per frame: `top` holds
// both, `head_top` the head instance alone (the shadow rays of pixels whose static
// visibility is known). A part is one scene, its meshes' shading data and its instance; a
// deforming part (skinned meshes, vertices rewritten per frame) would be a third: its own
// scene built with RTC_BUILD_QUALITY_REFIT, its vertex buffers updated and the scene
// re-committed (a refit, no rebuild) before the top scenes. A rigged model's head is such a
// part in the head's place (Build's `deforming_head`, SetHeadVertices), with the identity
// instance transform.
//
// Ownership: every Embree handle lives in an EmbreeHandle (released in reverse order of
// creation); errors go to one callback (a warning) and Build checks the device afterwards.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "core/status.h"
#include "render/gltf_scene.h"
#include "render/lanes.h"

namespace headwarp::render {

inline constexpr float kRayInf = std::numeric_limits<float>::infinity();

// An owned Embree handle: released on destruction, move-only.
template <class Handle, void (*kRelease)(Handle)>
class EmbreeHandle {
 public:
  EmbreeHandle() = default;
  explicit EmbreeHandle(Handle h) : h_(h) {}
  EmbreeHandle(EmbreeHandle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  EmbreeHandle& operator=(EmbreeHandle&& o) noexcept {
    if (this != &o) {
      Reset();
      h_ = std::exchange(o.h_, nullptr);
    }
    return *this;
  }
  EmbreeHandle(const EmbreeHandle&) = delete;
  EmbreeHandle& operator=(const EmbreeHandle&) = delete;
  ~EmbreeHandle() { Reset(); }
  Handle get() const { return h_; }
  explicit operator bool() const { return h_ != nullptr; }
  void Reset() {
    if (h_) kRelease(h_);
    h_ = nullptr;
  }

 private:
  Handle h_ = nullptr;
};
using DeviceHandle = EmbreeHandle<RTCDevice, rtcReleaseDevice>;
using SceneHandle = EmbreeHandle<RTCScene, rtcReleaseScene>;
using GeometryHandle = EmbreeHandle<RTCGeometry, rtcReleaseGeometry>;

// Lane i of a 16-wide ray packet: from (ox, oy, oz) along (dx, dy, dz) up to tfar. Every
// ray the renderer casts, camera or shadow, is set up here; inactive lanes get a finite ray
// too (coherent traversal reads every lane), zero-length for occlusion.
inline void SetRayLane(RTCRay16& r, int i, float ox, float oy, float oz, float dx, float dy,
                       float dz, float tfar) {
  r.org_x[i] = ox;
  r.org_y[i] = oy;
  r.org_z[i] = oz;
  r.dir_x[i] = dx;
  r.dir_y[i] = dy;
  r.dir_z[i] = dz;
  r.tnear[i] = 0;
  r.tfar[i] = tfar;
  r.time[i] = 0;
  r.mask[i] = 0xFFFFFFFFu;
  r.id[i] = static_cast<unsigned>(i);
  r.flags[i] = 0;
}

// All 16 lanes at once, lane i exactly as SetRayLane(r, i, ox[i], ..., tfar[i]) sets it, with
// vector stores: the packets the renderer fills lane by lane in registers (camera rays, a
// packet's shadow rays) are written through this.
inline void SetRayPacket(RTCRay16& r, const F16& ox, const F16& oy, const F16& oz, const F16& dx,
                         const F16& dy, const F16& dz, const F16& tfar) {
  Map16(r.org_x) = ox;
  Map16(r.org_y) = oy;
  Map16(r.org_z) = oz;
  Map16(r.dir_x) = dx;
  Map16(r.dir_y) = dy;
  Map16(r.dir_z) = dz;
  Map16(r.tnear).setZero();
  Map16(r.tfar) = tfar;
  Map16(r.time).setZero();
  for (int i = 0; i < 16; ++i) {
    r.mask[i] = 0xFFFFFFFFu;
    r.id[i] = static_cast<unsigned>(i);
    r.flags[i] = 0;
  }
}

// Lane i of an intersection packet: a fresh ray (SetRayLane), no hit yet.
inline void SetPacketLane(RTCRayHit16& rh, int i, const Eigen::Vector3f& org,
                          const Eigen::Vector3f& dir, float tfar = kRayInf) {
  SetRayLane(rh.ray, i, org.x(), org.y(), org.z(), dir.x(), dir.y(), dir.z(), tfar);
  rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
}

// Lane i of an occlusion packet (SetRayLane): Occluded16 sets tfar < 0 when blocked.
inline void SetShadowLane(RTCRay16& r, int i, const Eigen::Vector3f& org,
                          const Eigen::Vector3f& dir, float tfar) {
  SetRayLane(r, i, org.x(), org.y(), org.z(), dir.x(), dir.y(), dir.z(), tfar);
}

// Shading data of one mesh, in world space at the rest pose.
// A material's alpha mask (glTF alphaMode MASK, §3.9.4): a hit whose alpha, the base colour
// factor's times the base colour texture's (filtered like the colour, at the hit), is below
// `cutoff` is no hit, for every ray (camera, shadow, refinement).
struct AlphaCutout {
  bool enabled = false;
  float factor = 1;
  float cutoff = 0.5f;
  const Texture* texture = nullptr;  // the base colour texture (outlives the scene), or null
  int texcoord = 0;                  // its TEXCOORD_n set
};

struct MeshData {
  int primitive = -1;                         // index into LoadedScene::primitives
  std::vector<float> normals;                 // xyz per vertex, unit
  std::vector<float> uvs;                     // uv per vertex, empty when absent
  std::vector<std::vector<float>> texcoords;  // every TEXCOORD_n set (texcoords[0] == uvs)
  std::vector<float> tangents;                // xyzw per vertex where the material has a normal map
  // Per TEXCOORD_n set, per triangle: sqrt(texture-space area / world area), texture units
  // per world unit, at the pose the mesh was built in (what a texture lookup's mip level
  // scales by; 0 for a degenerate triangle).
  std::vector<std::vector<float>> uv_per_unit;
  std::vector<uint32_t> indices;
  int material = -1;  // index into the renderer's materials
  // The surface it is part of (the pixels' key): the pieces of one skinned primitive, split
  // into moving and static triangles, share theirs, so their seam is no edge.
  uint32_t surface = 0;
  const AlphaCutout* cutout = nullptr;  // its material's alpha mask, or null (opaque)
  uint32_t first_vertex = 0;            // of a head mesh: its first vertex in head_vertices()
  // The TEXCOORD_n set `set`, or null when the mesh has none.
  const std::vector<float>* Texcoords(int set) const {
    return set >= 0 && set < static_cast<int>(texcoords.size()) && !texcoords[set].empty()
               ? &texcoords[set]
               : nullptr;
  }
};

// What EmbreeScene::Build needs beside the scene.
struct EmbreeBuildOptions {
  std::vector<uint8_t> moves;     // per primitive: != 0 when it moves with the head
  std::vector<uint32_t> surface;  // per primitive: its MeshData::surface (< 2^31)
  int default_material = -1;      // the material of primitives without one
  // Per material: the TEXCOORD_n set of its normal map (-1: none; those meshes get tangents)
  // and its alpha mask.
  std::vector<int> normal_texcoord;
  std::vector<AlphaCutout> cutout;
  // The head part as a dynamic two-level scene (RTC_BUILD_QUALITY_LOW) of meshes built with
  // RTC_BUILD_QUALITY_REFIT, whose vertices SetHeadVertices rewrites.
  bool deforming_head = false;
};

class EmbreeScene {
 public:
  // The parts of the scene (see the header comment).
  enum class Part { kStatic = 0, kHead = 1 };
  // What a query traces against.
  enum class Target { kAll, kHeadOnly };

  EmbreeScene() = default;
  EmbreeScene(EmbreeScene&&) = default;
  EmbreeScene& operator=(EmbreeScene&&) = default;

  // Builds the device, one scene per part from the primitives of `scene` (split by
  // `options.moves`) and the top scenes; meshes of an alpha-masked material get Embree
  // filter functions that drop the cut-out hits. A singular node transform is an error
  // naming the file. Runs Embree's builds in the caller's TBB arena.
  static Result<EmbreeScene> Build(const LoadedScene& scene, EmbreeBuildOptions options);
  // A deforming head: fill(primitive, positions, normals) writes each head mesh's world
  // vertices and unit normals; the tangents, the head's vertices and bounds follow, the BVHs
  // are refitted and the top scenes (and with `head_only_too` head_top) re-committed.
  template <class Fill>
  void SetHeadVertices(const Fill& fill, bool head_only_too);

  // The head instance's rigid transform x -> rot * x + t, committed into `top` and, with
  // `head_only_too`, into `head_top`.
  void SetHeadTransform(const Eigen::Matrix3d& rot, const Eigen::Vector3d& t, bool head_only_too);
  // Takes the head out of `top` (the scene without the head) or puts it back.
  void SetHeadEnabled(bool enabled);

  // Closest hits of the packet's lanes with valid[i] != 0 (coherent traversal).
  void Intersect16(const int* valid, Target target, RTCRayHit16* rh) const;
  // Occlusion of the packet's lanes with valid[i] != 0: tfar < 0 where blocked.
  void Occluded16(const int* valid, Target target, RTCRay16* r) const;
  // After a head-only Intersect16 up to far[i] * (1 + tie_tolerance): a lane that hit the
  // head within that tolerance of far[i] meets a static surface at the same distance
  // (surfaces that touch, as at the neck). Which of the two a full trace reports then
  // depends on its traversal order and on how Embree rounds its distance test, so a packet
  // with such lanes is traced again, whole, as a full trace casts it, and they take that
  // result. Head hits are given `top`'s instance id.
  void ResolveTies(int n, const float* far, float tie_tolerance, RTCRayHit16* rh) const;

  // Lane i of a traced packet: whether it hit, which part, the mesh it hit.
  static bool Hit(const RTCRayHit16& rh, int i) {
    return rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
  }
  bool HitHead(const RTCRayHit16& rh, int i) const { return rh.hit.instID[0][i] == head_inst_id_; }
  const MeshData& Mesh(Part part, unsigned geom_id) const {
    return part_meshes_[static_cast<int>(part)][geom_id];
  }

  // World-space bounds of the parts at rest, or as SetHeadVertices posed the head (empty when
  // a part has no triangles).
  const Eigen::AlignedBox3d& static_bounds() const { return bounds_[0]; }
  const Eigen::AlignedBox3d& head_bounds() const { return bounds_[1]; }
  // The diagonal of the whole scene's bounds: the scale of the ray offsets.
  float scene_scale() const { return scene_scale_; }
  // The head's vertices (world, rest pose) and its triangles indexing them.
  const std::vector<Eigen::Vector3f>& head_vertices() const { return head_vertices_; }
  const std::vector<uint32_t>& head_triangles() const { return head_triangles_; }
  int64_t num_triangles() const { return triangles_; }

 private:
  // Released in reverse order: the instances, the scenes, the device.
  DeviceHandle device_;
  SceneHandle part_scene_[2], top_, head_top_;
  GeometryHandle head_instance_, head_only_instance_;
  unsigned head_inst_id_ = RTC_INVALID_GEOMETRY_ID;
  std::vector<MeshData> part_meshes_[2];  // by part, indexed by geometry id
  Eigen::AlignedBox3d bounds_[2];
  float scene_scale_ = 1;
  std::vector<Eigen::Vector3f> head_vertices_;
  std::vector<uint32_t> head_triangles_;
  int64_t triangles_ = 0;
  std::vector<int> normal_texcoord_;
  std::vector<AlphaCutout> cutout_;  // per material (MeshData::cutout points here)
  // A deforming head: each head mesh's geometry (held by its scene) and vertex buffer.
  std::vector<RTCGeometry> head_geometry_;
  std::vector<float*> head_vertex_buffer_;
  void UpdateTangents(const float* vertices, MeshData* md) const;
  void CommitHead(bool head_only_too);
};

template <class Fill>
void EmbreeScene::SetHeadVertices(const Fill& fill, bool head_only_too) {
  bounds_[1].setEmpty();
  std::vector<MeshData>& meshes = part_meshes_[1];
  for (size_t id = 0; id < meshes.size(); ++id) {
    MeshData& md = meshes[id];
    float* v = head_vertex_buffer_[id];
    fill(md.primitive, v, md.normals.data());
    UpdateTangents(v, &md);
    const size_t nv = md.normals.size() / 3;
    for (size_t i = 0; i < nv; ++i) {
      head_vertices_[md.first_vertex + i] = Eigen::Vector3f(v[i * 3], v[i * 3 + 1], v[i * 3 + 2]);
      bounds_[1].extend(head_vertices_[md.first_vertex + i].cast<double>());
    }
    rtcUpdateGeometryBuffer(head_geometry_[id], RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(head_geometry_[id]);
  }
  CommitHead(head_only_too);
}

}  // namespace headwarp::render
