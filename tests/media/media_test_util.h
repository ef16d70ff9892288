// Fixtures for the media tests: WAV files written byte by byte (so the expected samples are
// known exactly), tones, sine fits and correlations, and ffmpeg CLI conversions.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace headwarp::media::testing {

enum class WavFormat { kU8, kS16, kS24, kS32, kF32, kF64 };

// Writes a RIFF/WAVE file. `interleaved` holds frames * channels values in [-1, 1].
// `extensible` writes WAVE_FORMAT_EXTENSIBLE (what most tools write for > 2 channels, 24 bit).
void WriteWav(const std::filesystem::path& path, WavFormat format, int rate_hz, int channels,
              const std::vector<double>& interleaved, bool extensible = false);

// amplitude * sin(2 pi f t + phase_rad), t = n / rate.
std::vector<double> Tone(double f_hz, double amplitude, double rate_hz, int64_t n,
                         double phase_rad = 0.0);

// Least-squares fit of a * sin(2 pi f t + phi) (+ dc) to x[begin, end).
struct SineFit {
  double amplitude = 0;
  double phase_rad = 0;     // wrapped to (-pi, pi]
  double residual_rms = 0;  // rms of x minus the fitted sine
};
SineFit FitSine(const std::vector<float>& x, double rate_hz, double f_hz, int64_t begin,
                int64_t end);

// The frequency in [lo, hi] Hz maximising the fitted amplitude (golden-section on the fit).
double PeakFrequency(const std::vector<float>& x, double rate_hz, double lo_hz, double hi_hz,
                     int64_t begin, int64_t end);

// Pearson correlation of a[i] and b[i + lag] over the overlap.
double Correlation(const std::vector<float>& a, const std::vector<float>& b, int64_t lag);

// Wrapped phase difference in (-pi, pi].
double PhaseDiff(double a, double b);

// Runs `ffmpeg -nostdin -v error -y -i in ARGS out`; returns "" or the error output.
std::string FfmpegConvert(const std::filesystem::path& in, const std::string& args,
                          const std::filesystem::path& out);

}  // namespace headwarp::media::testing
