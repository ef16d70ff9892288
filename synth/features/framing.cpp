#include "synth/features/framing.h"

#include <algorithm>
#include <cstring>

#include "core/check.h"

namespace headwarp::features {

int64_t NumFeatureFrames(int64_t num_samples, const FrameGeometry& geometry) {
  HW_CHECK_GT(geometry.hop_samples, 0);
  HW_CHECK_GT(geometry.window_samples, 0);
  if (num_samples < geometry.window_samples) return 0;
  return (num_samples + geometry.hop_samples - 1) / geometry.hop_samples;
}

int64_t MirrorIndex(int64_t index, int64_t n) {
  HW_CHECK_GE(n, 1);
  // Repeated mirroring keeps the function total even for very short signals (the mirror of
  // a mirror is periodic with period 2n).
  const int64_t period = 2 * n;
  int64_t k = index % period;
  if (k < 0) k += period;
  return k < n ? k : period - 1 - k;
}

void CopySpan(std::span<const float> samples, int64_t first, int64_t count, std::span<float> out) {
  const int64_t n = static_cast<int64_t>(samples.size());
  HW_CHECK_GE(n, 1);
  HW_CHECK_EQ(static_cast<int64_t>(out.size()), count);
  const int64_t lo = std::max<int64_t>(first, 0);
  const int64_t hi = std::min<int64_t>(first + count, n);
  if (lo == first && hi == first + count) {
    std::memcpy(out.data(), samples.data() + first, static_cast<size_t>(count) * sizeof(float));
    return;
  }
  for (int64_t k = 0; k < count; ++k) out[k] = samples[MirrorIndex(first + k, n)];
}

void CopyFrame(std::span<const float> samples, int64_t i, const FrameGeometry& geometry,
               std::span<float> out) {
  CopySpan(samples, FirstSampleOfFrame(i, geometry), geometry.window_samples, out);
}

}  // namespace headwarp::features
