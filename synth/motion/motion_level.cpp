#include "synth/motion/motion_level.h"

#include <algorithm>
#include <cmath>

namespace headwarp::motion {

namespace {

// Starting point of the Karcher iteration: the normalised sum of the samples' quaternions,
// each on the hemisphere of the first (q and -q are one rotation).
Vec3 ChordalMean(const RotationCurve& curve) {
  const Quat first = QuatFromRotVec(curve.r.front());
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const Vec3& r : curve.r) {
    Quat q = QuatFromRotVec(r);
    if (q.coeffs().dot(first.coeffs()) < 0) q.coeffs() = -q.coeffs();
    sum += q.coeffs();
  }
  if (sum.norm() == 0) return curve.r.front();
  Quat q;
  q.coeffs() = sum / sum.norm();
  return RotVecFromQuat(q);
}

}  // namespace

MotionLevel MeasureMotionLevel(const RotationCurve& curve) {
  MotionLevel out;
  if (curve.empty()) return out;
  const double n = static_cast<double>(curve.size());
  Vec3 mean = ChordalMean(curve);
  // Gauss-Newton on the sum of squared geodesic distances; head motion is concentrated
  // (a few degrees), where it converges in a handful of steps.
  for (int it = 0; it < 100; ++it) {
    Vec3 step = Vec3::Zero();
    for (const Vec3& r : curve.r) step += RelativeRotVec(mean, r);
    step /= n;
    mean = ComposeRotVec(mean, step);
    if (step.norm() < 1e-15) break;
  }
  double sum_sq = 0;
  for (const Vec3& r : curve.r) sum_sq += RelativeRotVec(mean, r).squaredNorm();
  out.mean = mean;
  out.rms_rad = std::sqrt(sum_sq / n);
  return out;
}

RotationCurve ScaleAboutMean(const RotationCurve& curve, const Vec3& mean, double factor) {
  RotationCurve out;
  out.rate_hz = curve.rate_hz;
  out.r.reserve(curve.r.size());
  for (const Vec3& r : curve.r) {
    out.r.push_back(ComposeRotVec(mean, factor * RelativeRotVec(mean, r)));
  }
  return out;
}

std::string_view LevelMatchOutcomeName(LevelMatchOutcome outcome) {
  switch (outcome) {
    case LevelMatchOutcome::kScaled:
      return "scaled";
    case LevelMatchOutcome::kClamped:
      return "clamped";
    case LevelMatchOutcome::kReferenceStill:
      return "reference_still";
    case LevelMatchOutcome::kSystemStill:
      return "system_still";
  }
  return "scaled";
}

LevelMatch MatchMotionLevel(RotationCurve& curve, double reference_rad,
                            const LevelMatchOptions& options) {
  LevelMatch m;
  m.reference_rad = reference_rad;
  const MotionLevel level = MeasureMotionLevel(curve);
  m.system_rad = level.rms_rad;
  m.result_rad = level.rms_rad;
  if (reference_rad < options.still_rad) {
    m.outcome = LevelMatchOutcome::kReferenceStill;
    return m;
  }
  if (level.rms_rad < options.still_rad) {
    m.outcome = LevelMatchOutcome::kSystemStill;
    return m;
  }
  const double wanted = reference_rad / level.rms_rad;
  m.factor = std::clamp(wanted, options.min_factor, options.max_factor);
  m.outcome = m.factor == wanted ? LevelMatchOutcome::kScaled : LevelMatchOutcome::kClamped;
  curve = ScaleAboutMean(curve, level.mean, m.factor);
  m.result_rad = MeasureMotionLevel(curve).rms_rad;
  return m;
}

}  // namespace headwarp::motion
