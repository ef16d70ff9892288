// MAP adaptation of a Gaussian mixture to a small sample (Gauvain & Lee 1994; the relevance-
// factor form of Reynolds, Quatieri & Dunn 2000): the prior mixture's parameters move towards
// the sample's sufficient statistics, each component in proportion to how much of the sample
// it explains.
//
// Stages of MapAdapt, in order (one pass per iteration; iteration i uses the responsibilities
// of the mixture adapted in pass i - 1, the first those of the prior):
//   1. responsibilities gamma_ik = p(k | x_i) under the current mixture;
//   2. per component the soft count n_k = sum_i gamma_ik and the sample moments
//      E_k[x] = sum_i gamma_ik x_i / n_k,  E_k[x x^T] = sum_i gamma_ik x_i x_i^T / n_k;
//   3. the adaptation coefficient alpha_k = n_k / (n_k + r), r the relevance factor
//      (a pseudo-count: how many samples the prior is worth);
//   4. always against the PRIOR's parameters (w_k, mu_k, Sigma_k):
//        mean        mu'_k    = alpha_k E_k[x] + (1 - alpha_k) mu_k
//        covariance  Sigma'_k = alpha_k E_k[x x^T] + (1 - alpha_k)(Sigma_k + mu_k mu_k^T)
//                               - mu'_k mu'_k^T     (else Sigma_k is kept)
//        weight      w'_k ∝ alpha_k n_k / N + (1 - alpha_k) w_k   (else w_k is kept)
//      each part only when its options flag is set (means only is the usual choice for a
//      small sample: a covariance needs many more samples than a mean).
// Limits, worked out by hand in tests/gmm/map_adapt_test.cpp: r = 0 gives the sample's
// maximum-likelihood statistics (for one component exactly the sample mean and the 1/N
// covariance; iterated, an EM step from the prior), r = +inf gives the prior unchanged, and
// for one component with means only mu' = (N xbar + r mu) / (N + r).
//
//   MapAdaptOptions o;  o.relevance_factor = 16;
//   HW_ASSIGN_OR_RETURN(Gmm adapted, MapAdapt(prior, sample_rows, o));
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "core/status.h"
#include "synth/gmm/gmm.h"

namespace headwarp::gmm {

struct MapAdaptOptions {
  // r in alpha_k = n_k / (n_k + r), in samples; >= 0, +infinity allowed (keeps the prior).
  double relevance_factor = 16.0;
  bool adapt_means = true;
  bool adapt_covariances = false;
  bool adapt_weights = false;
  int iterations = 1;  // passes of stages 1-4 (1: the classic one-step adaptation)
  // Added to each adapted covariance's diagonal, as a fraction of the prior component's
  // diagonal, so a component that explains few samples stays positive definite.
  double covariance_floor_relative = 0.0;
};

// Per component, what the last pass used (for the model file's adaptation record).
struct MapAdaptReport {
  std::vector<double> soft_counts;  // n_k
  std::vector<double> alpha;        // n_k / (n_k + r)
};

// Errors: an empty prior, a sample whose width is not prior.dims(), non-finite samples, a
// negative or NaN relevance factor, iterations < 1, an adapted covariance that is not
// positive definite. An empty sample returns the prior (every alpha 0).
Result<Gmm> MapAdapt(const Gmm& prior, const Eigen::MatrixXd& sample,
                     const MapAdaptOptions& options, MapAdaptReport* report = nullptr);

inline constexpr double kInfiniteRelevance = std::numeric_limits<double>::infinity();

}  // namespace headwarp::gmm
