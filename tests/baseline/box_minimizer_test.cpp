#include "synth/baseline/box_minimizer.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace headwarp::baseline {
namespace {

using V3 = Eigen::Vector3d;

// -log N(x; mu, S) up to a constant, with its gradient.
struct NegLogGaussian {
  V3 mu;
  Eigen::Matrix3d precision;
  double operator()(const V3& x, V3* g) const {
    const V3 e = x - mu;
    *g = precision * e;
    return 0.5 * e.dot(precision * e);
  }
};

NegLogGaussian MakeGaussian() {
  Eigen::Matrix3d a;
  a << 1.0, 0.4, -0.3, 0.0, 0.7, 0.5, 0.2, -0.1, 0.3;
  const Eigen::Matrix3d cov = a * a.transpose() + 0.01 * Eigen::Matrix3d::Identity();
  return {V3(0.3, -0.2, 0.1), cov.inverse()};
}

TEST(BoxMinimizerTest, ReachesTheGaussianMaximumInsideTheBox) {
  const NegLogGaussian f = MakeGaussian();
  const V3 lo = V3::Constant(-1.0), hi = V3::Constant(1.0);
  for (const V3& x0 : {V3(0, 0, 0), V3(-0.9, 0.9, -0.9), V3(1, 1, 1)}) {
    const BoxResult<3> r = MinimizeBox<3>(f, x0, lo, hi);
    EXPECT_TRUE(r.converged);
    EXPECT_LT((r.x - f.mu).cwiseAbs().maxCoeff(), 1e-7) << r.x.transpose();
    EXPECT_LT(r.iterations, 30);
  }
}

TEST(BoxMinimizerTest, ActiveBoundGivesTheConditionalMean) {
  // Upper bound on x0 below mu0: the constrained maximum of a Gaussian puts x0 on the bound
  // and the free coordinates at their conditional mean given x0 = bound (closed form).
  const NegLogGaussian f = MakeGaussian();
  const Eigen::Matrix3d cov = f.precision.inverse();
  const double bound = 0.0;  // mu0 = 0.3
  const V3 lo = V3::Constant(-1.0), hi(bound, 1.0, 1.0);
  const Eigen::Vector2d cond =
      f.mu.tail<2>() + cov.block<2, 1>(1, 0) * ((bound - f.mu[0]) / cov(0, 0));
  const V3 expected(bound, cond[0], cond[1]);
  // KKT: the gradient of f at the expected point pushes x0 out through the upper bound.
  V3 g;
  f(expected, &g);
  ASSERT_LT(g[0], 0.0);
  ASSERT_NEAR(g[1], 0.0, 1e-12);
  const BoxResult<3> r = MinimizeBox<3>(f, V3(-0.5, 0.5, 0.5), lo, hi);
  EXPECT_TRUE(r.converged);
  EXPECT_LT((r.x - expected).cwiseAbs().maxCoeff(), 1e-7) << r.x.transpose();
}

TEST(BoxMinimizerTest, RosenbrockInABox) {
  auto f = [](const Eigen::Vector2d& x, Eigen::Vector2d* g) {
    const double a = 1.0 - x[0], b = x[1] - x[0] * x[0];
    (*g)[0] = -2.0 * a - 400.0 * x[0] * b;
    (*g)[1] = 200.0 * b;
    return a * a + 100.0 * b * b;
  };
  BoxMinimizerOptions opt;
  opt.max_iterations = 500;
  const BoxResult<2> r = MinimizeBox<2>(f, Eigen::Vector2d(-1.2, 1.0), Eigen::Vector2d(-2, -2),
                                        Eigen::Vector2d(2, 2), opt);
  EXPECT_LT((r.x - Eigen::Vector2d(1, 1)).norm(), 1e-4) << r.x.transpose();
  // With x1 <= 0.25 the optimum is on the bound: minimise (1-x)^2 + 100 (0.25 - x^2)^2 over
  // x, whose minimiser 0.5 < x < 0.6 satisfies the stationarity condition checked here.
  const BoxResult<2> c = MinimizeBox<2>(f, Eigen::Vector2d(0, 0), Eigen::Vector2d(-2, -2),
                                        Eigen::Vector2d(2, 0.25), opt);
  EXPECT_DOUBLE_EQ(c.x[1], 0.25);
  const double x = c.x[0];
  EXPECT_NEAR(-2.0 * (1 - x) - 400.0 * x * (0.25 - x * x), 0.0, 1e-5);
}

TEST(BoxMinimizerTest, StartOutsideTheBoxIsClamped) {
  const NegLogGaussian f = MakeGaussian();
  const BoxResult<3> r = MinimizeBox<3>(f, V3(5, -5, 5), V3::Constant(-1.0), V3::Constant(1.0));
  EXPECT_LT((r.x - f.mu).cwiseAbs().maxCoeff(), 1e-7);
}

}  // namespace
}  // namespace headwarp::baseline
