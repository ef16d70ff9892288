#include "synth/features/fft.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

namespace headwarp::features {
namespace {

TEST(FftTest, MatchesTheDefinitionAndInverts) {
  for (int n : {4, 8, 64, 512, 1024}) {
    std::mt19937 rng(n);
    std::normal_distribution<double> gauss;
    std::vector<double> x(n);
    for (double& v : x) v = gauss(rng);
    RealFft fft(n);
    std::vector<std::complex<double>> spec(fft.num_bins());
    fft.Forward(x, spec);
    for (int k = 0; k <= n / 2; k += std::max(1, n / 16)) {
      std::complex<double> direct = 0.0;
      for (int t = 0; t < n; ++t) {
        direct += x[t] * std::polar(1.0, -2.0 * std::numbers::pi * k * t / n);
      }
      EXPECT_NEAR(std::abs(spec[k] - direct), 0.0, 1e-9 * n) << "n=" << n << " k=" << k;
    }
    std::vector<double> back(n);
    fft.Inverse(spec, back);
    for (int t = 0; t < n; ++t) EXPECT_NEAR(back[t], x[t], 1e-12) << "n=" << n;
  }
}

TEST(FftTest, PowerSpectrumGivesCircularAutocorrelation) {
  const int n = 64;
  std::vector<double> x(n, 0.0);
  x[3] = 1.0;
  x[10] = 2.0;
  RealFft fft(n);
  std::vector<std::complex<double>> spec(fft.num_bins());
  fft.Forward(x, spec);
  for (auto& s : spec) s = std::norm(s);
  std::vector<double> r(n);
  fft.Inverse(spec, r);
  EXPECT_NEAR(r[0], 5.0, 1e-12);
  EXPECT_NEAR(r[7], 2.0, 1e-12);
  EXPECT_NEAR(r[n - 7], 2.0, 1e-12);
  EXPECT_NEAR(r[1], 0.0, 1e-12);
}

}  // namespace
}  // namespace headwarp::features
