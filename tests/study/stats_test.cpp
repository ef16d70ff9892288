#include "study/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/random.h"

namespace headwarp::study {
namespace {

// Exact values from rational arithmetic (Python fractions: sum of C(n, i) / 2^n), to 16+ digits.
TEST(BinomialTest, TwoSidedPValuesMatchExactRationals) {
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(8, 10), 0.109375);         // 2 * 56 / 1024
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(2, 10), 0.109375);         // symmetric
  EXPECT_DOUBLE_EQ(BinomialTwoSidedP(0, 14), 0.0001220703125);  // 2 / 2^14
  EXPECT_NEAR(BinomialTwoSidedP(61, 100), 0.03520020021770481595, 1e-15);
  EXPECT_NEAR(BinomialTwoSidedP(60, 100), 0.05688793364098079167, 1e-15);
  EXPECT_NEAR(BinomialTwoSidedP(35, 50), 0.006600447966810918388, 1e-16);
  EXPECT_NEAR(BinomialTwoSidedP(120, 200), 0.005685155996750305121, 1e-15);
  EXPECT_EQ(BinomialTwoSidedP(5, 10), 1.0);
  EXPECT_EQ(BinomialTwoSidedP(0, 0), 1.0);
  // docs/references.md §5.3: with 100 judgements, 61 wins are needed for significance at .05.
  EXPECT_LT(BinomialTwoSidedP(61, 100), 0.05);
  EXPECT_GT(BinomialTwoSidedP(60, 100), 0.05);
}

// Every k for n <= 60 against integer arithmetic: C(n, i) from Pascal's triangle in uint64.
TEST(BinomialTest, AgreesWithIntegerArithmeticUpToSixty) {
  std::vector<std::vector<uint64_t>> c(61);
  for (int n = 0; n <= 60; ++n) {
    c[n].assign(n + 1, 1);
    for (int i = 1; i < n; ++i) c[n][i] = c[n - 1][i - 1] + c[n - 1][i];
  }
  for (int n = 1; n <= 60; ++n) {
    for (int k = 0; k <= n; ++k) {
      const int lo = std::min(k, n - k);
      long double expected = 1.0L;
      if (2 * lo != n) {
        uint64_t tail = 0;
        for (int i = 0; i <= lo; ++i) tail += c[n][i];
        expected = std::min(1.0L, 2.0L * static_cast<long double>(tail) / std::ldexp(1.0L, n));
      }
      const double got = BinomialTwoSidedP(k, n);
      EXPECT_NEAR(got, static_cast<double>(expected),
                  1e-13 * static_cast<double>(expected) + 1e-300)
          << "k=" << k << " n=" << n;
    }
  }
}

TEST(BinomialTest, AsymmetricNullSumsOutcomesNoMoreLikely) {
  // Exact: sum of P(X=i) <= P(X=6) for X ~ Bin(10, 0.3) = 0.0755965123 (rational, exact).
  EXPECT_NEAR(BinomialTwoSidedP(6, 10, 0.3), 0.0755965123, 1e-12);
  EXPECT_NEAR(BinomialPmf(3, 10, 0.3), 0.266827932, 1e-14);  // 120 * 0.3^3 * 0.7^7, exact
}

TEST(WilsonTest, MatchesTheClosedFormToManyDigits) {
  // Computed with 40-digit decimal arithmetic from Wilson's formula.
  const Interval a = WilsonInterval(8, 10);
  EXPECT_NEAR(a.lo, 0.49016247153664174005, 1e-15);
  EXPECT_NEAR(a.hi, 0.94331784854562473724, 1e-15);
  const Interval b = WilsonInterval(61, 100);
  EXPECT_NEAR(b.lo, 0.51203017045840732635, 1e-15);
  EXPECT_NEAR(b.hi, 0.69983125993605582490, 1e-15);
  const Interval c = WilsonInterval(0, 14);
  EXPECT_EQ(c.lo, 0.0);
  EXPECT_NEAR(c.hi, 0.21531080273763580150, 1e-15);
  const Interval d = WilsonInterval(1, 1);
  EXPECT_NEAR(d.lo, 0.20654931437723742736, 1e-15);
  EXPECT_EQ(d.hi, 1.0);
  const Interval e = WilsonInterval(0, 0);
  EXPECT_EQ(e.lo, 0.0);
  EXPECT_EQ(e.hi, 1.0);
}

// With expected (non-random) counts n_ij * π_i / (π_i + π_j) the MLE is π itself.
TEST(BradleyTerryTest, RecoversStrengthsFromExpectedCounts) {
  const std::vector<double> pi = {4.0, 2.0, 1.0, 0.5};
  std::vector<std::vector<double>> wins(4, std::vector<double>(4, 0.0));
  for (size_t i = 0; i < 4; ++i) {
    for (size_t j = 0; j < 4; ++j) {
      if (i != j) wins[i][j] = 100.0 * pi[i] / (pi[i] + pi[j]);
    }
  }
  const BradleyTerryFit fit = BradleyTerry(wins);
  ASSERT_TRUE(fit.converged);
  EXPECT_FALSE(fit.regularised);
  // Geometric mean of pi is 4^(1/4) * 2^(1/4) * 1 * 0.5^(1/4) = sqrt(2).
  for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(fit.strength[i], pi[i] / std::sqrt(2.0), 1e-8) << i;
  double sum = 0;
  for (const double v : fit.log_strength) sum += v;
  EXPECT_NEAR(sum, 0.0, 1e-12);
}

TEST(BradleyTerryTest, SimulatedComparisonsAndSeparation) {
  const std::vector<double> pi = {3.0, 1.0, 1.0 / 3.0};
  std::vector<std::vector<double>> wins(3, std::vector<double>(3, 0.0));
  SplitMixRng rng(5);
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = i + 1; j < 3; ++j) {
      for (int t = 0; t < 4000; ++t) {
        if (rng.Uniform() < pi[i] / (pi[i] + pi[j])) {
          wins[i][j] += 1;
        } else {
          wins[j][i] += 1;
        }
      }
    }
  }
  const BradleyTerryFit fit = BradleyTerry(wins);
  EXPECT_NEAR(fit.log_strength[0], std::log(3.0), 0.08);
  EXPECT_NEAR(fit.log_strength[1], 0.0, 0.08);
  EXPECT_NEAR(fit.log_strength[2], -std::log(3.0), 0.08);
  // A system that never loses has no finite MLE: the fit regularises and stays finite.
  const BradleyTerryFit sep = BradleyTerry({{0, 5, 5}, {0, 0, 3}, {0, 2, 0}});
  EXPECT_TRUE(sep.regularised);
  EXPECT_TRUE(std::isfinite(sep.log_strength[0]));
  EXPECT_GT(sep.log_strength[0], sep.log_strength[1]);
}

}  // namespace
}  // namespace headwarp::study
