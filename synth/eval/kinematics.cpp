#include "synth/eval/kinematics.h"

#include <cmath>

#include "core/check.h"

namespace headwarp::eval {

Kinematics ComputeKinematics(const RotationCurve& curve, const KinematicsOptions& options) {
  HW_CHECK(curve.rate_hz > 0.0) << "curve rate " << curve.rate_hz;
  Kinematics k;
  const bool resample = options.analysis_rate_hz > 0.0 && curve.size() > 0 &&
                        options.analysis_rate_hz != curve.rate_hz;
  const RotationCurve grid = resample ? Resample(curve, options.analysis_rate_hz) : curve;
  k.rate_hz = grid.rate_hz;
  const double rate = grid.rate_hz;
  const int64_t n = grid.size();
  if (n < 2) return k;

  // Quaternions once, then relative rotations between neighbours (step 2).
  std::vector<Quat> q(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) q[static_cast<size_t>(i)] = QuatFromRotVec(grid.r[i]);
  k.angular_velocity_rad_s.reserve(static_cast<size_t>(n - 1));
  k.speed_rad_s.reserve(static_cast<size_t>(n - 1));
  for (int64_t i = 0; i + 1 < n; ++i) {
    const Quat rel = q[static_cast<size_t>(i)].conjugate() * q[static_cast<size_t>(i + 1)];
    const Vec3 w = RotVecFromQuat(rel) * rate;
    k.angular_velocity_rad_s.push_back(w);
    k.speed_rad_s.push_back(w.norm());
  }
  // Step 3.
  std::vector<Vec3> acc;
  acc.reserve(k.angular_velocity_rad_s.size());
  for (size_t i = 0; i + 1 < k.angular_velocity_rad_s.size(); ++i) {
    acc.push_back((k.angular_velocity_rad_s[i + 1] - k.angular_velocity_rad_s[i]) * rate);
    k.acceleration_rad_s2.push_back(acc.back().norm());
  }
  for (size_t i = 0; i + 1 < acc.size(); ++i) {
    k.jerk_rad_s3.push_back(((acc[i + 1] - acc[i]) * rate).norm());
  }
  return k;
}

double L1Diversity(const RotationCurve& curve) {
  if (curve.empty()) return 0.0;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& r : curve.r) mean += r;
  mean /= static_cast<double>(curve.size());
  double sum = 0.0;
  for (const Vec3& r : curve.r) sum += (r - mean).cwiseAbs().sum();
  return sum / static_cast<double>(curve.size());
}

}  // namespace headwarp::eval
