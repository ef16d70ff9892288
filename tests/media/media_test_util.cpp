#include "tests/media/media_test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <numbers>

#include "tests/common/test_support.h"

namespace headwarp::media::testing {
namespace {

void Put(std::string& out, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

int64_t ClampRound(double x, int64_t lo, int64_t hi) {
  return std::clamp<int64_t>(static_cast<int64_t>(std::llround(x)), lo, hi);
}

}  // namespace

void WriteWav(const std::filesystem::path& path, WavFormat format, int rate_hz, int channels,
              const std::vector<double>& interleaved, bool extensible) {
  int bits = 16;
  bool is_float = false;
  switch (format) {
    case WavFormat::kU8:
      bits = 8;
      break;
    case WavFormat::kS16:
      bits = 16;
      break;
    case WavFormat::kS24:
      bits = 24;
      break;
    case WavFormat::kS32:
      bits = 32;
      break;
    case WavFormat::kF32:
      bits = 32;
      is_float = true;
      break;
    case WavFormat::kF64:
      bits = 64;
      is_float = true;
      break;
  }
  const int bytes = bits / 8;
  std::string data;
  data.reserve(interleaved.size() * bytes);
  for (const double x : interleaved) {
    if (format == WavFormat::kU8) {
      Put(data, static_cast<uint64_t>(ClampRound(x * 128.0 + 128.0, 0, 255)), 1);
    } else if (format == WavFormat::kF32) {
      const float f = static_cast<float>(x);
      uint32_t u;
      std::memcpy(&u, &f, 4);
      Put(data, u, 4);
    } else if (format == WavFormat::kF64) {
      uint64_t u;
      std::memcpy(&u, &x, 8);
      Put(data, u, 8);
    } else {
      const int64_t full = int64_t{1} << (bits - 1);
      const int64_t v = ClampRound(x * static_cast<double>(full), -full, full - 1);
      Put(data, static_cast<uint64_t>(v), bytes);
    }
  }
  std::string fmt;
  const int tag = is_float ? 3 : 1;
  Put(fmt, extensible ? 0xFFFE : tag, 2);
  Put(fmt, channels, 2);
  Put(fmt, rate_hz, 4);
  Put(fmt, static_cast<uint64_t>(rate_hz) * channels * bytes, 4);
  Put(fmt, channels * bytes, 2);
  Put(fmt, bits, 2);
  if (extensible) {
    Put(fmt, 22, 2);                                              // cbSize
    Put(fmt, bits, 2);                                            // valid bits
    Put(fmt, channels == 6 ? 0x3F : (channels == 2 ? 3 : 4), 4);  // channel mask
    Put(fmt, tag, 2);  // sub-format GUID: tag + fixed tail
    const unsigned char tail[14] = {0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80,
                                    0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71};
    fmt.append(reinterpret_cast<const char*>(tail), 14);
  }
  std::string file = "RIFF";
  Put(file, 4 + 8 + fmt.size() + 8 + data.size(), 4);
  file += "WAVEfmt ";
  Put(file, fmt.size(), 4);
  file += fmt;
  file += "data";
  Put(file, data.size(), 4);
  file += data;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out.write(file.data(), static_cast<std::streamsize>(file.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

std::vector<double> Tone(double f_hz, double amplitude, double rate_hz, int64_t n,
                         double phase_rad) {
  std::vector<double> x(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    x[static_cast<size_t>(i)] =
        amplitude *
        std::sin(2.0 * std::numbers::pi * f_hz * static_cast<double>(i) / rate_hz + phase_rad);
  }
  return x;
}

SineFit FitSine(const std::vector<float>& x, double rate_hz, double f_hz, int64_t begin,
                int64_t end) {
  // Normal equations for [sin, cos, 1].
  double m[3][3] = {}, r[3] = {};
  for (int64_t i = begin; i < end; ++i) {
    const double w = 2.0 * std::numbers::pi * f_hz * static_cast<double>(i) / rate_hz;
    const double b[3] = {std::sin(w), std::cos(w), 1.0};
    for (int p = 0; p < 3; ++p) {
      r[p] += b[p] * x[static_cast<size_t>(i)];
      for (int q = 0; q < 3; ++q) m[p][q] += b[p] * b[q];
    }
  }
  // Gaussian elimination (3x3, well conditioned for many samples).
  for (int c = 0; c < 3; ++c) {
    for (int rr = c + 1; rr < 3; ++rr) {
      const double k = m[rr][c] / m[c][c];
      for (int q = c; q < 3; ++q) m[rr][q] -= k * m[c][q];
      r[rr] -= k * r[c];
    }
  }
  double s[3];
  for (int c = 2; c >= 0; --c) {
    double acc = r[c];
    for (int q = c + 1; q < 3; ++q) acc -= m[c][q] * s[q];
    s[c] = acc / m[c][c];
  }
  SineFit fit;
  fit.amplitude = std::hypot(s[0], s[1]);
  fit.phase_rad = std::atan2(s[1], s[0]);  // a sin + b cos = A sin(w + atan2(b, a))
  double e2 = 0;
  for (int64_t i = begin; i < end; ++i) {
    const double w = 2.0 * std::numbers::pi * f_hz * static_cast<double>(i) / rate_hz;
    const double d = x[static_cast<size_t>(i)] - (s[0] * std::sin(w) + s[1] * std::cos(w) + s[2]);
    e2 += d * d;
  }
  fit.residual_rms = std::sqrt(e2 / static_cast<double>(end - begin));
  return fit;
}

double PeakFrequency(const std::vector<float>& x, double rate_hz, double lo_hz, double hi_hz,
                     int64_t begin, int64_t end) {
  // The fitted amplitude has side lobes: scan a grid finer than the main lobe, then refine
  // the best grid point by golden-section search.
  const double window_s = static_cast<double>(end - begin) / rate_hz;
  const double step = 0.25 / window_s;
  double best_f = lo_hz, best_a = -1;
  for (double f = lo_hz; f <= hi_hz; f += step) {
    const double a = FitSine(x, rate_hz, f, begin, end).amplitude;
    if (a > best_a) {
      best_a = a;
      best_f = f;
    }
  }
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = best_f - step, b = best_f + step;
  for (int it = 0; it < 40; ++it) {
    const double c = b - g * (b - a), d = a + g * (b - a);
    if (FitSine(x, rate_hz, c, begin, end).amplitude >
        FitSine(x, rate_hz, d, begin, end).amplitude) {
      b = d;
    } else {
      a = c;
    }
  }
  return (a + b) / 2.0;
}

double Correlation(const std::vector<float>& a, const std::vector<float>& b, int64_t lag) {
  const int64_t na = static_cast<int64_t>(a.size()), nb = static_cast<int64_t>(b.size());
  const int64_t i0 = std::max<int64_t>(0, -lag), i1 = std::min<int64_t>(na, nb - lag);
  if (i1 - i0 < 2) return 0.0;
  double sa = 0, sb = 0;
  for (int64_t i = i0; i < i1; ++i) {
    sa += a[static_cast<size_t>(i)];
    sb += b[static_cast<size_t>(i + lag)];
  }
  const double n = static_cast<double>(i1 - i0), ma = sa / n, mb = sb / n;
  double sab = 0, saa = 0, sbb = 0;
  for (int64_t i = i0; i < i1; ++i) {
    const double da = a[static_cast<size_t>(i)] - ma, db = b[static_cast<size_t>(i + lag)] - mb;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  return (saa > 0 && sbb > 0) ? sab / std::sqrt(saa * sbb) : 0.0;
}

double PhaseDiff(double a, double b) {
  double d = std::remainder(a - b, 2.0 * std::numbers::pi);
  if (d <= -std::numbers::pi) d += 2.0 * std::numbers::pi;
  return d;
}

std::string FfmpegConvert(const std::filesystem::path& in, const std::string& args,
                          const std::filesystem::path& out) {
  const auto r =
      headwarp::testing::RunCommand("ffmpeg -nostdin -hide_banner -v error -y -i '" + in.string() +
                                    "' " + args + " '" + out.string() + "'");
  if (r.exit_code == 0 && std::filesystem::exists(out)) return "";
  return "ffmpeg failed (" + std::to_string(r.exit_code) + "): " + r.output;
}

}  // namespace headwarp::media::testing
