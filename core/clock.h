// The one clock convention (docs/architecture.md): frame i of any track is at t = i / rate_hz,
// the centre of its analysis window. A track of N frames covers N / rate_hz seconds. Every
// module converts between times and frame indices through these functions only.
#pragma once

#include <cstdint>

namespace headwarp {

// Frames needed to cover `duration_s` at `rate_hz`: ceil(duration_s * rate_hz), with a
// tolerance of 1e-9 frames so that 60 s at 25 fps is 1500 frames, not 1501.
int64_t NumFrames(double duration_s, double rate_hz);

// Time of frame `i`: i / rate_hz.
inline double FrameTime(int64_t i, double rate_hz) { return static_cast<double>(i) / rate_hz; }

// Fractional frame position of time `t_s`: t_s * rate_hz (frame i sits at position i).
inline double FramePosition(double t_s, double rate_hz) { return t_s * rate_hz; }

// Nearest frame to `t_s` (rounding half up), not clamped.
int64_t NearestFrame(double t_s, double rate_hz);

}  // namespace headwarp
