#include "synth/gmm/map_adapt.h"

#include <cmath>
#include <string>

namespace headwarp::gmm {

Result<Gmm> MapAdapt(const Gmm& prior, const Eigen::MatrixXd& sample,
                     const MapAdaptOptions& options, MapAdaptReport* report) {
  if (prior.empty()) return InvalidInput("", "MAP adaptation of an empty mixture");
  if (!(options.relevance_factor >= 0)) {
    return InvalidInput("", "relevance factor must be >= 0 (or infinite), got " +
                                std::to_string(options.relevance_factor));
  }
  if (options.iterations < 1) return InvalidInput("", "MAP adaptation needs iterations >= 1");
  if (!(options.covariance_floor_relative >= 0)) {
    return InvalidInput("", "covariance floor must be >= 0");
  }
  const int k_count = prior.num_components();
  const int d = prior.dims();
  if (sample.rows() > 0 && sample.cols() != d) {
    return InvalidInput("", "adaptation sample has " + std::to_string(sample.cols()) +
                                " columns, the mixture " + std::to_string(d) + " dimensions");
  }
  if (!sample.allFinite()) return InvalidInput("", "adaptation sample has non-finite values");
  MapAdaptReport rep;
  rep.soft_counts.assign(static_cast<size_t>(k_count), 0.0);
  rep.alpha.assign(static_cast<size_t>(k_count), 0.0);
  if (sample.rows() == 0) {
    if (report != nullptr) *report = rep;
    return prior;
  }
  const bool infinite = std::isinf(options.relevance_factor);
  const double n_total = static_cast<double>(sample.rows());
  Gmm current = prior;
  for (int it = 0; it < options.iterations; ++it) {
    std::vector<double> n(static_cast<size_t>(k_count), 0.0);
    std::vector<Eigen::VectorXd> s1(static_cast<size_t>(k_count), Eigen::VectorXd::Zero(d));
    std::vector<Eigen::MatrixXd> s2(static_cast<size_t>(k_count), Eigen::MatrixXd::Zero(d, d));
    for (int i = 0; i < sample.rows(); ++i) {
      const Eigen::VectorXd x = sample.row(i).transpose();
      const Eigen::VectorXd g = current.Responsibilities(x);
      for (int k = 0; k < k_count; ++k) {
        const auto ku = static_cast<size_t>(k);
        n[ku] += g[k];
        s1[ku] += g[k] * x;
        if (options.adapt_covariances) s2[ku] += g[k] * (x * x.transpose());
      }
    }
    std::vector<double> w = prior.weights();
    std::vector<Eigen::VectorXd> mu = prior.means();
    std::vector<Eigen::MatrixXd> cov = prior.covariances();
    for (int k = 0; k < k_count; ++k) {
      const auto ku = static_cast<size_t>(k);
      const double nk = n[ku];
      // alpha = n / (n + r); r = +inf or no responsibility at all keeps the prior exactly.
      const double alpha = (infinite || !(nk > 0)) ? 0.0 : nk / (nk + options.relevance_factor);
      rep.soft_counts[ku] = nk;
      rep.alpha[ku] = alpha;
      if (alpha == 0.0) continue;
      const Eigen::VectorXd ex = s1[ku] / nk;
      const Eigen::VectorXd& mu0 = prior.means()[ku];
      if (options.adapt_means) mu[ku] = alpha * ex + (1.0 - alpha) * mu0;
      if (options.adapt_covariances) {
        const Eigen::MatrixXd& c0 = prior.covariances()[ku];
        Eigen::MatrixXd c = alpha * (s2[ku] / nk) + (1.0 - alpha) * (c0 + mu0 * mu0.transpose()) -
                            mu[ku] * mu[ku].transpose();
        c = 0.5 * (c + c.transpose());
        c.diagonal() += options.covariance_floor_relative * c0.diagonal();
        cov[ku] = c;
      }
      if (options.adapt_weights) {
        w[ku] = alpha * nk / n_total + (1.0 - alpha) * prior.weights()[ku];
      }
    }
    auto next = Gmm::Create(std::move(w), std::move(mu), std::move(cov), "MAP-adapted mixture");
    if (!next.ok()) {
      return next.status().WithContext("MAP adaptation (relevance factor " +
                                       std::to_string(options.relevance_factor) + ")");
    }
    current = std::move(*next);
  }
  if (report != nullptr) *report = rep;
  return current;
}

}  // namespace headwarp::gmm
