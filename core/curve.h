// Time series with an explicit rate, and RotationCurve: the head pose over time.
//
// Both follow the clock of core/clock.h: sample i is at t = i / rate_hz; N samples cover
// N / rate_hz seconds. A RotationCurve holds rotation vectors (radians) of the head relative
// to the torso in glTF axes (+X subject's left, +Y up, +Z out of the face): r.x ~ pitch,
// r.y ~ yaw, r.z ~ roll. Resampling interpolates by quaternion slerp, never per component.
#pragma once

#include <cstdint>
#include <vector>

#include "core/clock.h"
#include "core/rotation.h"
#include "core/status.h"

namespace headwarp {

template <typename T>
struct TimeSeries {
  double rate_hz = 100.0;
  std::vector<T> samples;

  int64_t size() const { return static_cast<int64_t>(samples.size()); }
  bool empty() const { return samples.empty(); }
  double duration_s() const { return static_cast<double>(samples.size()) / rate_hz; }
  double time_s(int64_t i) const { return FrameTime(i, rate_hz); }
};

struct RotationCurve {
  double rate_hz = 100.0;
  std::vector<Vec3> r;  // rotation vectors, radians

  int64_t size() const { return static_cast<int64_t>(r.size()); }
  bool empty() const { return r.empty(); }
  double duration_s() const { return static_cast<double>(r.size()) / rate_hz; }
  double time_s(int64_t i) const { return FrameTime(i, rate_hz); }

  // The pose at time t_s by slerp between the neighbouring samples; held constant before
  // the first and after the last sample. The curve must not be empty.
  Vec3 At(double t_s) const;
};

// `num_frames` samples at `rate_hz` (frame j at j / rate_hz), each the slerp of `curve` at
// that time. With num_frames < 0, enough frames to cover the curve's duration.
RotationCurve Resample(const RotationCurve& curve, double rate_hz, int64_t num_frames = -1);

// The samples in [start_s, start_s + duration_s) re-timed to start at 0 (by slerp, so the
// cut need not fall on a sample).
RotationCurve Slice(const RotationCurve& curve, double start_s, double duration_s);

// Ok when rate > 0 and every component is finite; otherwise names `what` and the frame.
Status ValidateCurve(const RotationCurve& curve, std::string_view what);

}  // namespace headwarp
