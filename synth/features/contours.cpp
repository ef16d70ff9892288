#include "synth/features/contours.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/check.h"

namespace headwarp::features {

double LogEnergy(std::span<const float> frame) {
  HW_CHECK(!frame.empty());
  double sum = 0.0;
  for (float v : frame) sum += static_cast<double>(v) * v;
  return std::log(std::max(sum / static_cast<double>(frame.size()), kLogEnergyFloorPower));
}

double Loudness(std::span<const float> frame, std::span<const double> hamming, double hamming_sum) {
  HW_CHECK_EQ(frame.size(), hamming.size());
  double sum = 0.0;
  for (size_t i = 0; i < frame.size(); ++i) {
    sum += hamming[i] * static_cast<double>(frame[i]) * frame[i];
  }
  return std::pow(sum / hamming_sum / kLoudnessReferencePower, 0.3);
}

std::vector<double> HammingWindow(int length) {
  HW_CHECK_GE(length, 2);
  std::vector<double> w(static_cast<size_t>(length));
  for (int n = 0; n < length; ++n) {
    w[static_cast<size_t>(n)] = 0.54 - 0.46 * std::cos(2.0 * std::numbers::pi * n / (length - 1));
  }
  return w;
}

std::vector<double> HtkDelta(std::span<const double> c, int window) {
  HW_CHECK_GE(window, 1);
  const int64_t n = static_cast<int64_t>(c.size());
  std::vector<double> d(c.size(), 0.0);
  double denom = 0.0;
  for (int k = 1; k <= window; ++k) denom += 2.0 * k * k;
  auto at = [&](int64_t i) { return c[static_cast<size_t>(std::clamp<int64_t>(i, 0, n - 1))]; };
  for (int64_t t = 0; t < n; ++t) {
    double num = 0.0;
    for (int k = 1; k <= window; ++k) num += k * (at(t + k) - at(t - k));
    d[static_cast<size_t>(t)] = num / denom;
  }
  return d;
}

std::vector<double> MovingAverage(std::span<const double> c, int frames) {
  HW_CHECK(frames >= 1 && frames % 2 == 1) << "moving average over " << frames << " frames";
  const int64_t n = static_cast<int64_t>(c.size());
  const int64_t h = frames / 2;
  std::vector<double> prefix(c.size() + 1, 0.0);
  for (int64_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + c[i];
  std::vector<double> out(c.size());
  for (int64_t i = 0; i < n; ++i) {
    const int64_t lo = std::max<int64_t>(0, i - h);
    const int64_t hi = std::min<int64_t>(n, i + h + 1);
    out[i] = (prefix[hi] - prefix[lo]) / static_cast<double>(hi - lo);
  }
  return out;
}

std::vector<double> MovingAverageNonZero(std::span<const double> c, int frames) {
  HW_CHECK(frames >= 1 && frames % 2 == 1) << "moving average over " << frames << " frames";
  const int64_t n = static_cast<int64_t>(c.size());
  const int64_t h = frames / 2;
  std::vector<double> out(c.size(), 0.0);
  for (int64_t i = 0; i < n; ++i) {
    if (c[i] == 0.0) continue;
    double sum = 0.0;
    int count = 0;
    for (int64_t j = std::max<int64_t>(0, i - h); j <= std::min<int64_t>(n - 1, i + h); ++j) {
      if (c[j] != 0.0) {
        sum += c[j];
        ++count;
      }
    }
    out[i] = sum / count;
  }
  return out;
}

bool InterpolateLogF0(std::span<const double> f0_hz, double fallback_f0_hz,
                      std::vector<double>* log_f0) {
  const int64_t n = static_cast<int64_t>(f0_hz.size());
  log_f0->assign(f0_hz.size(), std::log(fallback_f0_hz));
  int64_t prev = -1;
  for (int64_t i = 0; i < n; ++i) {
    if (f0_hz[i] <= 0.0) continue;
    const double v = std::log(f0_hz[i]);
    (*log_f0)[i] = v;
    if (prev < 0) {
      for (int64_t j = 0; j < i; ++j) (*log_f0)[j] = v;  // hold the first voiced value
    } else {
      const double a = (*log_f0)[prev];
      for (int64_t j = prev + 1; j < i; ++j) {
        const double u = static_cast<double>(j - prev) / static_cast<double>(i - prev);
        (*log_f0)[j] = a + u * (v - a);
      }
    }
    prev = i;
  }
  if (prev < 0) return false;
  for (int64_t j = prev + 1; j < n; ++j) (*log_f0)[j] = (*log_f0)[prev];  // hold the last
  return true;
}

}  // namespace headwarp::features
