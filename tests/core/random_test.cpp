#include "core/random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace headwarp {
namespace {

// The pinned values are those of the synthesis' and the study kit's former generators: model
// files, curves and study plans keep their bytes only while these hold.

TEST(RandomTest, EnginesMatchTheirReferences) {
  // The standard fixes the 10000th output of a default-seeded mt19937_64.
  Rng r(5489u);
  uint64_t v = 0;
  for (int i = 0; i < 10000; ++i) v = r.Next();
  EXPECT_EQ(v, 9981545732273789042ull);
  // SplitMix64 reference output for seed 0 (Vigna's splitmix64.c): first value.
  SplitMixRng s(0);
  EXPECT_EQ(s.Next(), 0xE220A8397B1DCDAFull);
}

TEST(RandomTest, DeriveSeedIsPinned) {
  EXPECT_EQ(DeriveSeed(1, 5), 0xC34D0BFF90150280ull);
  EXPECT_EQ(DeriveSeed(12345, 1000), 0xBB4169AF320BC1D8ull);
  EXPECT_EQ(DeriveSeed(1, "order/P01"), 0xD49838D423CF266Aull);
  EXPECT_EQ(DeriveSeed(99, "synth/st0/3"), 0xA22619131D0D8BE1ull);
  EXPECT_NE(DeriveSeed(1, 0), DeriveSeed(1, 1));
  EXPECT_NE(DeriveSeed(1, 0), DeriveSeed(2, 0));
  EXPECT_NE(DeriveSeed(1, "order/P01"), DeriveSeed(1, "order/P02"));
}

TEST(RandomTest, VariatesArePinned) {
  Rng u(5);
  EXPECT_EQ(u.Uniform(), 0.67306490397142793);
  Rng n(3);
  EXPECT_EQ(n.Normal(), 0.26237728426876022);
  EXPECT_EQ(n.Normal(), -1.3583482608519826);
  EXPECT_EQ(n.Normal(), 1.0289597266904575);
  Rng c(11);
  Eigen::VectorXd w(3);
  w << 0.2, 0.5, 0.3;
  std::vector<int> ks;
  for (int i = 0; i < 10; ++i) ks.push_back(c.Categorical(w));
  EXPECT_EQ(ks, (std::vector<int>{0, 2, 1, 1, 0, 1, 2, 1, 1, 2}));
  SplitMixRng b(7);
  EXPECT_EQ(b.Below(1000), 487u);
  EXPECT_EQ(b.Below(1000), 804u);
  EXPECT_EQ(b.Below(1000), 346u);
  SplitMixRng sh(42);
  std::vector<int> order = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  sh.Shuffle(order);
  EXPECT_EQ(order, (std::vector<int>{0, 9, 5, 8, 6, 4, 7, 2, 1, 3}));
}

TEST(RandomTest, SameSeedSameSequence) {
  Rng a(123), b(123), c(124);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.Normal();
    EXPECT_EQ(x, b.Normal());
    if (x != c.Normal()) differs = true;
  }
  EXPECT_TRUE(differs);
}

TEST(RandomTest, UniformAndNormalMoments) {
  Rng r(7);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0, sn4 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = r.Normal();
    sn += z;
    sn2 += z * z;
    sn4 += z * z * z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
  EXPECT_NEAR(sn4 / n, 3.0, 0.06);
}

TEST(RandomTest, CategoricalAndBelowFrequencies) {
  Rng r(9);
  Eigen::VectorXd w(4);
  w << 0.1, 0.0, 0.6, 0.3;
  int counts[4] = {0, 0, 0, 0};
  const int n = 100000;
  for (int i = 0; i < n; ++i) ++counts[r.Categorical(w)];
  EXPECT_EQ(counts[1], 0);
  EXPECT_NEAR(counts[0] / double(n), 0.1, 0.005);
  EXPECT_NEAR(counts[2] / double(n), 0.6, 0.006);
  EXPECT_NEAR(counts[3] / double(n), 0.3, 0.006);
  std::vector<int> thirds(3, 0);
  SplitMixRng s(7);
  for (int i = 0; i < 30000; ++i) ++thirds[s.Below(3)];
  for (const int k : thirds) EXPECT_NEAR(k, 10000, 400);
}

}  // namespace
}  // namespace headwarp
