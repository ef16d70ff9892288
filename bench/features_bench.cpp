// features_bench: speed of features::Extract (the full feature set: energy, loudness, ACF
// voicing, F0, deltas, smoothing, modelling F0) on 10 minutes of speech-like audio at 16 kHz,
// single thread, for both trackers. The reported `x_real_time` counter is audio seconds per
// CPU second of this single thread (the target: >= 500 for the default tracker);
// CPU time, not wall time, so that other work on a shared machine does not count.
//
// The audio is synthetic but speech-like (syllable-rate voiced stretches with a moving F0,
// formant-like resonances, pauses and noise bursts) so that the tracker's work (candidates per
// frame, voiced/unvoiced mix) is realistic; the program needs no data files.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/log.h"
#include "synth/features/extract.h"

namespace {

using headwarp::Waveform;
using namespace headwarp::features;

Waveform SpeechLike(double duration_s) {
  const double fs = 16000.0;
  Waveform w{fs, std::vector<float>(static_cast<size_t>(duration_s * fs), 0.0f)};
  std::mt19937 rng(12345);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  size_t i = 0;
  double phase = 0.0;
  while (i < w.samples.size()) {
    const double seg_s = 0.1 + 0.25 * uni(rng);
    const size_t len = std::min(w.samples.size() - i, static_cast<size_t>(seg_s * fs));
    const double kind = uni(rng);
    const double f_start = 90.0 + 180.0 * uni(rng), f_end = f_start * (0.8 + 0.4 * uni(rng));
    for (size_t k = 0; k < len; ++k, ++i) {
      const double u = static_cast<double>(k) / static_cast<double>(len);
      double v = 0.0;
      if (kind < 0.6) {  // voiced: harmonics with a spectral tilt and a moving F0
        const double f0 = f_start + (f_end - f_start) * u;
        phase += 2.0 * std::numbers::pi * f0 / fs;
        for (int h = 1; h <= 20 && h * f0 < 7000.0; ++h) v += std::sin(h * phase) / h;
        v *= 0.1 * std::sin(std::numbers::pi * u);
      } else if (kind < 0.8) {  // fricative-like noise
        v = 0.03 * gauss(rng);
      } else {  // pause with a little background noise
        v = 0.001 * gauss(rng);
      }
      w.samples[i] = static_cast<float>(v);
    }
  }
  return w;
}

void BM_Extract(benchmark::State& state, PitchTracker tracker) {
  headwarp::SetLogLevel(headwarp::LogLevel::kWarning);
  const double duration_s = 600.0;
  static const Waveform wave = SpeechLike(duration_s);
  FeatureOptions options;
  options.tracker = tracker;
  for (auto _ : state) {
    auto track = Extract(wave, options);
    benchmark::DoNotOptimize(track);
  }
  state.counters["x_real_time"] = benchmark::Counter(
      duration_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_Extract, default_tracker, PitchTracker::kDefault)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK_CAPTURE(BM_Extract, acf_tracker, PitchTracker::kAcf)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
