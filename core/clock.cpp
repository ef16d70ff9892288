#include "core/clock.h"

#include <cmath>

#include "core/check.h"

namespace headwarp {

int64_t NumFrames(double duration_s, double rate_hz) {
  HW_CHECK(rate_hz > 0) << "rate_hz " << rate_hz;
  if (!(duration_s > 0)) return 0;
  return static_cast<int64_t>(std::ceil(duration_s * rate_hz - 1e-9));
}

int64_t NearestFrame(double t_s, double rate_hz) {
  return static_cast<int64_t>(std::floor(t_s * rate_hz + 0.5));
}

}  // namespace headwarp
