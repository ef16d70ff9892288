#include "core/rotation.h"

#include <cctype>
#include <cmath>

namespace headwarp {

Quat QuatFromRotVec(const Vec3& r) {
  const double theta = r.norm();
  // sin(theta/2)/theta by its series below 1e-4: the first dropped term is theta^4/3840.
  const double k = theta < 1e-4 ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
  return Quat(std::cos(0.5 * theta), k * r.x(), k * r.y(), k * r.z());
}

Vec3 RotVecFromQuat(const Quat& q_in) {
  Quat q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // angle in [0, pi]
  const Vec3 v = q.vec();
  const double n = v.norm();
  const double w = q.w();
  // theta = 2 atan2(n, w); r = v * theta / n. Near 0 use the series of 2 atan(n/w)/n.
  double k;
  if (n < 1e-6 * w) {
    const double x2 = (n / w) * (n / w);
    k = 2.0 / w * (1.0 - x2 / 3.0);
  } else {
    k = 2.0 * std::atan2(n, w) / n;
  }
  return k * v;
}

Mat3 MatrixFromRotVec(const Vec3& r) { return QuatFromRotVec(r).toRotationMatrix(); }

Vec3 RotVecFromMatrix(const Mat3& m) { return RotVecFromQuat(Quat(m)); }

Vec3 ComposeRotVec(const Vec3& a, const Vec3& b) {
  return RotVecFromQuat(QuatFromRotVec(a) * QuatFromRotVec(b));
}

Vec3 RelativeRotVec(const Vec3& a, const Vec3& b) {
  return RotVecFromQuat(QuatFromRotVec(a).conjugate() * QuatFromRotVec(b));
}

Quat Slerp(const Quat& q0, const Quat& q1_in, double t) {
  Quat q1 = q1_in;
  double d = q0.dot(q1);
  if (d < 0) {  // shortest path
    q1.coeffs() = -q1.coeffs();
    d = -d;
  }
  if (d > 1.0 - 1e-12) {  // nearly equal: linear blend, then renormalise
    Quat q(q0.coeffs() * (1.0 - t) + q1.coeffs() * t);
    return q.normalized();
  }
  const double theta = std::acos(d);
  const double s = std::sin(theta);
  const double w0 = std::sin((1.0 - t) * theta) / s;
  const double w1 = std::sin(t * theta) / s;
  return Quat(q0.coeffs() * w0 + q1.coeffs() * w1);
}

Vec3 SlerpRotVec(const Vec3& r0, const Vec3& r1, double t) {
  return RotVecFromQuat(Slerp(QuatFromRotVec(r0), QuatFromRotVec(r1), t));
}

Result<EulerOrder> EulerOrder::Parse(std::string_view text) {
  auto bad = [&] {
    return InvalidInput({}, "Euler order '" + std::string(text) + "' is not valid",
                        "use three axis letters, upper case for intrinsic (e.g. 'YXZ') or lower "
                        "case for extrinsic (e.g. 'zxy'), with no axis twice in a row");
  };
  if (text.size() != 3) return bad();
  EulerOrder order;
  const bool upper = std::isupper(static_cast<unsigned char>(text[0]));
  order.intrinsic = upper;
  for (int i = 0; i < 3; ++i) {
    const char c = text[i];
    if (static_cast<bool>(std::isupper(static_cast<unsigned char>(c))) != upper) return bad();
    switch (std::tolower(static_cast<unsigned char>(c))) {
      case 'x':
        order.axes[i] = Axis::kX;
        break;
      case 'y':
        order.axes[i] = Axis::kY;
        break;
      case 'z':
        order.axes[i] = Axis::kZ;
        break;
      default:
        return bad();
    }
  }
  if (order.axes[0] == order.axes[1] || order.axes[1] == order.axes[2]) return bad();
  return order;
}

std::string EulerOrder::ToString() const {
  std::string s;
  for (Axis a : axes) s += static_cast<char>((intrinsic ? 'X' : 'x') + static_cast<int>(a));
  return s;
}

Mat3 AxisRotation(Axis axis, double angle_rad) {
  Vec3 v = Vec3::Zero();
  v[static_cast<int>(axis)] = 1.0;
  return Eigen::AngleAxisd(angle_rad, v).toRotationMatrix();
}

Mat3 MatrixFromEuler(const Vec3& angles_rad, const EulerOrder& order) {
  const Mat3 r0 = AxisRotation(order.axes[0], angles_rad[0]);
  const Mat3 r1 = AxisRotation(order.axes[1], angles_rad[1]);
  const Mat3 r2 = AxisRotation(order.axes[2], angles_rad[2]);
  return order.intrinsic ? Mat3(r0 * r1 * r2) : Mat3(r2 * r1 * r0);
}

namespace {

// Angle of a rotation about `axis` given as the matrix m (m = AxisRotation(axis, angle)).
double AngleAbout(const Mat3& m, int axis) {
  const int p = (axis + 1) % 3, q = (axis + 2) % 3;
  return std::atan2(m(q, p), m(p, p));
}

// Intrinsic R = R_i(a) R_j(b) R_k(c).
Vec3 IntrinsicEuler(const Mat3& m, int i, int j, int k) {
  Vec3 out;
  if (i != k) {                                            // Tait-Bryan
    const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;  // +1 for cyclic (i, j, k)
    const double sb = s * m(i, k);
    const double cb = std::hypot(m(i, i), m(i, j));
    out[1] = std::atan2(sb, cb);
    if (cb > 1e-10) {
      out[0] = std::atan2(-s * m(j, k), m(k, k));
      out[2] = std::atan2(-s * m(i, j), m(i, i));
      return out;
    }
  } else {  // proper Euler: R = R_i(a) R_j(b) R_i(c), m the third axis
    const int third = 3 - i - j;
    const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;  // +1 for cyclic (i, j, third)
    const double sb = std::hypot(m(i, j), m(i, third));
    out[1] = std::atan2(sb, m(i, i));
    if (sb > 1e-10) {
      out[0] = std::atan2(m(j, i), -s * m(third, i));
      out[2] = std::atan2(m(i, j), s * m(i, third));
      return out;
    }
  }
  // Gimbal lock: only a combination of the first and last angles is defined; set the last
  // to 0 and read the first from R * R_j(b)^T = R_i(a).
  out[2] = 0.0;
  const Mat3 ri = m * AxisRotation(static_cast<Axis>(j), out[1]).transpose();
  out[0] = AngleAbout(ri, i);
  return out;
}

}  // namespace

Vec3 EulerFromMatrix(const Mat3& m, const EulerOrder& order) {
  const int a0 = static_cast<int>(order.axes[0]);
  const int a1 = static_cast<int>(order.axes[1]);
  const int a2 = static_cast<int>(order.axes[2]);
  if (order.intrinsic) return IntrinsicEuler(m, a0, a1, a2);
  // Extrinsic (a0, a1, a2) = intrinsic (a2, a1, a0) with the angles reversed.
  const Vec3 rev = IntrinsicEuler(m, a2, a1, a0);
  return Vec3(rev[2], rev[1], rev[0]);
}

}  // namespace headwarp
