// Waveform: mono audio as float samples in [-1, 1] at a known rate. media::DecodeAudio makes
// one from any file FFmpeg reads; the feature extractors take one. Sample n is at
// t = n / sample_rate_hz.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace headwarp {

struct Waveform {
  double sample_rate_hz = 16000.0;
  std::vector<float> samples;

  int64_t size() const { return static_cast<int64_t>(samples.size()); }
  double duration_s() const { return static_cast<double>(samples.size()) / sample_rate_hz; }
};

}  // namespace headwarp
