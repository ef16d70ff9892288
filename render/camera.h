// Camera: the renderer's pinhole camera, and the one projection that culling and the
// incremental frames' masks share.
//
//   CameraConfig + the head's bounds + image size -> Camera::Create (an explicit pose, or a
//   framing fitted to the head) -> per ray: PixelRay / PixelRays16 (image position in
//   pixels, y down, pixel centres at +0.5 -> unit world direction from `pos`)
//   -> per point: Project (world -> pixels, the inverse of PixelRay) -> CullRect (the pixel
//   rectangle outside which no ray can hit the scene's boxes).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "core/status.h"
#include "render/lanes.h"
#include "render/scene_config.h"

namespace headwarp::render {

struct Camera {
  Eigen::Vector3f pos{0, 0, 0}, fwd{0, 0, -1}, right{1, 0, 0}, up{0, 1, 0};  // world, unit
  float tan_half_h = 0, tan_half_v = 0;  // tangents of the half fields of view
  int width_px = 0, height_px = 0;

  // The camera of `config` for an image of width_px x height_px. With cc.fit_to_head it
  // looks along -fit_direction at `head_box` (world); `config_path` names the file in the
  // error a degenerate pose gives (camera.up parallel to the view direction).
  static Result<Camera> Create(const CameraConfig& cc, const Eigen::AlignedBox3d& head_box,
                               int width_px, int height_px, const std::string& config_path);

  // The unit direction of the ray through image point (px, py).
  Eigen::Vector3f PixelRay(float px, float py) const {
    const float sx = (2.0f * px / width_px - 1.0f) * tan_half_h;
    const float sy = (1.0f - 2.0f * py / height_px) * tan_half_v;
    Eigen::Vector3f d = fwd + sx * right + sy * up;
    d.normalize();
    return d;
  }
  // The same for 16 image points at once (the packets' arithmetic; the directions may differ
  // from PixelRay's in the last bit).
  void PixelRays16(const F16& px, const F16& py, F16* dx, F16* dy, F16* dz) const {
    const F16 sx = (2.0f * px / float(width_px) - 1.0f) * tan_half_h;
    const F16 sy = (1.0f - 2.0f * py / float(height_px)) * tan_half_v;
    const F16 x = fwd.x() + sx * right.x() + sy * up.x();
    const F16 y = fwd.y() + sx * right.y() + sy * up.y();
    const F16 z = fwd.z() + sx * right.z() + sy * up.z();
    const F16 inv = 1.0f / (x * x + y * y + z * z).sqrt();
    *dx = x * inv;
    *dy = y * inv;
    *dz = z * inv;
  }
  // The image position of world point `w`; false (and *px untouched) when w is not in
  // front of the camera.
  bool Project(const Eigen::Vector3f& w, Eigen::Vector2f* px) const {
    const Eigen::Vector3f d = w - pos;
    const float z = d.dot(fwd);
    if (z <= 1e-6f) return false;
    *px = Eigen::Vector2f((d.dot(right) / z / tan_half_h + 1.0f) * 0.5f * width_px,
                          (1.0f - d.dot(up) / z / tan_half_v) * 0.5f * height_px);
    return true;
  }
};

// The pixel rectangle that may see geometry: rays through pixels outside it miss both boxes.
struct CullRect {
  bool valid = false;  // false: some box corner is behind the camera, nothing is culled
  float x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  // Whether the pixels [bx, ex) x [by, ey) all lie outside.
  bool Outside(int bx, int ex, int by, int ey) const {
    return valid && (ex < x0 || bx > x1 || ey < y0 || by > y1);
  }
};

// The projected corners of `still` and of `moving` placed by x -> rot * x + t, with two
// pixels of margin. Empty boxes are skipped.
CullRect CullRectOf(const Camera& camera, const Eigen::AlignedBox3d& still,
                    const Eigen::AlignedBox3d& moving, const Eigen::Matrix3d& rot,
                    const Eigen::Vector3d& t);

}  // namespace headwarp::render
