// Synthetic test signals with known F0, energy and loudness.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/waveform.h"

namespace headwarp::features::testing {

// Sum of `harmonics` harmonics of f0 with 1/k amplitudes, peak about `amplitude`.
inline Waveform HarmonicComplex(double f0_hz, double duration_s, double rate_hz = 16000.0,
                                int harmonics = 10, double amplitude = 0.3) {
  Waveform w{rate_hz, {}};
  const int64_t n = static_cast<int64_t>(std::llround(duration_s * rate_hz));
  w.samples.resize(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    double v = 0.0;
    for (int k = 1; k <= harmonics && k * f0_hz < 0.45 * rate_hz; ++k) {
      v += std::sin(2.0 * std::numbers::pi * k * f0_hz * t + 0.3 * k) / k;
    }
    w.samples[static_cast<size_t>(i)] = static_cast<float>(amplitude * v / 2.0);
  }
  return w;
}

// Glottal-like pulse train: one decaying resonance (a crude formant at 700 Hz) per period.
inline Waveform PulseTrain(double f0_hz, double duration_s, double rate_hz = 16000.0) {
  Waveform w{rate_hz, {}};
  const int64_t n = static_cast<int64_t>(std::llround(duration_s * rate_hz));
  w.samples.assign(static_cast<size_t>(n), 0.0f);
  const double period = rate_hz / f0_hz;
  for (double start = 0.0; start < static_cast<double>(n); start += period) {
    const int64_t s0 = static_cast<int64_t>(std::ceil(start));
    for (int64_t i = s0; i < n && i < s0 + static_cast<int64_t>(0.02 * rate_hz); ++i) {
      const double t = (static_cast<double>(i) - start) / rate_hz;
      w.samples[static_cast<size_t>(i)] += static_cast<float>(
          0.4 * std::exp(-t * 600.0) * std::sin(2.0 * std::numbers::pi * 700.0 * t));
    }
  }
  return w;
}

// Linear glide of F0 from f_start to f_end (harmonic complex, continuous phase).
inline Waveform Glide(double f_start_hz, double f_end_hz, double duration_s,
                      double rate_hz = 16000.0) {
  Waveform w{rate_hz, {}};
  const int64_t n = static_cast<int64_t>(std::llround(duration_s * rate_hz));
  w.samples.resize(static_cast<size_t>(n));
  double phase = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    const double f = f_start_hz + (f_end_hz - f_start_hz) * t / duration_s;
    double v = 0.0;
    for (int k = 1; k <= 8; ++k) v += std::sin(k * phase) / k;
    w.samples[static_cast<size_t>(i)] = static_cast<float>(0.15 * v);
    phase += 2.0 * std::numbers::pi * f / rate_hz;
  }
  return w;
}

inline void AddWhiteNoise(Waveform* w, double snr_db, unsigned seed) {
  double power = 0.0;
  for (float v : w->samples) power += static_cast<double>(v) * v;
  power /= static_cast<double>(w->samples.size());
  const double sd = std::sqrt(power / std::pow(10.0, snr_db / 10.0));
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, sd);
  for (float& v : w->samples) v = static_cast<float>(v + gauss(rng));
}

inline Waveform WhiteNoise(double duration_s, double sd, unsigned seed, double rate_hz = 16000.0) {
  Waveform w{rate_hz, std::vector<float>(static_cast<size_t>(duration_s * rate_hz))};
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, sd);
  for (float& v : w.samples) v = static_cast<float>(gauss(rng));
  return w;
}

inline Waveform Sine(double f_hz, double amplitude, double duration_s, double rate_hz = 16000.0) {
  Waveform w{rate_hz, std::vector<float>(static_cast<size_t>(duration_s * rate_hz))};
  for (size_t i = 0; i < w.samples.size(); ++i) {
    w.samples[i] = static_cast<float>(
        amplitude * std::sin(2.0 * std::numbers::pi * f_hz * static_cast<double>(i) / rate_hz));
  }
  return w;
}

}  // namespace headwarp::features::testing
