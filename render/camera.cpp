#include "render/camera.h"

#include <algorithm>
#include <cmath>

#include "core/rotation.h"

namespace headwarp::render {

Result<Camera> Camera::Create(const CameraConfig& cc, const Eigen::AlignedBox3d& head_box,
                              int width_px, int height_px, const std::string& config_path) {
  const double aspect = double(width_px) / height_px;
  const double tan_v = std::tan(DegToRad(cc.vfov_deg) / 2);
  Eigen::Vector3d pos, target;
  if (cc.fit_to_head) {
    const Eigen::Vector3d size = head_box.sizes();
    const Eigen::Vector3d up = cc.up.normalized();
    target = head_box.center() + cc.fit_offset * size.dot(up.cwiseAbs()) * up;
    const double extent = std::max(size.dot(up.cwiseAbs()), size.x() / aspect) * cc.fit_margin;
    const double dist = extent / 2 / tan_v + size.z() / 2;
    pos = target + cc.fit_direction.normalized() * dist;
  } else {
    pos = cc.position;
    target = cc.target;
  }
  const Eigen::Vector3d fwd = (target - pos).normalized();
  Eigen::Vector3d right = fwd.cross(cc.up);
  if (right.norm() < 1e-9)
    return InvalidInput(config_path, "camera.up is parallel to the view direction");
  right.normalize();
  const Eigen::Vector3d up = right.cross(fwd);
  Camera c;
  c.pos = pos.cast<float>();
  c.fwd = fwd.cast<float>();
  c.right = right.cast<float>();
  c.up = up.cast<float>();
  c.tan_half_v = static_cast<float>(tan_v);
  c.tan_half_h = static_cast<float>(tan_v * aspect);
  c.width_px = width_px;
  c.height_px = height_px;
  return c;
}

CullRect CullRectOf(const Camera& camera, const Eigen::AlignedBox3d& still,
                    const Eigen::AlignedBox3d& moving, const Eigen::Matrix3d& rot,
                    const Eigen::Vector3d& t) {
  CullRect r;
  r.valid = true;
  float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
  for (int b = 0; b < 2 && r.valid; ++b) {
    const Eigen::AlignedBox3d& box = b == 0 ? still : moving;
    if (box.isEmpty()) continue;
    for (int c = 0; c < 8; ++c) {
      Eigen::Vector3d p = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
      if (b == 1) p = rot * p + t;
      Eigen::Vector2f s;
      if (!camera.Project(p.cast<float>(), &s)) {
        r.valid = false;
        break;
      }
      x0 = std::min(x0, s.x());
      x1 = std::max(x1, s.x());
      y0 = std::min(y0, s.y());
      y1 = std::max(y1, s.y());
    }
  }
  r.x0 = x0 - 2;
  r.x1 = x1 + 2;
  r.y0 = y0 - 2;
  r.y1 = y1 + 2;
  return r;
}

}  // namespace headwarp::render
