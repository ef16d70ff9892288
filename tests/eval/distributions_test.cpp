#include "synth/eval/distributions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace headwarp::eval {
namespace {

TEST(HistogramTest, CountsEdgesAndOutOfRange) {
  const std::vector<double> v = {-1.0, 0.0, 0.24, 0.25, 0.5, 0.99, 1.0, 1.5};
  const Histogram h = MakeHistogram(v, {.lo = 0.0, .hi = 1.0, .num_bins = 4});
  ASSERT_EQ(h.num_bins(), 4);
  EXPECT_EQ(h.counts, (std::vector<double>{2, 1, 1, 2}));  // 1.0 goes into the last bin
  EXPECT_EQ(h.below, 1);
  EXPECT_EQ(h.above, 1);
  EXPECT_DOUBLE_EQ(h.BinCenter(0), 0.125);
  double integral = 0.0;
  for (double d : h.Density()) integral += d * h.bin_width();
  EXPECT_NEAR(integral, 1.0, 1e-12);
  const std::vector<double> p = h.Probabilities();
  EXPECT_DOUBLE_EQ(p[0], 2.0 / 6.0);
}

TEST(QuantileTest, LinearInterpolationType7) {
  const std::vector<double> v = {4.0, 1.0, 3.0, 2.0};
  EXPECT_DOUBLE_EQ(Quantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 2.5);
  const std::vector<double> probs = {0.1, 0.9};
  const std::vector<double> q = Quantiles(v, probs);
  EXPECT_DOUBLE_EQ(q[0], 1.3);
  EXPECT_DOUBLE_EQ(q[1], 3.7);
  EXPECT_TRUE(std::isnan(Quantile(std::vector<double>{}, 0.5)));
}

TEST(SummaryTest, MomentsAndQuantiles) {
  const std::vector<double> v = {2, 4, 4, 4, 5, 5, 7, 9};
  const Summary s = Summarize(v);
  EXPECT_EQ(s.count, 8);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_DOUBLE_EQ(s.sd, 2.0);
  EXPECT_DOUBLE_EQ(s.min, 2.0);
  EXPECT_DOUBLE_EQ(s.max, 9.0);
  EXPECT_DOUBLE_EQ(s.p50, 4.5);
  EXPECT_TRUE(std::isnan(Summarize(std::vector<double>{}).mean));
}

TEST(WassersteinTest, HandWorkedValues) {
  EXPECT_DOUBLE_EQ(Wasserstein1(std::vector<double>{0.0, 1.0}, std::vector<double>{0.5}), 0.5);
  EXPECT_DOUBLE_EQ(Wasserstein1(std::vector<double>{0.0}, std::vector<double>{3.0}), 3.0);
  EXPECT_DOUBLE_EQ(Wasserstein1(std::vector<double>{1, 2, 3}, std::vector<double>{1, 2, 3}), 0.0);
  // Point mass at 0 vs uniform {0, 1, 2, 3}: mean distance 1.5.
  EXPECT_DOUBLE_EQ(Wasserstein1(std::vector<double>{0.0}, std::vector<double>{0, 1, 2, 3}), 1.5);
  EXPECT_TRUE(std::isnan(Wasserstein1(std::vector<double>{}, std::vector<double>{1.0})));
}

TEST(WassersteinTest, ShiftAndEqualSizeSortedFormula) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> a(500), b(500);
  for (double& x : a) x = normal(rng);
  for (double& x : b) x = 2.0 * normal(rng) + 0.3;
  // For equal sizes W1 = mean |a_(i) - b_(i)| over order statistics.
  std::vector<double> sa = a, sb = b;
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  double expected = 0.0;
  for (size_t i = 0; i < sa.size(); ++i) expected += std::abs(sa[i] - sb[i]);
  expected /= static_cast<double>(sa.size());
  EXPECT_NEAR(Wasserstein1(a, b), expected, 1e-12);
  EXPECT_NEAR(Wasserstein1(b, a), expected, 1e-12);
  std::vector<double> shifted = a;
  for (double& x : shifted) x += 0.7;
  EXPECT_NEAR(Wasserstein1(a, shifted), 0.7, 1e-12);
  // Different sizes: a duplicated is the same distribution as a.
  std::vector<double> twice = a;
  twice.insert(twice.end(), a.begin(), a.end());
  EXPECT_NEAR(Wasserstein1(a, twice), 0.0, 1e-12);
}

TEST(JensenShannonTest, HandWorkedValues) {
  const std::vector<double> p = {1.0, 0.0}, q = {0.5, 0.5}, r = {0.0, 1.0};
  EXPECT_DOUBLE_EQ(JensenShannon(p, p), 0.0);
  EXPECT_DOUBLE_EQ(JensenShannon(p, r), 1.0);
  // m = (0.75, 0.25): KL(p||m) = log2(4/3), KL(q||m) = 0.5 log2(2/3) + 0.5 log2(2).
  const double expected =
      0.5 * std::log2(4.0 / 3.0) + 0.5 * (0.5 * std::log2(2.0 / 3.0) + 0.5 * std::log2(2.0));
  EXPECT_NEAR(JensenShannon(p, q), expected, 1e-15);
  EXPECT_NEAR(JensenShannon(q, p), expected, 1e-15);
  // Unnormalised counts are normalised.
  EXPECT_NEAR(JensenShannon(std::vector<double>{10, 0}, std::vector<double>{3, 3}), expected,
              1e-15);
  EXPECT_TRUE(std::isnan(JensenShannon(std::vector<double>{0, 0}, q)));
}

TEST(JensenShannonTest, SamplesSeparateAndOverlap) {
  std::vector<double> a, b, c;
  for (int i = 0; i < 100; ++i) {
    a.push_back(i * 0.01);
    b.push_back(10.0 + i * 0.01);
    c.push_back(i * 0.01 + 0.005);
  }
  EXPECT_DOUBLE_EQ(JensenShannonSamples(a, b, 20), 1.0);
  EXPECT_LT(JensenShannonSamples(a, c, 20), 0.01);
  EXPECT_EQ(JensenShannonSamples(std::vector<double>{2.0}, std::vector<double>{2.0}), 0.0);
}

TEST(JensenShannonTest, QuantileBinsOfTheReference) {
  std::vector<double> ref;
  for (int i = 0; i < 100; ++i) ref.push_back(i);
  EXPECT_DOUBLE_EQ(JensenShannonQuantileBins(ref, ref, 4), 0.0);
  // Edges 24.75, 49.5, 74.25: reference (1/4 each) against everything in the top bin.
  std::vector<double> top;
  for (int i = 80; i < 100; ++i) top.push_back(i);
  const double expected = 0.5 * (0.75 * std::log2(0.25 / 0.125) + 0.25 * std::log2(0.25 / 0.625)) +
                          0.5 * std::log2(1.0 / 0.625);
  EXPECT_NEAR(JensenShannonQuantileBins(ref, top, 4), expected, 1e-12);
  // Unchanged by an increasing transform of both sets.
  std::vector<double> eref, etop;
  for (double v : ref) eref.push_back(std::exp(v / 10.0));
  for (double v : top) etop.push_back(std::exp(v / 10.0));
  EXPECT_NEAR(JensenShannonQuantileBins(eref, etop, 4), expected, 1e-12);
  // A sample on an edge (1.5 for {0, 1, 2, 3} and 2 bins) counts in the lower bin.
  const std::vector<double> four = {0, 1, 2, 3}, edge = {1.5};
  const std::vector<double> half = {0.5, 0.5}, low = {1.0, 0.0};
  EXPECT_NEAR(JensenShannonQuantileBins(four, edge, 2), JensenShannon(half, low), 1e-12);
  EXPECT_TRUE(std::isnan(JensenShannonQuantileBins(four, std::vector<double>{}, 2)));
}

}  // namespace
}  // namespace headwarp::eval
