#include "synth/motion/states.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace headwarp::motion {
namespace {

TEST(States, HadarBandsAndStateOf) {
  const StateThresholds h = HadarThresholds();
  EXPECT_DOUBLE_EQ(h.slow_medium_hz, 1.85);
  EXPECT_DOUBLE_EQ(h.medium_fast_hz, 3.65);
  EXPECT_EQ(StateOf(0.2, h), MotionState::kSlow);
  EXPECT_EQ(StateOf(1.8, h), MotionState::kSlow);
  EXPECT_EQ(StateOf(1.9, h), MotionState::kMedium);
  EXPECT_EQ(StateOf(3.6, h), MotionState::kMedium);
  EXPECT_EQ(StateOf(3.7, h), MotionState::kFast);
  EXPECT_EQ(StateOf(7.0, h), MotionState::kFast);
  EXPECT_EQ(MotionStateName(MotionState::kMedium), "medium");
  const auto counts = CountStates({0.5, 1.0, 2.0, 5.0, 6.0, 9.0}, h);
  EXPECT_EQ(counts[0], 2);
  EXPECT_EQ(counts[1], 1);
  EXPECT_EQ(counts[2], 3);
}

TEST(States, MixtureRecoversThreeClusters) {
  // Three log-normal clusters like Fig. 2: 0.7 Hz (many), 2.5 Hz, 5 Hz (few).
  std::mt19937 rng(3);
  std::vector<double> f;
  auto add = [&](double centre_hz, double sd, int n) {
    std::normal_distribution<double> d(std::log(centre_hz), sd);
    for (int i = 0; i < n; ++i) f.push_back(std::exp(d(rng)));
  };
  add(0.7, 0.25, 1500);
  add(2.5, 0.12, 300);
  add(5.0, 0.08, 150);
  auto mix = FitLogFrequencyMixture(f);
  ASSERT_TRUE(mix.ok()) << mix.status().ToString();
  EXPECT_NEAR(std::exp(mix->mean_log_hz[0]), 0.7, 0.05);
  EXPECT_NEAR(std::exp(mix->mean_log_hz[1]), 2.5, 0.15);
  EXPECT_NEAR(std::exp(mix->mean_log_hz[2]), 5.0, 0.25);
  EXPECT_NEAR(mix->weight[0], 1500.0 / 1950, 0.03);
  EXPECT_NEAR(mix->sd_log_hz[2], 0.08, 0.02);
  const StateThresholds t = ThresholdsFromMixture(*mix);
  // Boundaries lie between the clusters, where the densities cross.
  EXPECT_GT(t.slow_medium_hz, 1.2);
  EXPECT_LT(t.slow_medium_hz, 2.2);
  EXPECT_GT(t.medium_fast_hz, 3.0);
  EXPECT_LT(t.medium_fast_hz, 4.5);
  const auto counts = CountStates(f, t);
  EXPECT_NEAR(static_cast<double>(counts[0]), 1500, 40);
  EXPECT_NEAR(static_cast<double>(counts[2]), 150, 20);
  // Deterministic: the same input gives the same fit.
  auto again = FitStateThresholds(f);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->slow_medium_hz, t.slow_medium_hz);
  EXPECT_EQ(again->medium_fast_hz, t.medium_fast_hz);
}

TEST(States, ScalingFrequenciesScalesThresholds) {
  // Eq. 18's 1/(4d) is half of 1/(2d): EM on log frequency is shift-equivariant, so the
  // thresholds halve exactly (up to convergence).
  std::mt19937 rng(5);
  std::lognormal_distribution<double> a(std::log(0.8), 0.3), b(std::log(3.0), 0.2);
  std::vector<double> f, half;
  for (int i = 0; i < 500; ++i) f.push_back(a(rng));
  for (int i = 0; i < 200; ++i) f.push_back(b(rng));
  for (double v : f) half.push_back(v / 2);
  auto t1 = FitStateThresholds(f);
  auto t2 = FitStateThresholds(half);
  ASSERT_TRUE(t1.ok() && t2.ok());
  EXPECT_NEAR(t2->slow_medium_hz, t1->slow_medium_hz / 2, 1e-3);
  EXPECT_NEAR(t2->medium_fast_hz, t1->medium_fast_hz / 2, 1e-3);
}

TEST(States, QuantileStartIsStableUnderLeaveOneOut) {
  // Two overlapping log-normal groups: no clean three-cluster structure. Leaving out a tenth
  // of the data, the best of many starts (kGrid) jumps between optima (slow/medium threshold
  // 0.6 or 1.7-1.9 Hz on this sample); one run from fixed quantiles moves little.
  std::mt19937 rng(11);
  std::lognormal_distribution<double> a(std::log(0.9), 0.45), b(std::log(3.0), 0.35);
  std::vector<double> f;
  for (int i = 0; i < 1200; ++i) f.push_back(i % 3 == 0 ? b(rng) : a(rng));
  MixtureOptions quantiles;
  quantiles.start = MixtureStart::kQuantiles;
  auto all = FitStateThresholds(f, quantiles);
  ASSERT_TRUE(all.ok());
  EXPECT_LT(all->slow_medium_hz, all->medium_fast_hz);
  auto spread = [](const std::vector<double>& v) {
    return std::log(*std::max_element(v.begin(), v.end()) / *std::min_element(v.begin(), v.end()));
  };
  std::vector<double> q_low, g_low;
  for (int fold = 0; fold < 10; ++fold) {
    std::vector<double> part;
    for (size_t i = 0; i < f.size(); ++i) {
      if (static_cast<int>(i % 10) != fold) part.push_back(f[i]);
    }
    auto t = FitStateThresholds(part, quantiles);
    auto tg = FitStateThresholds(part, MixtureOptions());
    ASSERT_TRUE(t.ok() && tg.ok());
    EXPECT_NEAR(std::log(t->slow_medium_hz / all->slow_medium_hz), 0.0, 0.25) << fold;
    EXPECT_NEAR(std::log(t->medium_fast_hz / all->medium_fast_hz), 0.0, 0.25) << fold;
    q_low.push_back(t->slow_medium_hz);
    g_low.push_back(tg->slow_medium_hz);
    // Deterministic.
    auto again = FitStateThresholds(part, quantiles);
    EXPECT_EQ(again->slow_medium_hz, t->slow_medium_hz);
  }
  EXPECT_LT(spread(q_low), 0.35);
  EXPECT_GT(spread(g_low), 2 * spread(q_low));
}

TEST(States, TooFewFrequenciesIsAnError) {
  auto r = FitLogFrequencyMixture({1.0, 2.0, -1.0, 0.0, NAN});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("needs >= 6"), std::string::npos) << r.status().ToString();
}

}  // namespace
}  // namespace headwarp::motion
