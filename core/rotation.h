// Rotation math on Eigen (double precision): rotation vectors, unit quaternions, matrices and
// Euler angles in any of the 12 axis orders, intrinsic or extrinsic; composition and slerp.
//
// A rotation vector r = theta * axis (radians, theta in [0, pi]) is the project's head-pose
// representation (docs/architecture.md). Conversions are exact to rounding near theta = 0
// (series expansions, no 0/0) and correct near theta = pi (atan2, Shepperd's method).
// Matrices act on column vectors: v' = R v. Composition R(a) * R(b) applies b first.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>

#include "core/status.h"

namespace headwarp {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

Quat QuatFromRotVec(const Vec3& r);
// The quaternion is normalised first; the result has angle in [0, pi].
Vec3 RotVecFromQuat(const Quat& q);
Mat3 MatrixFromRotVec(const Vec3& r);
// `m` must be a rotation matrix (orthonormal, det +1) to rounding.
Vec3 RotVecFromMatrix(const Mat3& m);
// Rotation vector of R(a) * R(b).
Vec3 ComposeRotVec(const Vec3& a, const Vec3& b);
// Rotation vector of R(a)^-1 * R(b): b expressed relative to a.
Vec3 RelativeRotVec(const Vec3& a, const Vec3& b);

// Shortest-path spherical interpolation; t = 0 gives q0, t = 1 gives q1 (up to sign).
Quat Slerp(const Quat& q0, const Quat& q1, double t);
Vec3 SlerpRotVec(const Vec3& r0, const Vec3& r1, double t);

enum class Axis { kX = 0, kY = 1, kZ = 2 };

// An Euler-angle convention. angles[0] is about axes[0], and so on.
//   intrinsic "XYZ":  R = Rx(a0) * Ry(a1) * Rz(a2)   (rotate about the moving axes)
//   extrinsic "xyz":  R = Rz(a2) * Ry(a1) * Rx(a0)   (rotate about the fixed axes)
// Both Tait-Bryan (three different axes) and proper Euler orders (first == last) are allowed.
struct EulerOrder {
  std::array<Axis, 3> axes{Axis::kX, Axis::kY, Axis::kZ};
  bool intrinsic = true;

  // "XYZ" (upper case) is intrinsic, "xyz" (lower case) extrinsic, as in SciPy.
  static Result<EulerOrder> Parse(std::string_view text);
  std::string ToString() const;
};

Mat3 AxisRotation(Axis axis, double angle_rad);
Mat3 MatrixFromEuler(const Vec3& angles_rad, const EulerOrder& order);
// Angles with the middle one in [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper Euler); at
// gimbal lock the last angle is set to 0.
Vec3 EulerFromMatrix(const Mat3& m, const EulerOrder& order);

// Radians <-> degrees.
constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace headwarp
