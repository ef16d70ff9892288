// Kinematics of a head-rotation curve on the rotation group: angular speed, angular
// acceleration and angular jerk magnitudes, and the L1 diversity of the pose.
//
// Input: a RotationCurve (rotation vectors, radians, any rate). Stages, in order:
//   1. resample by slerp to `analysis_rate_hz` (so every system is measured on one grid; the
//      default is the mocap's native 30 Hz, where natural motion resampled to 100 Hz and back
//      is exactly its captured samples, and where the study's videos are close to);
//   2. body angular velocity between frames k and k+1: w_k = log(R_k^-1 R_{k+1}) * rate
//      (rad/s) -- a difference on SO(3), not of rotation-vector components, so it is right at
//      any pose and across the +-pi wrap of rotation vectors;
//   3. angular acceleration a_k = (w_{k+1} - w_k) * rate (rad/s^2) and jerk
//      j_k = (a_{k+1} - a_k) * rate (rad/s^3). The body-frame derivative of w has the same
//      magnitude as the world-frame one (the w x w term vanishes), so magnitudes are exact to
//      first order in the frame spacing.
// Outputs are magnitudes: N-1 speeds, N-2 accelerations, N-3 jerks for N resampled frames.
#pragma once

#include <vector>

#include "core/curve.h"
#include "core/rotation.h"

namespace headwarp::eval {

struct KinematicsOptions {
  // Resample to this rate first (Hz); <= 0 keeps the curve's own rate.
  double analysis_rate_hz = 30.0;
};

struct Kinematics {
  double rate_hz = 0.0;                      // the analysis rate actually used
  std::vector<Vec3> angular_velocity_rad_s;  // body frame, between frames k and k+1
  std::vector<double> speed_rad_s;           // |w_k|, N-1 values
  std::vector<double> acceleration_rad_s2;   // N-2 values
  std::vector<double> jerk_rad_s3;           // N-3 values
};

// An empty or one-frame curve gives empty vectors. The curve must be valid (ValidateCurve).
Kinematics ComputeKinematics(const RotationCurve& curve, const KinematicsOptions& options = {});

// L1 diversity (EMAGE/BEAT "L1div", docs/references.md §6.2): the mean over frames of
// sum_i |x_t,i - mean(x_i)| over the three rotation-vector components, radians. Computed on
// the curve's own samples (no resampling). 0 for an empty curve.
double L1Diversity(const RotationCurve& curve);

}  // namespace headwarp::eval
