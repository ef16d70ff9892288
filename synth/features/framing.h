// Framing: the ONE place that decides how many feature frames a waveform has and which samples
// each frame sees. Every feature (energy, loudness, voicing, both F0 trackers) goes through it,
// so all channels share the project clock (core/clock.h): frame i is centred on sample
// i * hop_samples, i.e. at t = i * 10 ms for the default 16 kHz / 160-sample hop.
//
// Frame count: a signal of N samples has ceil(N / hop) frames (the track then covers
// N / sample_rate seconds, as core::NumFrames says), except that a signal shorter than one
// analysis window (N < window_samples, 400 samples = 25 ms at 16 kHz) has NO frames: there is
// not one full window of evidence in it. Examples at 16 kHz, hop 160, window 400:
// N = 0, 1, 399 -> 0 frames; N = 400 -> 3; N = 401 -> 3; N = 16000 -> 100.
//
// Edges: frame i covers samples [i * hop - window / 2, i * hop - window / 2 + window). Indices
// outside [0, N) are mirrored about the end samples (x[-1] = x[0], x[-2] = x[1], ...;
// x[N] = x[N - 1], ...), so edge frames keep the level and periodicity of the signal instead
// of being diluted by zeros. Analyses with a longer window (the F0 tracker's) use the same
// centres and the same mirroring through FrameGeometry with another window length.
#pragma once

#include <cstdint>
#include <span>

namespace headwarp::features {

struct FrameGeometry {
  double sample_rate_hz = 16000.0;
  int64_t hop_samples = 160;     // 10 ms at 16 kHz
  int64_t window_samples = 400;  // 25 ms at 16 kHz

  double frame_rate_hz() const { return sample_rate_hz / static_cast<double>(hop_samples); }
};

// The default geometry: 16 kHz, 10 ms hop, 25 ms window (paper §3.1.2).
inline FrameGeometry DefaultFrameGeometry() { return FrameGeometry{}; }

// Number of frames of a signal of `num_samples` samples (0 when shorter than a window).
int64_t NumFeatureFrames(int64_t num_samples, const FrameGeometry& geometry);

// Index of the sample at the centre of frame i (i * hop).
inline int64_t CentreSampleOfFrame(int64_t i, const FrameGeometry& geometry) {
  return i * geometry.hop_samples;
}

// Index of the first sample of frame i (may be negative at the start: see the mirroring).
inline int64_t FirstSampleOfFrame(int64_t i, const FrameGeometry& geometry) {
  return i * geometry.hop_samples - geometry.window_samples / 2;
}

// Index into [0, n) of sample `index` after mirroring about the ends (n >= 1). Valid for
// -n <= index < 2n, which covers every frame of a signal that has frames.
int64_t MirrorIndex(int64_t index, int64_t n);

// Copies the `window_samples` samples of frame i (mirrored at the edges) into `out`, which
// must have window_samples elements. `samples` must be non-empty.
void CopyFrame(std::span<const float> samples, int64_t i, const FrameGeometry& geometry,
               std::span<float> out);

// Copies `count` samples starting at `first` (mirrored at the edges) into `out`.
void CopySpan(std::span<const float> samples, int64_t first, int64_t count, std::span<float> out);

}  // namespace headwarp::features
