#include "synth/gmm/map_adapt.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/random.h"

namespace headwarp::gmm {
namespace {

Eigen::VectorXd Vec2(double a, double b) {
  Eigen::VectorXd v(2);
  v << a, b;
  return v;
}
Eigen::MatrixXd Mat2(double a, double b, double c) {
  Eigen::MatrixXd m(2, 2);
  m << a, b, b, c;
  return m;
}

Gmm OneGaussian() {
  auto g = Gmm::Create({1.0}, {Vec2(0.0, 0.0)}, {Mat2(1.0, 0.2, 0.5)});
  EXPECT_TRUE(g.ok());
  return *g;
}

Gmm TwoGaussians() {
  auto g = Gmm::Create({0.6, 0.4}, {Vec2(-5.0, 0.0), Vec2(5.0, 1.0)},
                       {Mat2(1.0, 0.1, 0.7), Mat2(0.8, -0.2, 1.2)});
  EXPECT_TRUE(g.ok());
  return *g;
}

// A sample far from the prior: N(mean (2, -1), some covariance).
Eigen::MatrixXd Sample(int n, uint64_t seed, double shift_x = 2.0) {
  Rng rng(seed);
  Eigen::MatrixXd x(n, 2);
  for (int i = 0; i < n; ++i) {
    const double a = rng.Normal(), b = rng.Normal();
    x(i, 0) = shift_x + 0.7 * a;
    x(i, 1) = -1.0 + 0.3 * a + 0.4 * b;
  }
  return x;
}

Eigen::VectorXd SampleMean(const Eigen::MatrixXd& x) { return x.colwise().mean().transpose(); }
Eigen::MatrixXd SampleCov(const Eigen::MatrixXd& x) {
  const Eigen::MatrixXd c = x.rowwise() - SampleMean(x).transpose();
  return c.transpose() * c / static_cast<double>(x.rows());
}

TEST(MapAdaptTest, RelevanceZeroGivesTheSampleMaximumLikelihoodEstimate) {
  const Eigen::MatrixXd x = Sample(200, 3);
  MapAdaptOptions o;
  o.relevance_factor = 0.0;
  o.adapt_covariances = true;
  o.adapt_weights = true;
  auto g = MapAdapt(OneGaussian(), x, o);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_LT((g->means()[0] - SampleMean(x)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((g->covariances()[0] - SampleCov(x)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_DOUBLE_EQ(g->weights()[0], 1.0);
}

TEST(MapAdaptTest, InfiniteRelevanceKeepsThePriorBitForBit) {
  const Gmm prior = TwoGaussians();
  MapAdaptOptions o;
  o.relevance_factor = kInfiniteRelevance;
  o.adapt_covariances = true;
  o.adapt_weights = true;
  MapAdaptReport rep;
  auto g = MapAdapt(prior, Sample(100, 4), o, &rep);
  ASSERT_TRUE(g.ok());
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(g->weights()[k], prior.weights()[k]);
    EXPECT_TRUE(g->means()[k] == prior.means()[k]);
    EXPECT_TRUE(g->covariances()[k] == prior.covariances()[k]);
    EXPECT_EQ(rep.alpha[k], 0.0);
  }
  EXPECT_NEAR(rep.soft_counts[0] + rep.soft_counts[1], 100.0, 1e-9);
}

TEST(MapAdaptTest, MeansOnlyOneComponentIsTheCountWeightedAverage) {
  const Eigen::MatrixXd x = Sample(40, 5);
  const Gmm prior = OneGaussian();
  for (double r : {1.0, 16.0, 160.0}) {
    MapAdaptOptions o;
    o.relevance_factor = r;
    auto g = MapAdapt(prior, x, o);
    ASSERT_TRUE(g.ok());
    const Eigen::VectorXd expect = (40.0 * SampleMean(x) + r * prior.means()[0]) / (40.0 + r);
    EXPECT_LT((g->means()[0] - expect).cwiseAbs().maxCoeff(), 1e-12) << "r " << r;
    EXPECT_TRUE(g->covariances()[0] == prior.covariances()[0]);  // not adapted
  }
}

TEST(MapAdaptTest, CovarianceIsTheAlphaBlendOfSecondMoments) {
  // One component, alpha = N / (N + r): Sigma' = alpha S + (1 - alpha) Sigma0 +
  // alpha (1 - alpha) (xbar - mu0)(xbar - mu0)^T (expanding the header's formula).
  const Eigen::MatrixXd x = Sample(50, 6);
  const Gmm prior = OneGaussian();
  MapAdaptOptions o;
  o.relevance_factor = 25.0;
  o.adapt_covariances = true;
  auto g = MapAdapt(prior, x, o);
  ASSERT_TRUE(g.ok());
  const double alpha = 50.0 / 75.0;
  const Eigen::VectorXd dm = SampleMean(x) - prior.means()[0];
  const Eigen::MatrixXd expect = alpha * SampleCov(x) + (1 - alpha) * prior.covariances()[0] +
                                 alpha * (1 - alpha) * dm * dm.transpose();
  EXPECT_LT((g->covariances()[0] - expect).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MapAdaptTest, EachComponentMovesByTheShareOfTheSampleItExplains) {
  // The sample sits around x = 5: the second component explains all of it and moves, the
  // first (at x = -5) keeps its mean; with weights adapted the second gains weight (Reynolds'
  // rule: by the blend, not all of it).
  const Eigen::MatrixXd x = Sample(300, 7, 5.0);
  MapAdaptOptions o;
  o.relevance_factor = 16.0;
  o.adapt_weights = true;
  MapAdaptReport rep;
  const Gmm prior = TwoGaussians();
  auto g = MapAdapt(prior, x, o, &rep);
  ASSERT_TRUE(g.ok());
  EXPECT_LT(rep.soft_counts[0], 1e-6);
  EXPECT_NEAR(rep.alpha[1], 300.0 / 316.0, 1e-6);
  EXPECT_LT((g->means()[0] - prior.means()[0]).norm(), 1e-6);
  EXPECT_NEAR(g->means()[1][1], (300.0 * SampleMean(x)[1] + 16.0 * 1.0) / 316.0, 1e-6);
  // w'_k ∝ alpha_k n_k / N + (1 - alpha_k) w_k: the unused first component keeps its 0.6,
  // the second gets about 0.97, then both are renormalised.
  const double a1 = rep.alpha[1], a0 = rep.alpha[0];
  const double u1 = a1 * rep.soft_counts[1] / 300.0 + (1 - a1) * 0.4;
  const double u0 = a0 * rep.soft_counts[0] / 300.0 + (1 - a0) * 0.6;
  EXPECT_NEAR(g->weights()[1], u1 / (u0 + u1), 1e-12);
  EXPECT_GT(g->weights()[1], prior.weights()[1] + 0.2);
  EXPECT_NEAR(g->weights()[0] + g->weights()[1], 1.0, 1e-12);
}

TEST(MapAdaptTest, RelevanceZeroIteratedIsEmOnTheSample) {
  // r = 0 with weights and covariances: each pass is one EM step, so the sample's
  // log-likelihood never decreases over passes.
  const Eigen::MatrixXd x = Sample(300, 8, 0.0);
  double last = -1e300;
  for (int iterations : {1, 2, 5, 20}) {
    MapAdaptOptions o;
    o.relevance_factor = 0.0;
    o.adapt_covariances = true;
    o.adapt_weights = true;
    o.iterations = iterations;
    auto g = MapAdapt(TwoGaussians(), x, o);
    ASSERT_TRUE(g.ok());
    const double ll = g->MeanLogDensity(x);
    EXPECT_GE(ll, last - 1e-12) << iterations;
    last = ll;
  }
}

TEST(MapAdaptTest, EmptySampleAndBadArguments) {
  const Gmm prior = TwoGaussians();
  auto same = MapAdapt(prior, Eigen::MatrixXd(0, 2), MapAdaptOptions{});
  ASSERT_TRUE(same.ok());
  EXPECT_TRUE(same->means()[1] == prior.means()[1]);
  MapAdaptOptions neg;
  neg.relevance_factor = -1;
  EXPECT_FALSE(MapAdapt(prior, Sample(5, 1), neg).ok());
  EXPECT_FALSE(MapAdapt(prior, Eigen::MatrixXd::Zero(4, 3), MapAdaptOptions{}).ok());
  Eigen::MatrixXd bad = Sample(5, 1);
  bad(2, 1) = std::nan("");
  EXPECT_FALSE(MapAdapt(prior, bad, MapAdaptOptions{}).ok());
  MapAdaptOptions zero_it;
  zero_it.iterations = 0;
  EXPECT_FALSE(MapAdapt(prior, Sample(5, 1), zero_it).ok());
}

}  // namespace
}  // namespace headwarp::gmm
