#include "synth/gmm/gmm.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace headwarp::gmm {
namespace {

Eigen::MatrixXd Mat2(double a, double b, double c, double d) {
  Eigen::MatrixXd m(2, 2);
  m << a, b, c, d;
  return m;
}
Eigen::VectorXd Vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<int>(v.size()));
  int i = 0;
  for (double e : v) x[i++] = e;
  return x;
}

Gmm KnownMixture() {
  auto g =
      Gmm::Create({0.5, 0.3, 0.2}, {Vec({0, 0}), Vec({6, 1}), Vec({-2, 7})},
                  {Mat2(1.0, 0.3, 0.3, 0.5), Mat2(0.4, -0.2, -0.2, 1.5), Mat2(2.0, 0.0, 0.0, 0.3)});
  EXPECT_TRUE(g.ok()) << g.status().ToString();
  return *g;
}

Eigen::MatrixXd Draw(const Gmm& g, int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::MatrixXd data(n, g.dims());
  for (int i = 0; i < n; ++i) data.row(i) = g.Sample(rng).transpose();
  return data;
}

double GaussianLogPdf(const Eigen::VectorXd& x, const Eigen::VectorXd& mu,
                      const Eigen::MatrixXd& s) {
  const Eigen::VectorXd d = x - mu;
  return -0.5 * (x.size() * std::log(2 * std::numbers::pi) + std::log(s.determinant()) +
                 d.dot(s.inverse() * d));
}

TEST(GmmTest, LogDensityMatchesDirectFormula) {
  const Gmm g = KnownMixture();
  const Eigen::VectorXd x = Vec({1.0, 2.0});
  double p = 0;
  for (int k = 0; k < 3; ++k) {
    p += g.weights()[k] * std::exp(GaussianLogPdf(x, g.means()[k], g.covariances()[k]));
  }
  EXPECT_NEAR(g.LogDensity(x), std::log(p), 1e-10);
}

TEST(GmmTest, CreateKeepsWeightsThatSumToOneAndRenormalisesOthers) {
  // Three weights as EM wrote them into a model file: their double sum is 1 - 1 ulp, and
  // dividing by it would change them in the last bit (a reloaded model would differ).
  const std::vector<double> w = {0.4006719046649407, 0.5300604790004215, 0.06926761633463765};
  const std::vector<Eigen::VectorXd> mu(3, Eigen::VectorXd::Zero(1));
  const std::vector<Eigen::MatrixXd> cov(3, Eigen::MatrixXd::Identity(1, 1));
  auto kept = Gmm::Create(w, mu, cov);
  ASSERT_TRUE(kept.ok());
  EXPECT_EQ(kept->weights(), w);
  auto scaled = Gmm::Create({2.0, 6.0, 2.0}, mu, cov);
  ASSERT_TRUE(scaled.ok());
  EXPECT_EQ(scaled->weights(), (std::vector<double>{0.2, 0.6, 0.2}));
}

TEST(GmmTest, GradientMatchesFiniteDifferences) {
  const Gmm g = KnownMixture();
  for (const Eigen::VectorXd& x : {Vec({1.0, 2.0}), Vec({5.0, 0.0}), Vec({-1.0, 6.0})}) {
    Eigen::VectorXd grad;
    g.LogDensity(x, &grad);
    for (int j = 0; j < 2; ++j) {
      const double h = 1e-6;
      Eigen::VectorXd xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      EXPECT_NEAR(grad[j], (g.LogDensity(xp) - g.LogDensity(xm)) / (2 * h), 1e-5);
    }
  }
}

TEST(GmmTest, RecoversKnownThreeComponentMixture) {
  const Gmm truth = KnownMixture();
  const Eigen::MatrixXd data = Draw(truth, 6000, 11);
  GmmFitOptions opt;
  opt.num_components = 3;
  opt.seed = 3;
  auto fit = FitGmm(data, opt);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  // Match components by nearest mean.
  for (int k = 0; k < 3; ++k) {
    int best = 0;
    double best_d = 1e300;
    for (int j = 0; j < 3; ++j) {
      const double d = (fit->means()[j] - truth.means()[k]).norm();
      if (d < best_d) {
        best_d = d;
        best = j;
      }
    }
    // Tolerances: a few standard errors for n*w samples.
    EXPECT_LT(best_d, 0.1) << "component " << k;
    EXPECT_NEAR(fit->weights()[best], truth.weights()[k], 0.02) << "component " << k;
    EXPECT_LT((fit->covariances()[best] - truth.covariances()[k]).cwiseAbs().maxCoeff(), 0.15)
        << "component " << k;
  }
  // Held-out likelihood close to the truth's.
  const Eigen::MatrixXd test = Draw(truth, 3000, 12);
  EXPECT_NEAR(fit->MeanLogDensity(test), truth.MeanLogDensity(test), 0.02);
}

TEST(GmmTest, EmObjectiveNeverDecreases) {
  const Eigen::MatrixXd data = Draw(KnownMixture(), 1500, 5);
  for (int k : {1, 2, 3, 5}) {
    GmmFitOptions opt;
    opt.num_components = k;
    opt.tolerance = 1e-12;
    opt.max_iterations = 100;
    GmmFitReport rep;
    auto fit = FitGmmDetailed(data, opt, &rep);
    ASSERT_TRUE(fit.ok());
    ASSERT_GE(rep.objective_trace.size(), 2u);
    for (size_t i = 1; i < rep.objective_trace.size(); ++i) {
      EXPECT_GE(rep.objective_trace[i],
                rep.objective_trace[i - 1] - 1e-9 * std::abs(rep.objective_trace[i - 1]))
          << "k=" << k << " iteration " << i;
    }
    EXPECT_TRUE(std::isfinite(rep.log_likelihood));
  }
}

TEST(GmmTest, ConditionalOfOneGaussianIsClosedForm) {
  Eigen::MatrixXd s(3, 3);
  s << 2.0, 0.6, -0.4, 0.6, 1.0, 0.2, -0.4, 0.2, 0.5;
  const Eigen::VectorXd mu = Vec({1.0, -2.0, 0.5});
  auto g = Gmm::Create({1.0}, {mu}, {s});
  ASSERT_TRUE(g.ok());
  const Eigen::VectorXd given = Vec({0.3});
  const Gmm c = g->Conditional({2}, given);
  ASSERT_EQ(c.dims(), 2);
  ASSERT_EQ(c.num_components(), 1);
  // Hand-worked: mu_f + s_f2 / s_22 * (x - mu_2), S_ff - s_f2 s_2f / s_22.
  const double dx = 0.3 - 0.5;
  EXPECT_NEAR(c.means()[0][0], 1.0 + (-0.4 / 0.5) * dx, 1e-12);
  EXPECT_NEAR(c.means()[0][1], -2.0 + (0.2 / 0.5) * dx, 1e-12);
  EXPECT_NEAR(c.covariances()[0](0, 0), 2.0 - 0.4 * 0.4 / 0.5, 1e-12);
  EXPECT_NEAR(c.covariances()[0](0, 1), 0.6 - (-0.4 * 0.2) / 0.5, 1e-12);
  EXPECT_NEAR(c.covariances()[0](1, 1), 1.0 - 0.2 * 0.2 / 0.5, 1e-12);
}

TEST(GmmTest, ConditionalMixtureWeightsFollowMarginal) {
  const Gmm g = KnownMixture();
  const Eigen::VectorXd given = Vec({6.2});
  const Gmm c = g.Conditional({0}, given);
  const Gmm m = g.Marginal({0});
  // p(k | x0) = w_k N(x0; mu_k0, s_k00) / p(x0).
  for (int k = 0; k < 3; ++k) {
    const double lk = std::log(g.weights()[k]) +
                      GaussianLogPdf(given, Vec({g.means()[k][0]}),
                                     Eigen::MatrixXd::Constant(1, 1, g.covariances()[k](0, 0)));
    EXPECT_NEAR(c.weights()[k], std::exp(lk - m.LogDensity(given)), 1e-10);
  }
  // And p(x1 | x0) = p(x0, x1) / p(x0) at a few points.
  for (double x1 : {-1.0, 0.5, 2.0}) {
    EXPECT_NEAR(c.LogDensity(Vec({x1})), g.LogDensity(Vec({6.2, x1})) - m.LogDensity(given), 1e-10);
  }
}

TEST(GmmTest, MarginalReordersDimensions) {
  const Gmm g = KnownMixture();
  const Gmm m = g.Marginal({1, 0});
  EXPECT_EQ(m.means()[1][0], g.means()[1][1]);
  EXPECT_EQ(m.covariances()[2](0, 0), g.covariances()[2](1, 1));
  EXPECT_NEAR(m.LogDensity(Vec({2.0, 1.0})), g.LogDensity(Vec({1.0, 2.0})), 1e-12);
}

TEST(GmmTest, SampleMomentsMatch) {
  const Gmm g = KnownMixture();
  const Eigen::MatrixXd data = Draw(g, 100000, 21);
  const Eigen::VectorXd mean = data.colwise().mean().transpose();
  const Eigen::VectorXd true_mean = g.Mean();
  EXPECT_LT((mean - true_mean).cwiseAbs().maxCoeff(), 0.03);
  Eigen::MatrixXd true_cov = Eigen::MatrixXd::Zero(2, 2);
  for (int k = 0; k < 3; ++k) {
    const Eigen::VectorXd d = g.means()[k] - true_mean;
    true_cov += g.weights()[k] * (g.covariances()[k] + d * d.transpose());
  }
  const Eigen::MatrixXd c = data.rowwise() - mean.transpose();
  const Eigen::MatrixXd cov = c.transpose() * c / data.rows();
  EXPECT_LT((cov - true_cov).cwiseAbs().maxCoeff(), 0.12);
}

TEST(GmmTest, DegenerateInputsStayFinite) {
  GmmFitOptions opt;
  opt.num_components = 3;
  // All duplicates.
  Eigen::MatrixXd dup = Eigen::MatrixXd::Constant(20, 2, 1.5);
  // Fewer points than dimensions.
  Eigen::MatrixXd few(2, 5);
  few << 1, 2, 3, 4, 5, 2, 1, 0, 3, 3;
  // A constant dimension.
  Eigen::MatrixXd constant_dim = Draw(KnownMixture(), 300, 2);
  constant_dim.col(1).setConstant(4.0);
  // One point.
  Eigen::MatrixXd one(1, 3);
  one << 0.1, 0.2, 0.3;
  for (const Eigen::MatrixXd* data : {&dup, &few, &constant_dim, &one}) {
    auto fit = FitGmm(*data, opt);
    ASSERT_TRUE(fit.ok()) << fit.status().ToString();
    for (int k = 0; k < fit->num_components(); ++k) {
      EXPECT_TRUE(fit->means()[k].allFinite());
      EXPECT_TRUE(fit->covariances()[k].allFinite());
      Eigen::LLT<Eigen::MatrixXd> llt(fit->covariances()[k]);
      EXPECT_EQ(llt.info(), Eigen::Success);
    }
    EXPECT_TRUE(std::isfinite(fit->LogDensity(data->row(0).transpose())));
    Rng rng(1);
    EXPECT_TRUE(fit->Sample(rng).allFinite());
    const Gmm c = fit->Conditional({0}, Eigen::VectorXd::Constant(1, 100.0));
    EXPECT_TRUE(std::isfinite(c.LogDensity(c.Mean())));
  }
}

TEST(GmmTest, FitIsDeterministicForASeed) {
  const Eigen::MatrixXd data = Draw(KnownMixture(), 800, 4);
  GmmFitOptions opt;
  opt.num_components = 3;
  opt.seed = 99;
  auto a = FitGmm(data, opt);
  auto b = FitGmm(data, opt);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a->means()[k], b->means()[k]);
    EXPECT_EQ(a->covariances()[k], b->covariances()[k]);
  }
}

TEST(GmmTest, CreateRejectsBadParameters) {
  EXPECT_FALSE(Gmm::Create({}, {}, {}).ok());
  EXPECT_FALSE(Gmm::Create({1.0}, {Vec({0, 0})}, {Mat2(1, 2, 2, 1)}).ok());      // indefinite
  EXPECT_FALSE(Gmm::Create({1.0}, {Vec({0, 0})}, {Mat2(1, 0.5, 0.1, 1)}).ok());  // asymmetric
  EXPECT_FALSE(Gmm::Create({-1.0}, {Vec({0, 0})}, {Mat2(1, 0, 0, 1)}).ok());
  EXPECT_FALSE(Gmm::Create({1.0}, {Vec({NAN, 0})}, {Mat2(1, 0, 0, 1)}).ok());
  EXPECT_FALSE(Gmm::Create({1.0}, {Vec({0})}, {Mat2(1, 0, 0, 1)}).ok());  // sizes
  auto ok =
      Gmm::Create({2.0, 2.0}, {Vec({0, 0}), Vec({1, 1})}, {Mat2(1, 0, 0, 1), Mat2(1, 0, 0, 1)});
  ASSERT_TRUE(ok.ok());
  EXPECT_DOUBLE_EQ(ok->weights()[0], 0.5);
}

TEST(GmmTest, FitRejectsBadData) {
  GmmFitOptions opt;
  EXPECT_FALSE(FitGmm(Eigen::MatrixXd(0, 2), opt).ok());
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(5, 2);
  bad(2, 1) = INFINITY;
  EXPECT_FALSE(FitGmm(bad, opt).ok());
  opt.num_components = 0;
  EXPECT_FALSE(FitGmm(Eigen::MatrixXd::Zero(5, 2), opt).ok());
}

}  // namespace
}  // namespace headwarp::gmm

namespace headwarp::gmm {
namespace {

TEST(GmmConditionerTest, AgreesWithConditional) {
  Eigen::MatrixXd s(3, 3);
  s << 2.0, 0.6, -0.4, 0.6, 1.0, 0.2, -0.4, 0.2, 0.5;
  Eigen::MatrixXd s2 = 0.5 * s;
  s2(0, 0) = 3.0;
  Eigen::VectorXd m1(3), m2(3);
  m1 << 1.0, -2.0, 0.5;
  m2 << -1.0, 0.0, 2.5;
  auto g = Gmm::Create({0.4, 0.6}, {m1, m2}, {s, s2});
  ASSERT_TRUE(g.ok());
  const GmmConditioner cond(*g, {2, 0});
  Eigen::VectorXd given(2);
  given << 1.2, 0.1;
  const Gmm c = g->Conditional({2, 0}, given);
  ASSERT_EQ(cond.free_dims(), 1);
  const Eigen::VectorXd w = cond.Weights(given);
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(w[k], c.weights()[k], 1e-12);
  EXPECT_NEAR(cond.Mean(given)[0], c.Mean()[0], 1e-12);
  EXPECT_NEAR(cond.MarginalLogDensity(given), g->Marginal({2, 0}).LogDensity(given), 1e-12);
  // Sample moments of the conditioner match the conditional's.
  Rng rng(3);
  double sum = 0, sum2 = 0;
  const int n = 50000;
  for (int i = 0; i < n; ++i) {
    const double x = cond.Sample(given, rng)[0];
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  double var_true = 0;
  for (int k = 0; k < 2; ++k) {
    const double d = c.means()[k][0] - c.Mean()[0];
    var_true += c.weights()[k] * (c.covariances()[k](0, 0) + d * d);
  }
  EXPECT_NEAR(mean, c.Mean()[0], 0.03);
  EXPECT_NEAR(sum2 / n - mean * mean, var_true, 0.05 * var_true);
}

}  // namespace
}  // namespace headwarp::gmm
