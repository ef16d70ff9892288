#include "synth/model/logistic.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "core/random.h"

namespace headwarp::model {
namespace {

// Samples of a known 3-class softmax model on 2-D inputs x ~ N(mean, diag(sd^2)).
struct Softmax {
  // eta_k = b_k + w_k . x; class 0 is the reference.
  Eigen::Matrix3d w;  // rows: classes; columns: intercept, x0, x1
  Eigen::Vector3d Posterior(const Eigen::Vector2d& x) const {
    Eigen::Vector3d eta = w.col(0) + w.rightCols(2) * x;
    eta = (eta.array() - eta.maxCoeff()).exp();
    return eta / eta.sum();
  }
};

void Draw(const Softmax& truth, int n, uint64_t seed, Eigen::MatrixXd* x, std::vector<int>* y) {
  Rng rng(seed);
  x->resize(n, 2);
  y->resize(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d xi(3.0 + 2.0 * rng.Normal(), -1.0 + 0.5 * rng.Normal());
    x->row(i) = xi.transpose();
    const Eigen::Vector3d p = truth.Posterior(xi);
    (*y)[i] = rng.Categorical(Eigen::VectorXd(p));
  }
}

Softmax KnownSoftmax() {
  Softmax t;
  t.w << 0, 0, 0,      // reference
      -2.0, 1.0, 0.5,  // class 1 grows with x0
      1.0, -0.8, 2.0;  // class 2 grows with x1, falls with x0
  return t;
}

TEST(LogisticRegressionTest, RecoversAKnownSoftmaxModel) {
  const Softmax truth = KnownSoftmax();
  Eigen::MatrixXd x;
  std::vector<int> y;
  Draw(truth, 20000, 3, &x, &y);
  LogisticOptions o;
  o.balance_classes = false;  // the plain maximum-likelihood fit recovers the truth
  o.l2 = 1e-3;
  auto m = LogisticRegression::Fit(x, y, 3, o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_LT(m->iterations(), o.max_iterations);
  // Posteriors everywhere in the input range, and the boundaries between classes, agree.
  double worst = 0;
  int disagree = 0, total = 0;
  for (double x0 = -1; x0 <= 7; x0 += 0.25) {
    for (double x1 = -2; x1 <= 0; x1 += 0.1) {
      const Eigen::Vector2d xi(x0, x1);
      const Eigen::Vector3d p = truth.Posterior(xi);
      const Eigen::VectorXd q = m->LogPosterior(xi).array().exp();
      worst = std::max(worst, (p - q).cwiseAbs().maxCoeff());
      int a = 0, b = 0;
      p.maxCoeff(&a);
      q.maxCoeff(&b);
      disagree += a != b ? 1 : 0;
      ++total;
    }
  }
  EXPECT_LT(worst, 0.06);
  EXPECT_LT(disagree, total / 20);  // only right at the boundaries
  // Raw-scale coefficients: w_raw = w_std / sd, b_raw = b_std - w_raw . mean.
  for (int k = 1; k < 3; ++k) {
    const Eigen::VectorXd w_raw =
        m->coefficients().row(k).tail(2).transpose().cwiseQuotient(m->feature_sd());
    const double b_raw = m->coefficients()(k, 0) - w_raw.dot(m->feature_mean());
    EXPECT_NEAR(w_raw[0], truth.w(k, 1), 0.08) << "class " << k;
    EXPECT_NEAR(w_raw[1], truth.w(k, 2), 0.25) << "class " << k;
    EXPECT_NEAR(b_raw, truth.w(k, 0), 0.4) << "class " << k;
  }
}

// Recall per class of argmax p_w on (x, y).
std::array<double, 3> Recalls(const LogisticRegression& m, const Eigen::MatrixXd& x,
                              const std::vector<int>& y) {
  std::array<double, 3> hit{}, count{};
  for (int i = 0; i < x.rows(); ++i) {
    int arg = 0;
    m.LogPosterior(x.row(i).transpose()).maxCoeff(&arg);
    count[y[i]] += 1;
    hit[y[i]] += arg == y[i] ? 1 : 0;
  }
  return {hit[0] / count[0], hit[1] / count[1], hit[2] / count[2]};
}

TEST(LogisticRegressionTest, ClassWeightsBalanceRecall) {
  // Overlapping 1-D Gaussian classes with proportions 80 / 15 / 5 %.
  Rng rng(11);
  const int n = 6000;
  Eigen::MatrixXd x(n, 1);
  std::vector<int> y(n);
  for (int i = 0; i < n; ++i) {
    const double r = rng.Uniform();
    y[i] = r < 0.8 ? 0 : (r < 0.95 ? 1 : 2);
    x(i, 0) = 1.0 * y[i] + rng.Normal();
  }
  LogisticOptions plain;
  plain.balance_classes = false;
  LogisticOptions balanced;
  auto mp = LogisticRegression::Fit(x, y, 3, plain);
  auto mb = LogisticRegression::Fit(x, y, 3, balanced);
  ASSERT_TRUE(mp.ok() && mb.ok());
  const auto rp = Recalls(*mp, x, y);
  const auto rb = Recalls(*mb, x, y);
  // Unweighted, the rare classes are seldom predicted (the middle one almost never);
  // weighted, every class is recalled (the Bayes decision under equal class proportions:
  // about 0.69 / 0.38 / 0.69 for unit-spaced unit-variance classes).
  EXPECT_LT(rp[1], 0.2);
  EXPECT_GT(rb[2], rp[2] + 0.2);
  const double bp = (rp[0] + rp[1] + rp[2]) / 3, bb = (rb[0] + rb[1] + rb[2]) / 3;
  EXPECT_GT(bb, bp + 0.1);
  for (int k = 0; k < 3; ++k) EXPECT_GT(rb[k], 0.3) << "class " << k;
  // At the optimum the intercepts' gradient vanishes: the class-weighted mean posterior of
  // each class equals its weighted share, 1/3 (up to the tiny intercept ridge).
  std::array<double, 3> count{};
  for (int label : y) count[label] += 1;
  Eigen::Vector3d mass = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double c = n / (3.0 * count[y[i]]);
    mass += c * mb->LogPosterior(x.row(i).transpose()).array().exp().matrix();
  }
  mass /= n;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(mass[k], 1.0 / 3.0, 1e-4) << "class " << k;
}

TEST(LogisticRegressionTest, AbsentClassStaysFiniteAndUnlikely) {
  Eigen::MatrixXd x(200, 1);
  std::vector<int> y(200);
  for (int i = 0; i < 200; ++i) {
    x(i, 0) = i / 100.0;
    y[i] = i < 100 ? 0 : 1;  // class 2 never occurs
  }
  auto m = LogisticRegression::Fit(x, y, 3, LogisticOptions());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(m->coefficients().allFinite());
  const Eigen::VectorXd p = m->LogPosterior(Eigen::VectorXd::Constant(1, 1.0)).array().exp();
  EXPECT_LT(p[2], 1e-3);
}

TEST(LogisticRegressionTest, RejectsBadInput) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(3, 2);
  EXPECT_FALSE(LogisticRegression::Fit(x, {0, 1}, 3, LogisticOptions()).ok());     // sizes
  EXPECT_FALSE(LogisticRegression::Fit(x, {0, 1, 3}, 3, LogisticOptions()).ok());  // label
  EXPECT_FALSE(LogisticRegression::Fit(x, {0, 0, 0}, 1, LogisticOptions()).ok());  // classes
  LogisticOptions bad;
  bad.l2 = 0;
  EXPECT_FALSE(LogisticRegression::Fit(x, {0, 1, 2}, 3, bad).ok());
  x(1, 1) = std::nan("");
  EXPECT_FALSE(LogisticRegression::Fit(x, {0, 1, 2}, 3, LogisticOptions()).ok());
  const Eigen::VectorXd mean = Eigen::VectorXd::Zero(2), sd = Eigen::VectorXd::Ones(2);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_TRUE(LogisticRegression::Create(mean, sd, c).ok());
  EXPECT_FALSE(LogisticRegression::Create(mean, sd, Eigen::MatrixXd::Zero(3, 2)).ok());
  EXPECT_FALSE(LogisticRegression::Create(mean, Eigen::VectorXd::Zero(2), c).ok());
  c(0, 1) = 1.0;  // the reference class must be zero
  EXPECT_FALSE(LogisticRegression::Create(mean, sd, c).ok());
}

}  // namespace
}  // namespace headwarp::model
