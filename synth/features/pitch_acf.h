// ACF/cepstrum pitch: openSMILE's cPitchACF re-implemented from its description
// (docs/references.md §2.3); the paper's F0 and the voicing_prob channel of every track.
//
// Per 25 ms frame (16 kHz, 400 samples, Hamming window, zero-padded to a 512-point FFT):
//   1. power spectrum -> inverse FFT = autocorrelation r[k];
//   2. voicing probability = highest local maximum of r at lags fs/max_pitch .. fs/min_pitch
//      (and at most N/2 = 256, so about 62.5 Hz is the lowest reachable F0), divided by r[0];
//   3. log magnitude spectrum -> inverse FFT = real cepstrum c[k]; F0 = fs / (the first local
//      maximum of c in the same lag range that exceeds 0.6 (max c + mean |c|) over the range),
//      refined by parabolic interpolation; F0 = 0 when the voicing probability is below 0.55.
#pragma once

#include <span>
#include <vector>

#include "synth/features/framing.h"

namespace headwarp::features {

struct AcfPitchOptions {
  double min_pitch_hz = 50.0;
  double max_pitch_hz = 500.0;       // the paper's setting
  double voicing_cutoff = 0.55;      // F0 = 0 below this voicing probability
  double cepstrum_peak_ratio = 0.6;  // threshold factor of step 3
  bool compute_f0 = true;            // false: voicing probability only (steps 1-2)
};

struct AcfPitch {
  std::vector<double> f0_hz;         // 0 when unvoiced
  std::vector<double> voicing_prob;  // [0, 1]
};

// `samples` at geometry.sample_rate_hz (16 kHz expected), frames as framing.h defines.
AcfPitch TrackPitchAcf(std::span<const float> samples, const FrameGeometry& geometry,
                       const AcfPitchOptions& options);

}  // namespace headwarp::features
