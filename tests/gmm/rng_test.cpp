#include "synth/gmm/rng.h"

#include <gtest/gtest.h>

#include <cmath>

namespace headwarp::gmm {
namespace {

TEST(RngTest, SameSeedSameSequence) {
  Rng a(123), b(123), c(124);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.Normal();
    EXPECT_EQ(x, b.Normal());
    if (x != c.Normal()) differs = true;
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, KnownMt19937Output) {
  // The standard fixes the 10000th output of a default-seeded mt19937_64.
  Rng r(5489u);
  uint64_t v = 0;
  for (int i = 0; i < 10000; ++i) v = r.NextU64();
  EXPECT_EQ(v, 9981545732273789042ull);
}

TEST(RngTest, UniformAndNormalMoments) {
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

TEST(RngTest, CategoricalFrequencies) {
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
}

TEST(RngTest, DeriveSeedDistinctStreams) {
  EXPECT_NE(Rng::DeriveSeed(1, 0), Rng::DeriveSeed(1, 1));
  EXPECT_NE(Rng::DeriveSeed(1, 0), Rng::DeriveSeed(2, 0));
  EXPECT_EQ(Rng::DeriveSeed(1, 5), Rng::DeriveSeed(1, 5));
}

}  // namespace
}  // namespace headwarp::gmm
