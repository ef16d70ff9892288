// Class-weighted multinomial logistic regression, the discriminative state-selection model of
// the template model (TrainingOptions::state_selector "logistic").
//
//   p_w(k | x) = softmax_k(b_k + w_k . z(x)),  z(x) = (x - mean) / sd  (training moments),
//
// class 0 is the reference (b_0 = 0, w_0 = 0), so the parameters are identified. Fitting
// minimises the weighted negative log-likelihood
//   - sum_i c_{y_i} log p_w(y_i | x_i) + l2 / 2 sum_{k >= 1} |w_k|^2 + kInterceptRidge / 2 |b|^2
// by Newton's method with a backtracking line search (the loss is convex; the Hessian is
// positive definite thanks to the ridge terms). With balanced class weights
// c_k = n / (K_present n_k) every class carries the same total weight, so p_w(k | x) is the
// posterior under equal class proportions: argmax_k p_w(k | x) is the balanced-accuracy
// decision, and the posterior under the training proportions pi_k is
// p(k | x) ∝ p_w(k | x) pi_k. The tiny intercept ridge keeps the fit finite for a class with
// no samples. Deterministic: no random starts.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/status.h"

namespace headwarp::model {

struct LogisticOptions {
  double l2 = 1.0;              // ridge on the standardised slopes (in units of samples)
  bool balance_classes = true;  // c_k = n / (K_present n_k); false: every sample weight 1
  int max_iterations = 100;
  double tolerance = 1e-10;  // stop when the Newton decrement^2 / 2 falls below this
};

inline constexpr double kInterceptRidge = 1e-4;

class LogisticRegression {
 public:
  LogisticRegression() = default;

  // x: one row per sample; y in [0, num_classes). Needs at least one sample and
  // num_classes >= 2.
  static Result<LogisticRegression> Fit(const Eigen::MatrixXd& x, const std::vector<int>& y,
                                        int num_classes, const LogisticOptions& options);
  // From saved parameters: coefficients is num_classes x (1 + dims), row 0 all zero,
  // column 0 the intercepts. sd entries must be > 0.
  static Result<LogisticRegression> Create(Eigen::VectorXd mean, Eigen::VectorXd sd,
                                           Eigen::MatrixXd coefficients);

  // log p_w(k | x) for every class (normalised).
  Eigen::VectorXd LogPosterior(const Eigen::VectorXd& x) const;

  int dims() const { return static_cast<int>(mean_.size()); }
  int num_classes() const { return static_cast<int>(coefficients_.rows()); }
  const Eigen::VectorXd& feature_mean() const { return mean_; }
  const Eigen::VectorXd& feature_sd() const { return sd_; }
  const Eigen::MatrixXd& coefficients() const { return coefficients_; }
  int iterations() const { return iterations_; }  // Newton steps of the fit (0 when loaded)

 private:
  Eigen::VectorXd mean_, sd_;
  Eigen::MatrixXd coefficients_;
  int iterations_ = 0;
};

}  // namespace headwarp::model
