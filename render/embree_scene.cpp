#include "render/embree_scene.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/log.h"
#include "render/shading.h"
#include "render/tangent_space.h"

namespace headwarp::render {
namespace {

void EmbreeError(void*, RTCError code, const char* message) {
  LogWarning(std::string("embree error ") + std::to_string(static_cast<int>(code)) + ": " +
             (message ? message : ""));
}

constexpr float kIdentity3x4[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};

// An instance of `scene` with the identity transform, committed.
GeometryHandle NewInstance(RTCDevice device, RTCScene scene) {
  GeometryHandle g(rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE));
  rtcSetGeometryInstancedScene(g.get(), scene);
  rtcSetGeometryTransform(g.get(), 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, kIdentity3x4);
  rtcCommitGeometry(g.get());
  return g;
}

// Embree's filter for meshes with an alpha mask (intersect and occluded): lanes whose hit is
// cut out are made invalid, so the ray goes on.
void AlphaCutoutFilter(const RTCFilterFunctionNArguments* args) {
  const auto* md = static_cast<const MeshData*>(args->geometryUserPtr);
  const AlphaCutout& a = *md->cutout;
  const std::vector<float>* uv = a.texture ? md->Texcoords(a.texcoord) : nullptr;
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    float alpha = a.factor;
    if (uv) {
      const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
      const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
      const float w = 1 - u - v;
      const uint32_t* tri = &md->indices[size_t(prim) * 3];
      const float* t0 = &(*uv)[tri[0] * 2];
      const float* t1 = &(*uv)[tri[1] * 2];
      const float* t2 = &(*uv)[tri[2] * 2];
      alpha *= SampleAt(*a.texture, Footprint(*a.texture, w * t0[0] + u * t1[0] + v * t2[0],
                                              w * t0[1] + u * t1[1] + v * t2[1]))
                   .w();
    }
    if (alpha < a.cutoff) args->valid[i] = 0;
  }
}

RTCIntersectContext Context(bool coherent) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  if (coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  return ctx;
}

}  // namespace

Result<EmbreeScene> EmbreeScene::Build(const LoadedScene& scene, EmbreeBuildOptions options) {
  const std::vector<uint8_t>& moves = options.moves;
  const bool deforming_head = options.deforming_head;
  EmbreeScene s;
  // No "threads=" for Embree: with TBB it turns that into a process-wide cap
  // (tbb::global_control), which would also bind every other renderer and the caller's own
  // parallel work. The BVH builds run inside the renderer's arena instead.
  s.device_ = DeviceHandle(rtcNewDevice(nullptr));
  if (!s.device_)
    return Internal("embree: rtcNewDevice failed (error " +
                    std::to_string(rtcGetDeviceError(nullptr)) + ")");
  RTCDevice device = s.device_.get();
  rtcSetDeviceErrorFunction(device, EmbreeError, nullptr);

  s.normal_texcoord_ = std::move(options.normal_texcoord);
  s.cutout_ = std::move(options.cutout);
  for (int k = 0; k < 2; ++k) {
    SceneHandle& part = s.part_scene_[k];
    part = SceneHandle(rtcNewScene(device));
    // A deforming head: a two-level scene (LOW) whose meshes refit their BVHs when their
    // vertices change (the per-geometry quality applies only under LOW).
    const bool dynamic = k == 1 && deforming_head;
    rtcSetSceneBuildQuality(part.get(), dynamic ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
    // Watertight traversal: no primary ray slips between two triangles of a closed mesh.
    rtcSetSceneFlags(part.get(), dynamic ? RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_DYNAMIC
                                         : RTC_SCENE_FLAG_ROBUST);
  }
  Eigen::AlignedBox3d all_box;
  for (size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const Primitive& p = scene.primitives[pi];
    const bool is_head = moves[pi] != 0;
    const int part = is_head ? 1 : 0;
    const Eigen::Matrix3d lin = p.world.block<3, 3>(0, 0);
    const Eigen::Matrix3d nrm_m = lin.inverse().transpose();
    if (!nrm_m.allFinite())
      return InvalidInput(scene.path.string(), "a node's transform is singular (zero scale)");
    GeometryHandle g(rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE));
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                          p.num_vertices()));
    auto* ix = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), p.num_triangles()));
    if (!v || !ix) return Internal("embree: cannot allocate geometry buffers");
    MeshData md;
    md.primitive = static_cast<int>(pi);
    md.normals.resize(p.normals.size());
    for (size_t i = 0; i < p.num_vertices(); ++i) {
      const Eigen::Vector4d x(p.positions[i * 3], p.positions[i * 3 + 1], p.positions[i * 3 + 2],
                              1.0);
      const Eigen::Vector3d w = (p.world * x).head<3>();
      for (int c = 0; c < 3; ++c) v[i * 3 + c] = static_cast<float>(w[c]);
      all_box.extend(w);
      s.bounds_[part].extend(w);
      Eigen::Vector3d n =
          nrm_m * Eigen::Vector3d(p.normals[i * 3], p.normals[i * 3 + 1], p.normals[i * 3 + 2]);
      n.normalize();
      for (int c = 0; c < 3; ++c) md.normals[i * 3 + c] = static_cast<float>(n[c]);
    }
    // A mirroring transform flips the winding; geometric normals are face-forwarded anyway.
    std::copy(p.indices.begin(), p.indices.end(), ix);
    if (is_head) {
      const auto base = static_cast<uint32_t>(s.head_vertices_.size());
      md.first_vertex = base;
      for (size_t i = 0; i < p.num_vertices(); ++i)
        s.head_vertices_.emplace_back(v[i * 3], v[i * 3 + 1], v[i * 3 + 2]);
      for (const uint32_t k : p.indices) s.head_triangles_.push_back(base + k);
    }
    md.indices = p.indices;
    md.uvs = p.uvs;
    md.texcoords = p.texcoords;
    if (md.texcoords.empty() && !p.uvs.empty()) md.texcoords.push_back(p.uvs);
    md.uv_per_unit.resize(md.texcoords.size());
    for (size_t set = 0; set < md.texcoords.size(); ++set) {
      const std::vector<float>& uv = md.texcoords[set];
      if (uv.empty()) continue;
      std::vector<float>& scale = md.uv_per_unit[set];
      scale.resize(p.indices.size() / 3);
      for (size_t t = 0; t < scale.size(); ++t) {
        const uint32_t* k = &p.indices[t * 3];
        const Eigen::Vector3d a(v[k[0] * 3], v[k[0] * 3 + 1], v[k[0] * 3 + 2]);
        const Eigen::Vector3d b(v[k[1] * 3], v[k[1] * 3 + 1], v[k[1] * 3 + 2]);
        const Eigen::Vector3d c(v[k[2] * 3], v[k[2] * 3 + 1], v[k[2] * 3 + 2]);
        const double world = (b - a).cross(c - a).norm();
        const double du1 = uv[k[1] * 2] - uv[k[0] * 2], dv1 = uv[k[1] * 2 + 1] - uv[k[0] * 2 + 1];
        const double du2 = uv[k[2] * 2] - uv[k[0] * 2], dv2 = uv[k[2] * 2 + 1] - uv[k[0] * 2 + 1];
        const double tex = std::abs(du1 * dv2 - du2 * dv1);
        scale[t] = world > 0 && std::isfinite(tex / world) ? float(std::sqrt(tex / world)) : 0.0f;
      }
    }
    md.material = p.material >= 0 ? p.material : options.default_material;
    md.surface = options.surface[pi];
    if (md.material < static_cast<int>(s.cutout_.size()) && s.cutout_[md.material].enabled) {
      md.cutout = &s.cutout_[md.material];
      rtcSetGeometryIntersectFilterFunction(g.get(), AlphaCutoutFilter);
      rtcSetGeometryOccludedFilterFunction(g.get(), AlphaCutoutFilter);
    }
    s.UpdateTangents(v, &md);
    const bool refit = is_head && deforming_head;
    if (refit) rtcSetGeometryBuildQuality(g.get(), RTC_BUILD_QUALITY_REFIT);
    rtcCommitGeometry(g.get());
    const unsigned id = rtcAttachGeometry(s.part_scene_[part].get(), g.get());
    if (refit) {
      if (s.head_geometry_.size() <= id) {
        s.head_geometry_.resize(id + 1);
        s.head_vertex_buffer_.resize(id + 1);
      }
      s.head_geometry_[id] = g.get();  // the head's scene holds a reference
      s.head_vertex_buffer_[id] = v;
    }
    std::vector<MeshData>& list = s.part_meshes_[part];
    if (list.size() <= id) list.resize(id + 1);
    list[id] = std::move(md);
    s.triangles_ += static_cast<int64_t>(p.num_triangles());
  }
  // The filters' user data: the meshes, now that their lists no longer grow.
  for (int part = 0; part < 2; ++part)
    for (size_t id = 0; id < s.part_meshes_[part].size(); ++id) {
      MeshData& md = s.part_meshes_[part][id];
      if (!md.cutout) continue;
      RTCGeometry g = rtcGetGeometry(s.part_scene_[part].get(), static_cast<unsigned>(id));
      rtcSetGeometryUserData(g, &md);
      rtcCommitGeometry(g);
    }
  for (SceneHandle& part : s.part_scene_) rtcCommitScene(part.get());
  s.top_ = SceneHandle(rtcNewScene(device));
  {
    GeometryHandle static_instance = NewInstance(device, s.part_scene_[0].get());
    rtcAttachGeometry(s.top_.get(), static_instance.get());
  }
  s.head_instance_ = NewInstance(device, s.part_scene_[1].get());
  s.head_inst_id_ = rtcAttachGeometry(s.top_.get(), s.head_instance_.get());
  s.head_top_ = SceneHandle(rtcNewScene(device));
  s.head_only_instance_ = NewInstance(device, s.part_scene_[1].get());
  rtcAttachGeometry(s.head_top_.get(), s.head_only_instance_.get());
  rtcCommitScene(s.head_top_.get());
  rtcCommitScene(s.top_.get());
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE)
    return Internal("embree: building the scene failed");
  s.scene_scale_ = static_cast<float>(all_box.diagonal().norm());
  return s;
}

void EmbreeScene::SetHeadTransform(const Eigen::Matrix3d& rot, const Eigen::Vector3d& t,
                                   bool head_only_too) {
  float xfm[12];
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) xfm[c * 3 + k] = static_cast<float>(rot(k, c));
  for (int k = 0; k < 3; ++k) xfm[9 + k] = static_cast<float>(t[k]);
  rtcSetGeometryTransform(head_instance_.get(), 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  rtcCommitGeometry(head_instance_.get());
  rtcCommitScene(top_.get());
  if (head_only_too) {
    rtcSetGeometryTransform(head_only_instance_.get(), 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
    rtcCommitGeometry(head_only_instance_.get());
    rtcCommitScene(head_top_.get());
  }
}

void EmbreeScene::UpdateTangents(const float* vertices, MeshData* md) const {
  const int set = md->material >= 0 && md->material < static_cast<int>(normal_texcoord_.size())
                      ? normal_texcoord_[md->material]
                      : -1;
  const std::vector<float>* uv = md->Texcoords(set);
  if (!uv) return;
  ComputeTangents(vertices, md->normals.data(), md->normals.size() / 3, uv->data(), md->indices,
                  &md->tangents);
}

void EmbreeScene::CommitHead(bool head_only_too) {
  rtcCommitScene(part_scene_[1].get());
  rtcCommitScene(top_.get());
  if (head_only_too) rtcCommitScene(head_top_.get());
}

void EmbreeScene::SetHeadEnabled(bool enabled) {
  if (enabled) {
    rtcEnableGeometry(head_instance_.get());
  } else {
    rtcDisableGeometry(head_instance_.get());
  }
  rtcCommitScene(top_.get());
}

void EmbreeScene::Intersect16(const int* valid, Target target, RTCRayHit16* rh) const {
  RTCIntersectContext ctx = Context(/*coherent=*/true);
  rtcIntersect16(valid, target == Target::kAll ? top_.get() : head_top_.get(), &ctx, rh);
}

void EmbreeScene::Occluded16(const int* valid, Target target, RTCRay16* r) const {
  RTCIntersectContext ctx = Context(/*coherent=*/false);
  rtcOccluded16(valid, target == Target::kAll ? top_.get() : head_top_.get(), &ctx, r);
}

void EmbreeScene::ResolveTies(int n, const float* far, float tie_tolerance, RTCRayHit16* rh) const {
  alignas(64) int tie[16];
  int ties = 0;
  for (int i = 0; i < 16; ++i) {
    const bool hit = i < n && Hit(*rh, i);
    if (hit) rh->hit.instID[0][i] = head_inst_id_;  // head_top's instance is `top`'s head
    tie[i] = hit && rh->ray.tfar[i] >= far[i] * (1 - tie_tolerance) ? -1 : 0;
    ties += tie[i] != 0;
  }
  if (ties == 0) return;
  // The whole packet again, exactly as a full trace casts it: Embree's coherent traversal
  // order (and so the tie's winner) depends on the packet's active lanes.
  alignas(64) RTCRayHit16 full = *rh;
  alignas(64) int valid[16];
  for (int i = 0; i < 16; ++i) {
    valid[i] = i < n ? -1 : 0;
    full.ray.tfar[i] = kRayInf;
    full.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    full.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  Intersect16(valid, Target::kAll, &full);
  for (int i = 0; i < 16; ++i) {
    if (!tie[i]) continue;
    rh->ray.tfar[i] = full.ray.tfar[i];
    rh->hit.Ng_x[i] = full.hit.Ng_x[i];
    rh->hit.Ng_y[i] = full.hit.Ng_y[i];
    rh->hit.Ng_z[i] = full.hit.Ng_z[i];
    rh->hit.u[i] = full.hit.u[i];
    rh->hit.v[i] = full.hit.v[i];
    rh->hit.primID[i] = full.hit.primID[i];
    rh->hit.geomID[i] = full.hit.geomID[i];
    rh->hit.instID[0][i] = full.hit.instID[0][i];
  }
}

}  // namespace headwarp::render
