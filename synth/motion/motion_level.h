// Motion level: one number for "how much the head moves" in a stretch of motion, and the
// scaling that gives a curve another curve's level (docs/study.md, "Matching the motion
// level").
//
// The level of a curve is the RMS geodesic distance on SO(3) of its samples from their
// Karcher (intrinsic) mean M:
//
//   level = sqrt( (1/N) sum_i |log(M^-1 R_i)|^2 ),  M = argmin_M sum_i |log(M^-1 R_i)|^2
//
// in radians. Scaling by k in the tangent space around M, R_i' = M exp(k log(M^-1 R_i)),
// keeps M the Karcher mean (the tangent vectors still average to zero) and multiplies every
// distance from it by k, so the scaled curve's level is exactly k times the original's: one
// step reaches a target level, with no iteration and no jump (neighbouring samples stay
// neighbours). A speed-based level would not scale exactly under this map and would count
// capture jitter as motion.
#pragma once

#include <string_view>

#include "core/curve.h"
#include "core/rotation.h"

namespace headwarp::motion {

struct MotionLevel {
  Vec3 mean = Vec3::Zero();  // Karcher mean, rotation vector
  double rms_rad = 0;        // the level (0 for an empty curve)
};
MotionLevel MeasureMotionLevel(const RotationCurve& curve);

// R_i' = M exp(factor log(M^-1 R_i)) for every sample.
RotationCurve ScaleAboutMean(const RotationCurve& curve, const Vec3& mean, double factor);

struct LevelMatchOptions {
  // The factor is clamped to [min_factor, max_factor] (a warning names the clamp): a system
  // moving 4x less or more than the reference is a different system, not a louder one.
  double min_factor = 0.25;
  double max_factor = 4.0;
  // Below this level (0.01 degrees RMS) a curve is still: a still reference leaves the
  // system unscaled (factor 1), and a still system cannot be scaled (factor 1).
  double still_rad = DegToRad(0.01);
};

enum class LevelMatchOutcome { kScaled, kClamped, kReferenceStill, kSystemStill };
// "scaled", "clamped", "reference_still", "system_still".
std::string_view LevelMatchOutcomeName(LevelMatchOutcome outcome);

struct LevelMatch {
  double reference_rad = 0;
  double system_rad = 0;  // before scaling
  double factor = 1;      // applied
  double result_rad = 0;  // after scaling (measured)
  LevelMatchOutcome outcome = LevelMatchOutcome::kScaled;
};

// Scales `curve` in place to `reference_rad` (see the header comment and the options).
LevelMatch MatchMotionLevel(RotationCurve& curve, double reference_rad,
                            const LevelMatchOptions& options = {});

}  // namespace headwarp::motion
