// FeatureTrack: the acoustic features that drive head motion, at 100 Hz on the project clock
// (frame i centred at t = i / rate_hz; core/clock.h). Produced by features::Extract
// (synth/features/extract.h); consumed by the template model and the frame-wise baseline.
//
// Raw channels follow openSMILE's definitions (docs/references.md §2);
// the *_smooth channels are the paper's 13-frame moving averages (§3.1.2); log_f0_interp and
// voiced are the modelling-ready F0 channel (log F0 interpolated through unvoiced frames).
#pragma once

#include <cstdint>
#include <vector>

namespace headwarp::features {

struct FeatureTrack {
  double rate_hz = 100.0;

  std::vector<double> f0_hz;         // 0 on unvoiced frames
  std::vector<double> voicing_prob;  // [0, 1]
  std::vector<double> log_energy;    // ln(sum x^2 / N), floored
  std::vector<double> d_log_energy;  // HTK regression delta, window 2, per frame
  std::vector<double> loudness;      // (I / 1e-6)^0.3

  std::vector<double> log_energy_smooth;    // 13-frame centred moving average
  std::vector<double> d_log_energy_smooth;  // 13-frame centred moving average
  std::vector<double> loudness_smooth;      // 13-frame centred moving average

  std::vector<double> log_f0_interp;  // ln(F0 / 1 Hz), interpolated through unvoiced frames
  std::vector<uint8_t> voiced;        // 1 where f0_hz > 0

  int64_t size() const { return static_cast<int64_t>(f0_hz.size()); }
  double duration_s() const { return static_cast<double>(f0_hz.size()) / rate_hz; }
};

}  // namespace headwarp::features
