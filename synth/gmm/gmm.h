// Full-covariance Gaussian mixture models: EM fitting, log-density with gradient,
// marginals, conditionals and sampling. Pure maths on Eigen; no I/O, no JSON.
//
// A Gmm over D dimensions is p(x) = sum_k w_k N(x; mu_k, Sigma_k). It is used by the
// template-warping model (paper Eq. 5-17: duration and amplitude models conditioned on the
// inputs, state selection by likelihood) and by the frame-wise baseline (Eq. 19, which needs
// the analytic gradient of log p).
//
// Fitting (FitGmm), stages in order:
//   1. per-dimension data variance -> covariance floor Psi = floor_relative * diag(var)
//      (a constant dimension gets a tiny absolute floor instead, so it never gives a singular
//      matrix);
//   2. per restart r: k-means++ seeding from Rng(DeriveSeed(seed, r)), a few Lloyd steps,
//      then EM with log-sum-exp responsibilities. The covariance update is the MAP update
//      under an (improper, nu = 0) inverse-Wishart prior with scale Psi * N / K:
//        Sigma_k = (S_k + Psi * N / K) / N_k,
//      so a component of typical size N/K gets about Psi added, a tiny component gets more,
//      and the penalised log-likelihood  L = sum_i log p(x_i) - 1/2 sum_k tr(Psi N/K Sigma_k^-1)
//      is exactly what EM increases (it never decreases; tests check this);
//   3. stop when the relative change of L falls below `tolerance`; keep the best restart.
//
//   GmmFitOptions opt;  opt.num_components = 3;  opt.seed = 7;
//   HW_ASSIGN_OR_RETURN(Gmm g, FitGmm(data /* rows = samples */, opt));
//   Gmm g_a_given_d = g.Conditional({0}, Eigen::VectorXd::Constant(1, 0.4));
//   Rng rng(1);  Eigen::VectorXd x = g_a_given_d.Sample(rng);
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/random.h"
#include "core/status.h"

namespace headwarp::gmm {

struct GmmFitOptions {
  int num_components = 1;
  int max_iterations = 300;
  double tolerance = 1e-7;  // relative change of the penalised log-likelihood per iteration
  int restarts = 3;         // independent k-means++ seedings; the best one is kept
  int kmeans_iterations = 10;
  uint64_t seed = 1;
  // Covariance floor as a fraction of each dimension's data variance (see the header comment).
  double covariance_floor_relative = 1e-3;
};

class Gmm {
 public:
  Gmm() = default;

  // Validates and builds a mixture: equal sizes, finite numbers, weights >= 0 with a positive
  // sum (renormalised to 1 unless they sum to 1 within 1e-12: then kept to the bit), covariances
  // symmetric (relative tolerance 1e-8, then symmetrised) and positive definite. `what` names the
  // source (a model file) in error messages.
  static Result<Gmm> Create(std::vector<double> weights, std::vector<Eigen::VectorXd> means,
                            std::vector<Eigen::MatrixXd> covariances,
                            std::string_view what = "GMM");

  int dims() const { return dims_; }
  int num_components() const { return static_cast<int>(weights_.size()); }
  bool empty() const { return weights_.empty(); }

  const std::vector<double>& weights() const { return weights_; }
  const std::vector<Eigen::VectorXd>& means() const { return means_; }
  const std::vector<Eigen::MatrixXd>& covariances() const { return covariances_; }

  // log p(x). With `gradient`, also d log p / dx (size dims()).
  double LogDensity(const Eigen::VectorXd& x, Eigen::VectorXd* gradient = nullptr) const;

  // Posterior component probabilities p(k | x), summing to 1.
  Eigen::VectorXd Responsibilities(const Eigen::VectorXd& x) const;

  // Mean of log p over the rows of `data`.
  double MeanLogDensity(const Eigen::MatrixXd& data) const;

  // The mixture mean sum_k w_k mu_k.
  Eigen::VectorXd Mean() const;

  // The mixture over `dims` only (each index in [0, dims()), no repeats; order kept).
  Gmm Marginal(const std::vector<int>& dims) const;

  // p(x_free | x_given = given): per component the conditional Gaussian
  //   mu_f + S_fg S_gg^-1 (given - mu_g),  S_ff - S_fg S_gg^-1 S_gf,
  // with weights w_k N(given; mu_g, S_gg) renormalised (log-sum-exp). The free dimensions are
  // the complement of `given_dims`, in increasing order. Given all dims is a check failure.
  Gmm Conditional(const std::vector<int>& given_dims, const Eigen::VectorXd& given) const;

  // One draw from the mixture.
  Eigen::VectorXd Sample(Rng& rng) const;

 private:
  void Precompute();

  int dims_ = 0;
  std::vector<double> weights_;
  std::vector<Eigen::VectorXd> means_;
  std::vector<Eigen::MatrixXd> covariances_;
  // Cached per component: lower Cholesky factor and log(w_k) - 1/2 (D log 2 pi + log det).
  std::vector<Eigen::MatrixXd> chol_;
  std::vector<double> log_weight_norm_;
};

// Conditioning on a fixed set of dimensions many times (the synthesis loop): the per-component
// gains S_fg S_gg^-1, conditional Cholesky factors and marginal factors are computed once, so
// each call costs only the weights and means. Same numbers as Gmm::Conditional.
class GmmConditioner {
 public:
  GmmConditioner() = default;
  GmmConditioner(const Gmm& gmm, const std::vector<int>& given_dims);

  bool empty() const { return comps_.empty(); }
  int free_dims() const { return static_cast<int>(free_.size()); }
  const std::vector<int>& free_indices() const { return free_; }

  // log p(given) under the marginal of the conditioning dimensions.
  double MarginalLogDensity(const Eigen::VectorXd& given) const;
  // Component weights p(k | given).
  Eigen::VectorXd Weights(const Eigen::VectorXd& given) const;
  // E[x_free | given].
  Eigen::VectorXd Mean(const Eigen::VectorXd& given) const;
  // One draw of x_free given `given`.
  Eigen::VectorXd Sample(const Eigen::VectorXd& given, Rng& rng) const;

 private:
  struct Component {
    double log_weight_norm = 0;  // log w_k - 1/2 (G log 2 pi + log det S_gg)
    Eigen::VectorXd mu_f, mu_g;
    Eigen::MatrixXd chol_gg;  // lower
    Eigen::MatrixXd gain;     // S_fg S_gg^-1
    Eigen::MatrixXd chol_cond;
  };
  Eigen::VectorXd LogJoint(const Eigen::VectorXd& given) const;
  std::vector<int> free_, given_;
  std::vector<Component> comps_;
};

// What FitGmmDetailed reports besides the mixture.
struct GmmFitReport {
  // Penalised log-likelihood (see the header comment) after every EM iteration of the kept
  // restart; the first entry is the value at the k-means initialisation.
  std::vector<double> objective_trace;
  double log_likelihood = 0.0;  // sum_i log p(x_i) under the result
  int iterations = 0;
  bool converged = false;
  int best_restart = 0;
};

// Fits a mixture to the rows of `data` (N samples x D dims). Errors: no rows, no columns,
// non-finite values, num_components < 1. Fewer samples than components or dimensions,
// duplicates and constant dimensions are fine (the floor keeps everything finite).
Result<Gmm> FitGmm(const Eigen::MatrixXd& data, const GmmFitOptions& options);
Result<Gmm> FitGmmDetailed(const Eigen::MatrixXd& data, const GmmFitOptions& options,
                           GmmFitReport* report);

// log(sum exp(v)) without overflow; -inf for an empty or all -inf vector.
double LogSumExp(const Eigen::VectorXd& v);

}  // namespace headwarp::gmm
