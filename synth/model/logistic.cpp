#include "synth/model/logistic.h"

#include <cmath>
#include <string>

#include <Eigen/Cholesky>

#include "core/check.h"

namespace headwarp::model {
namespace {

// Row-wise log-softmax of the logits.
Eigen::MatrixXd LogSoftmaxRows(const Eigen::MatrixXd& eta) {
  Eigen::MatrixXd out(eta.rows(), eta.cols());
  for (int i = 0; i < eta.rows(); ++i) {
    const double mx = eta.row(i).maxCoeff();
    const double lse = mx + std::log((eta.row(i).array() - mx).exp().sum());
    out.row(i) = eta.row(i).array() - lse;
  }
  return out;
}

}  // namespace

Result<LogisticRegression> LogisticRegression::Fit(const Eigen::MatrixXd& x,
                                                   const std::vector<int>& y, int num_classes,
                                                   const LogisticOptions& options) {
  const int n = static_cast<int>(x.rows());
  const int d = static_cast<int>(x.cols());
  if (n == 0) return InvalidInput("", "logistic regression needs at least one sample");
  if (static_cast<int>(y.size()) != n) {
    return InvalidInput("", "logistic regression: " + std::to_string(y.size()) + " labels for " +
                                std::to_string(n) + " samples");
  }
  if (num_classes < 2) return InvalidInput("", "logistic regression needs >= 2 classes");
  if (!(options.l2 > 0) || options.max_iterations < 1) {
    return InvalidInput("", "logistic regression needs l2 > 0 and max_iterations >= 1");
  }
  if (!x.allFinite()) return InvalidInput("", "logistic regression: non-finite features");
  std::vector<double> class_count(num_classes, 0.0);
  for (int label : y) {
    if (label < 0 || label >= num_classes) {
      return InvalidInput("", "logistic regression: label " + std::to_string(label) +
                                  " outside [0, " + std::to_string(num_classes) + ")");
    }
    class_count[label] += 1;
  }
  int present = 0;
  for (double c : class_count) present += c > 0 ? 1 : 0;

  LogisticRegression m;
  m.mean_ = x.colwise().mean().transpose();
  m.sd_ = Eigen::VectorXd::Ones(d);
  for (int j = 0; j < d; ++j) {
    const double var = (x.col(j).array() - m.mean_[j]).square().mean();
    if (var > 1e-18) m.sd_[j] = std::sqrt(var);
  }
  const int p = d + 1;  // intercept + slopes
  Eigen::MatrixXd z(n, p);
  z.col(0).setOnes();
  for (int j = 0; j < d; ++j) z.col(j + 1) = (x.col(j).array() - m.mean_[j]) / m.sd_[j];
  Eigen::VectorXd c(n);
  for (int i = 0; i < n; ++i) {
    c[i] = options.balance_classes ? n / (present * class_count[y[i]]) : 1.0;
  }
  Eigen::MatrixXd onehot = Eigen::MatrixXd::Zero(n, num_classes);
  for (int i = 0; i < n; ++i) onehot(i, y[i]) = 1.0;
  Eigen::VectorXd ridge = Eigen::VectorXd::Constant(p, options.l2);
  ridge[0] = kInterceptRidge;

  const int k1 = num_classes - 1;
  const int np = k1 * p;
  // theta: block k (0-based over classes 1..K-1) holds class k+1's intercept and slopes.
  auto coefficients_of = [&](const Eigen::VectorXd& theta) {
    Eigen::MatrixXd w = Eigen::MatrixXd::Zero(num_classes, p);
    for (int k = 0; k < k1; ++k) w.row(k + 1) = theta.segment(k * p, p).transpose();
    return w;
  };
  auto loss_of = [&](const Eigen::VectorXd& theta, Eigen::MatrixXd* log_prob) {
    const Eigen::MatrixXd lp = LogSoftmaxRows(z * coefficients_of(theta).transpose());
    double loss = -(c.array() * (lp.array() * onehot.array()).rowwise().sum()).sum();
    for (int k = 0; k < k1; ++k) {
      loss += 0.5 * (ridge.array() * theta.segment(k * p, p).array().square()).sum();
    }
    if (log_prob != nullptr) *log_prob = lp;
    return loss;
  };

  Eigen::VectorXd theta = Eigen::VectorXd::Zero(np);
  Eigen::MatrixXd lp;
  double loss = loss_of(theta, &lp);
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    const Eigen::MatrixXd prob = lp.array().exp();
    Eigen::VectorXd grad(np);
    Eigen::MatrixXd hess(np, np);
    for (int k = 0; k < k1; ++k) {
      const Eigen::VectorXd r = c.array() * (prob.col(k + 1) - onehot.col(k + 1)).array();
      grad.segment(k * p, p) =
          z.transpose() * r + (ridge.array() * theta.segment(k * p, p).array()).matrix();
      for (int l = 0; l <= k; ++l) {
        Eigen::VectorXd h = -(c.array() * prob.col(k + 1).array() * prob.col(l + 1).array());
        if (k == l) h += (c.array() * prob.col(k + 1).array()).matrix();
        Eigen::MatrixXd block = z.transpose() * h.asDiagonal() * z;
        if (k == l) block.diagonal() += ridge;
        hess.block(k * p, l * p, p, p) = block;
        if (l != k) hess.block(l * p, k * p, p, p) = block.transpose();
      }
    }
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(hess);
    if (ldlt.info() != Eigen::Success) {
      return Internal("logistic regression: the Hessian is not positive definite");
    }
    const Eigen::VectorXd step = -ldlt.solve(grad);
    const double slope = grad.dot(step);  // -(Newton decrement)^2
    if (!(slope < 0) || -0.5 * slope < options.tolerance) break;
    double t = 1.0;
    Eigen::MatrixXd lp_new;
    double loss_new = loss_of(theta + t * step, &lp_new);
    for (int halving = 0; halving < 60 && !(loss_new <= loss + 0.25 * t * slope); ++halving) {
      t *= 0.5;
      loss_new = loss_of(theta + t * step, &lp_new);
    }
    if (!(loss_new <= loss)) break;  // no descent left at machine precision
    theta += t * step;
    loss = loss_new;
    lp = std::move(lp_new);
  }
  m.coefficients_ = coefficients_of(theta);
  m.iterations_ = it;
  if (!m.coefficients_.allFinite()) {
    return Internal("logistic regression diverged (non-finite coefficients)");
  }
  return m;
}

Result<LogisticRegression> LogisticRegression::Create(Eigen::VectorXd mean, Eigen::VectorXd sd,
                                                      Eigen::MatrixXd coefficients) {
  const int d = static_cast<int>(mean.size());
  if (sd.size() != d || coefficients.cols() != d + 1 || coefficients.rows() < 2) {
    return InvalidInput("", "logistic regression: feature_mean has " + std::to_string(d) +
                                " entries, feature_sd " + std::to_string(sd.size()) +
                                ", coefficients " + std::to_string(coefficients.rows()) + "x" +
                                std::to_string(coefficients.cols()) +
                                " (expected >= 2 rows of 1 + dims)");
  }
  if (!mean.allFinite() || !sd.allFinite() || !coefficients.allFinite()) {
    return InvalidInput("", "logistic regression: non-finite parameters");
  }
  if (!(sd.minCoeff() > 0)) return InvalidInput("", "logistic regression: feature_sd <= 0");
  if (coefficients.row(0).cwiseAbs().maxCoeff() != 0.0) {
    return InvalidInput("", "logistic regression: the reference class (row 0) must be all zero");
  }
  LogisticRegression m;
  m.mean_ = std::move(mean);
  m.sd_ = std::move(sd);
  m.coefficients_ = std::move(coefficients);
  return m;
}

Eigen::VectorXd LogisticRegression::LogPosterior(const Eigen::VectorXd& x) const {
  HW_CHECK_EQ(x.size(), mean_.size());
  const int d = dims();
  Eigen::VectorXd zx(d + 1);
  zx[0] = 1.0;
  zx.tail(d) = (x - mean_).cwiseQuotient(sd_);
  const Eigen::VectorXd eta = coefficients_ * zx;
  const double mx = eta.maxCoeff();
  const double lse = mx + std::log((eta.array() - mx).exp().sum());
  return eta.array() - lse;
}

}  // namespace headwarp::model
