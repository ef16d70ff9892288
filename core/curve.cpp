#include "core/curve.h"

#include <cmath>
#include <string>

#include "core/limits.h"

namespace headwarp {

Vec3 RotationCurve::At(double t_s) const {
  HW_CHECK(!r.empty()) << "RotationCurve::At on an empty curve";
  const double pos = FramePosition(t_s, rate_hz);
  if (!(pos > 0)) return r.front();
  const auto last = static_cast<double>(r.size() - 1);
  if (pos >= last) return r.back();
  const auto i = static_cast<size_t>(pos);
  const double frac = pos - static_cast<double>(i);
  if (frac == 0.0) return r[i];
  return SlerpRotVec(r[i], r[i + 1], frac);
}

RotationCurve Resample(const RotationCurve& curve, double rate_hz, int64_t num_frames) {
  HW_CHECK(rate_hz > 0) << "rate_hz " << rate_hz;
  if (num_frames < 0) num_frames = NumFrames(curve.duration_s(), rate_hz);
  RotationCurve out;
  out.rate_hz = rate_hz;
  if (curve.empty()) return out;
  out.r.reserve(static_cast<size_t>(num_frames));
  for (int64_t j = 0; j < num_frames; ++j) out.r.push_back(curve.At(FrameTime(j, rate_hz)));
  return out;
}

RotationCurve Slice(const RotationCurve& curve, double start_s, double duration_s) {
  RotationCurve out;
  out.rate_hz = curve.rate_hz;
  if (curve.empty()) return out;
  const int64_t n = NumFrames(duration_s, curve.rate_hz);
  out.r.reserve(static_cast<size_t>(n));
  for (int64_t j = 0; j < n; ++j) out.r.push_back(curve.At(start_s + curve.time_s(j)));
  return out;
}

Status ValidateCurve(const RotationCurve& curve, std::string_view what) {
  if (!(curve.rate_hz > 0) || !std::isfinite(curve.rate_hz)) {
    return InvalidInput(what, "rate " + std::to_string(curve.rate_hz) + " Hz is not positive");
  }
  for (size_t i = 0; i < curve.r.size(); ++i) {
    if (!curve.r[i].allFinite()) {
      return InvalidInput(what, "frame " + std::to_string(i) + " has a non-finite rotation");
    }
    if (curve.r[i].cwiseAbs().maxCoeff() > limits::kMaxRotationRad) {
      return CheckCap(what, "frame " + std::to_string(i) + "'s largest rotation component (rad)",
                      curve.r[i].cwiseAbs().maxCoeff(), limits::kMaxRotationRad);
    }
  }
  return Status::Ok();
}

}  // namespace headwarp
