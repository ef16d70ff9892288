#include "synth/gmm/gmm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>

#include "core/check.h"
#include "core/csv.h"

namespace headwarp::gmm {
namespace {

constexpr double kLog2Pi = 1.8378770664093454835606594728112;  // ln(2 pi)

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

// (m + m^T) / 2 into a new matrix: writing it back into m directly would alias the transpose.
Eigen::MatrixXd Symmetrized(const Eigen::MatrixXd& m) {
  Eigen::MatrixXd out = 0.5 * (m + m.transpose());
  return out;
}

// Lower Cholesky factor of a symmetric matrix, or false when it is not positive definite.
bool CholeskyLower(const Eigen::MatrixXd& s, Eigen::MatrixXd* l) {
  Eigen::LLT<Eigen::MatrixXd> llt(s);
  if (llt.info() != Eigen::Success) return false;
  *l = llt.matrixL();
  for (int i = 0; i < l->rows(); ++i) {
    if (!((*l)(i, i) > 0.0) || !std::isfinite((*l)(i, i))) return false;
  }
  return true;
}

double LogDetFromChol(const Eigen::MatrixXd& l) {
  double s = 0.0;
  for (int i = 0; i < l.rows(); ++i) s += std::log(l(i, i));
  return 2.0 * s;
}

}  // namespace

double LogSumExp(const Eigen::VectorXd& v) {
  if (v.size() == 0) return -std::numeric_limits<double>::infinity();
  const double m = v.maxCoeff();
  if (!std::isfinite(m)) return m;
  return m + std::log((v.array() - m).exp().sum());
}

Result<Gmm> Gmm::Create(std::vector<double> weights, std::vector<Eigen::VectorXd> means,
                        std::vector<Eigen::MatrixXd> covariances, std::string_view what) {
  const std::string w(what);
  if (weights.empty()) return InvalidInput(w, "mixture has no components");
  if (means.size() != weights.size() || covariances.size() != weights.size()) {
    return InvalidInput(w,
                        "mixture has " + std::to_string(weights.size()) + " weights, " +
                            std::to_string(means.size()) + " means and " +
                            std::to_string(covariances.size()) + " covariances",
                        "give one mean and one covariance per weight");
  }
  const auto d = means[0].size();
  if (d < 1) return InvalidInput(w, "mixture has zero dimensions");
  double total = 0.0;
  for (size_t k = 0; k < weights.size(); ++k) {
    const std::string comp = "component " + std::to_string(k);
    if (!std::isfinite(weights[k]) || weights[k] < 0.0) {
      return InvalidInput(w, comp + " has weight " + FormatDouble(weights[k]),
                          "weights must be finite and >= 0");
    }
    total += weights[k];
    if (means[k].size() != d || covariances[k].rows() != d || covariances[k].cols() != d) {
      return InvalidInput(w, comp + " has a mean or covariance of the wrong size",
                          "every component needs a mean of " + std::to_string(d) +
                              " values and a " + std::to_string(d) + "x" + std::to_string(d) +
                              " covariance");
    }
    if (!AllFinite(means[k]) || !AllFinite(covariances[k])) {
      return InvalidInput(w, comp + " has a non-finite mean or covariance value");
    }
    const Eigen::MatrixXd& s = covariances[k];
    const double scale = s.cwiseAbs().maxCoeff();
    if ((s - s.transpose()).cwiseAbs().maxCoeff() > 1e-8 * std::max(scale, 1e-300)) {
      return InvalidInput(w, comp + " has a covariance that is not symmetric");
    }
    covariances[k] = Symmetrized(s);
    Eigen::MatrixXd l;
    if (!CholeskyLower(covariances[k], &l)) {
      return InvalidInput(w, comp + " has a covariance that is not positive definite",
                          "retrain the model; a covariance must have a Cholesky factor");
    }
  }
  if (!(total > 0.0)) return InvalidInput(w, "mixture weights sum to 0");
  Gmm g;
  g.dims_ = static_cast<int>(d);
  // Weights that already sum to 1 up to rounding are kept as given, so a saved and reloaded
  // mixture is the same to the bit (dividing by a sum 1 ulp off 1 would change them).
  if (std::abs(total - 1.0) > 1e-12) {
    for (double& x : weights) x /= total;
  }
  g.weights_ = std::move(weights);
  g.means_ = std::move(means);
  g.covariances_ = std::move(covariances);
  g.Precompute();
  return g;
}

void Gmm::Precompute() {
  const int k_count = num_components();
  chol_.assign(k_count, Eigen::MatrixXd());
  log_weight_norm_.assign(k_count, 0.0);
  for (int k = 0; k < k_count; ++k) {
    const bool ok = CholeskyLower(covariances_[k], &chol_[k]);
    HW_CHECK(ok) << "covariance " << k << " is not positive definite";
    log_weight_norm_[k] =
        (weights_[k] > 0.0 ? std::log(weights_[k]) : -std::numeric_limits<double>::infinity()) -
        0.5 * (dims_ * kLog2Pi + LogDetFromChol(chol_[k]));
  }
}

double Gmm::LogDensity(const Eigen::VectorXd& x, Eigen::VectorXd* gradient) const {
  HW_CHECK(!empty());
  HW_CHECK_EQ(x.size(), dims_);
  const int k_count = num_components();
  Eigen::VectorXd lp(k_count);
  std::vector<Eigen::VectorXd> z(k_count);
  for (int k = 0; k < k_count; ++k) {
    z[k] = chol_[k].triangularView<Eigen::Lower>().solve(x - means_[k]);
    lp[k] = log_weight_norm_[k] - 0.5 * z[k].squaredNorm();
  }
  const double lse = LogSumExp(lp);
  if (gradient != nullptr) {
    gradient->setZero(dims_);
    if (std::isfinite(lse)) {
      for (int k = 0; k < k_count; ++k) {
        const double r = std::exp(lp[k] - lse);
        if (r == 0.0) continue;
        // d/dx of -1/2 (x-mu)^T S^-1 (x-mu) = -S^-1 (x-mu) = -L^-T z.
        *gradient -= r * chol_[k].transpose().triangularView<Eigen::Upper>().solve(z[k]);
      }
    }
  }
  return lse;
}

Eigen::VectorXd Gmm::Responsibilities(const Eigen::VectorXd& x) const {
  HW_CHECK_EQ(x.size(), dims_);
  const int k_count = num_components();
  Eigen::VectorXd lp(k_count);
  for (int k = 0; k < k_count; ++k) {
    const Eigen::VectorXd z = chol_[k].triangularView<Eigen::Lower>().solve(x - means_[k]);
    lp[k] = log_weight_norm_[k] - 0.5 * z.squaredNorm();
  }
  const double lse = LogSumExp(lp);
  if (!std::isfinite(lse)) {
    Eigen::VectorXd w(k_count);
    for (int k = 0; k < k_count; ++k) w[k] = weights_[k];
    return w;
  }
  return (lp.array() - lse).exp().matrix();
}

double Gmm::MeanLogDensity(const Eigen::MatrixXd& data) const {
  HW_CHECK(data.rows() > 0);
  double s = 0.0;
  for (int i = 0; i < data.rows(); ++i) s += LogDensity(data.row(i).transpose());
  return s / static_cast<double>(data.rows());
}

Eigen::VectorXd Gmm::Mean() const {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(dims_);
  for (int k = 0; k < num_components(); ++k) m += weights_[k] * means_[k];
  return m;
}

Gmm Gmm::Marginal(const std::vector<int>& dims) const {
  HW_CHECK(!dims.empty());
  const int m = static_cast<int>(dims.size());
  std::vector<bool> seen(dims_, false);
  for (int d : dims) {
    HW_CHECK(d >= 0 && d < dims_) << "dimension " << d << " of " << dims_;
    HW_CHECK(!seen[d]) << "dimension " << d << " repeated";
    seen[d] = true;
  }
  Gmm g;
  g.dims_ = m;
  g.weights_ = weights_;
  for (int k = 0; k < num_components(); ++k) {
    Eigen::VectorXd mu(m);
    Eigen::MatrixXd s(m, m);
    for (int i = 0; i < m; ++i) {
      mu[i] = means_[k][dims[i]];
      for (int j = 0; j < m; ++j) s(i, j) = covariances_[k](dims[i], dims[j]);
    }
    g.means_.push_back(std::move(mu));
    g.covariances_.push_back(std::move(s));
  }
  g.Precompute();
  return g;
}

Gmm Gmm::Conditional(const std::vector<int>& given_dims, const Eigen::VectorXd& given) const {
  HW_CHECK_EQ(static_cast<int64_t>(given_dims.size()), static_cast<int64_t>(given.size()));
  std::vector<bool> is_given(dims_, false);
  for (int d : given_dims) {
    HW_CHECK(d >= 0 && d < dims_) << "dimension " << d << " of " << dims_;
    HW_CHECK(!is_given[d]) << "dimension " << d << " repeated";
    is_given[d] = true;
  }
  std::vector<int> free;
  for (int d = 0; d < dims_; ++d) {
    if (!is_given[d]) free.push_back(d);
  }
  HW_CHECK(!free.empty()) << "conditioning on every dimension leaves nothing";
  if (given_dims.empty()) return *this;
  const int f = static_cast<int>(free.size());
  const int g = static_cast<int>(given_dims.size());
  const int k_count = num_components();
  Gmm out;
  out.dims_ = f;
  Eigen::VectorXd log_w(k_count);
  for (int k = 0; k < k_count; ++k) {
    Eigen::VectorXd mu_f(f), mu_g(g);
    Eigen::MatrixXd s_ff(f, f), s_fg(f, g), s_gg(g, g);
    for (int i = 0; i < f; ++i) mu_f[i] = means_[k][free[i]];
    for (int i = 0; i < g; ++i) mu_g[i] = means_[k][given_dims[i]];
    for (int i = 0; i < f; ++i) {
      for (int j = 0; j < f; ++j) s_ff(i, j) = covariances_[k](free[i], free[j]);
      for (int j = 0; j < g; ++j) s_fg(i, j) = covariances_[k](free[i], given_dims[j]);
    }
    for (int i = 0; i < g; ++i) {
      for (int j = 0; j < g; ++j) s_gg(i, j) = covariances_[k](given_dims[i], given_dims[j]);
    }
    // A principal submatrix of a positive-definite matrix is positive definite.
    Eigen::LLT<Eigen::MatrixXd> llt(s_gg);
    HW_CHECK(llt.info() == Eigen::Success);
    const Eigen::VectorXd diff = given - mu_g;
    const Eigen::MatrixXd l = llt.matrixL();
    const Eigen::VectorXd z = l.triangularView<Eigen::Lower>().solve(diff);
    log_w[k] =
        (weights_[k] > 0.0 ? std::log(weights_[k]) : -std::numeric_limits<double>::infinity()) -
        0.5 * (g * kLog2Pi + LogDetFromChol(l)) - 0.5 * z.squaredNorm();
    // Eq. 12-13 style: mu_f|g and S_f|g (Schur complement).
    const Eigen::MatrixXd gain = llt.solve(s_fg.transpose()).transpose();  // S_fg S_gg^-1
    Eigen::VectorXd mu = mu_f + gain * diff;
    Eigen::MatrixXd s = s_ff - gain * s_fg.transpose();
    s = Symmetrized(s);
    // Guard against rounding making a nearly singular Schur complement indefinite.
    Eigen::MatrixXd lc;
    if (!CholeskyLower(s, &lc)) {
      const double jitter = 1e-12 * std::max(1e-300, s_ff.diagonal().cwiseAbs().maxCoeff());
      s.diagonal().array() += jitter;
      for (int attempt = 0; attempt < 20 && !CholeskyLower(s, &lc); ++attempt) {
        s.diagonal().array() += jitter * std::pow(10.0, attempt + 1);
      }
    }
    out.means_.push_back(std::move(mu));
    out.covariances_.push_back(std::move(s));
  }
  const double lse = LogSumExp(log_w);
  out.weights_.resize(k_count);
  for (int k = 0; k < k_count; ++k) {
    // Far from every component in the given dims: fall back to the prior weights.
    out.weights_[k] = std::isfinite(lse) ? std::exp(log_w[k] - lse) : weights_[k];
  }
  out.Precompute();
  return out;
}

Eigen::VectorXd Gmm::Sample(Rng& rng) const {
  HW_CHECK(!empty());
  int k = 0;
  if (num_components() > 1) {
    Eigen::VectorXd w(num_components());
    for (int i = 0; i < num_components(); ++i) w[i] = weights_[i];
    k = rng.Categorical(w);
  }
  Eigen::VectorXd z(dims_);
  for (int i = 0; i < dims_; ++i) z[i] = rng.Normal();
  return means_[k] + chol_[k].triangularView<Eigen::Lower>() * z;
}

GmmConditioner::GmmConditioner(const Gmm& gmm, const std::vector<int>& given_dims)
    : given_(given_dims) {
  const int dims = gmm.dims();
  std::vector<bool> is_given(dims, false);
  for (int d : given_dims) {
    HW_CHECK(d >= 0 && d < dims) << "dimension " << d << " of " << dims;
    HW_CHECK(!is_given[d]) << "dimension " << d << " repeated";
    is_given[d] = true;
  }
  for (int d = 0; d < dims; ++d) {
    if (!is_given[d]) free_.push_back(d);
  }
  HW_CHECK(!free_.empty()) << "conditioning on every dimension leaves nothing";
  const int f = static_cast<int>(free_.size());
  const int g = static_cast<int>(given_.size());
  for (int k = 0; k < gmm.num_components(); ++k) {
    const Eigen::VectorXd& mu = gmm.means()[k];
    const Eigen::MatrixXd& s = gmm.covariances()[k];
    Component c;
    c.mu_f.resize(f);
    c.mu_g.resize(g);
    Eigen::MatrixXd s_ff(f, f), s_fg(f, g), s_gg(g, g);
    for (int i = 0; i < f; ++i) {
      c.mu_f[i] = mu[free_[i]];
      for (int j = 0; j < f; ++j) s_ff(i, j) = s(free_[i], free_[j]);
      for (int j = 0; j < g; ++j) s_fg(i, j) = s(free_[i], given_[j]);
    }
    for (int i = 0; i < g; ++i) {
      c.mu_g[i] = mu[given_[i]];
      for (int j = 0; j < g; ++j) s_gg(i, j) = s(given_[i], given_[j]);
    }
    double log_det_gg = 0.0;
    Eigen::MatrixXd cond = s_ff;
    if (g > 0) {
      const bool ok = CholeskyLower(s_gg, &c.chol_gg);
      HW_CHECK(ok);
      log_det_gg = LogDetFromChol(c.chol_gg);
      Eigen::LLT<Eigen::MatrixXd> llt(s_gg);
      c.gain = llt.solve(s_fg.transpose()).transpose();
      cond = s_ff - c.gain * s_fg.transpose();
      cond = Symmetrized(cond);
    } else {
      c.gain = Eigen::MatrixXd::Zero(f, 0);
    }
    if (!CholeskyLower(cond, &c.chol_cond)) {
      const double jitter = 1e-12 * std::max(1e-300, s_ff.diagonal().cwiseAbs().maxCoeff());
      for (int attempt = 0; attempt < 20 && !CholeskyLower(cond, &c.chol_cond); ++attempt) {
        cond.diagonal().array() += jitter * std::pow(10.0, attempt);
      }
    }
    const double w = gmm.weights()[k];
    c.log_weight_norm = (w > 0.0 ? std::log(w) : -std::numeric_limits<double>::infinity()) -
                        0.5 * (g * kLog2Pi + log_det_gg);
    comps_.push_back(std::move(c));
  }
}

Eigen::VectorXd GmmConditioner::LogJoint(const Eigen::VectorXd& given) const {
  HW_CHECK_EQ(given.size(), static_cast<int64_t>(given_.size()));
  Eigen::VectorXd lw(comps_.size());
  for (size_t k = 0; k < comps_.size(); ++k) {
    const Component& c = comps_[k];
    if (given.size() == 0) {
      lw[k] = c.log_weight_norm;
      continue;
    }
    const Eigen::VectorXd z = c.chol_gg.triangularView<Eigen::Lower>().solve(given - c.mu_g);
    lw[k] = c.log_weight_norm - 0.5 * z.squaredNorm();
  }
  return lw;
}

double GmmConditioner::MarginalLogDensity(const Eigen::VectorXd& given) const {
  return LogSumExp(LogJoint(given));
}

Eigen::VectorXd GmmConditioner::Weights(const Eigen::VectorXd& given) const {
  const Eigen::VectorXd lw = LogJoint(given);
  const double lse = LogSumExp(lw);
  if (!std::isfinite(lse)) {
    // Far from every component: equal weights over the components that exist.
    return Eigen::VectorXd::Constant(lw.size(), 1.0 / lw.size());
  }
  return (lw.array() - lse).exp().matrix();
}

Eigen::VectorXd GmmConditioner::Mean(const Eigen::VectorXd& given) const {
  const Eigen::VectorXd w = Weights(given);
  Eigen::VectorXd m = Eigen::VectorXd::Zero(free_dims());
  for (size_t k = 0; k < comps_.size(); ++k) {
    m += w[k] * (comps_[k].mu_f + comps_[k].gain * (given - comps_[k].mu_g));
  }
  return m;
}

Eigen::VectorXd GmmConditioner::Sample(const Eigen::VectorXd& given, Rng& rng) const {
  HW_CHECK(!empty());
  int k = 0;
  if (comps_.size() > 1) k = rng.Categorical(Weights(given));
  const Component& c = comps_[k];
  Eigen::VectorXd z(free_dims());
  for (int i = 0; i < free_dims(); ++i) z[i] = rng.Normal();
  Eigen::VectorXd mu = c.mu_f;
  if (given.size() > 0) mu += c.gain * (given - c.mu_g);
  return mu + c.chol_cond.triangularView<Eigen::Lower>() * z;
}

namespace {

struct EmState {
  std::vector<double> weights;
  std::vector<Eigen::VectorXd> means;
  std::vector<Eigen::MatrixXd> covs;
};

// E step: log p(x_i, k) for all i, k; returns sum_i log p(x_i) and fills resp (N x K).
// Returns false when a covariance is not positive definite (cannot happen with the floor,
// but a failed restart must not crash the fit).
bool EStep(const Eigen::MatrixXd& data, const EmState& st, Eigen::MatrixXd* resp, double* log_lik,
           double* penalty, const Eigen::VectorXd& psi) {
  const int n = static_cast<int>(data.rows());
  const int d = static_cast<int>(data.cols());
  const int k_count = static_cast<int>(st.weights.size());
  resp->resize(n, k_count);
  *penalty = 0.0;
  for (int k = 0; k < k_count; ++k) {
    Eigen::MatrixXd l;
    if (!CholeskyLower(st.covs[k], &l)) return false;
    const double lw =
        (st.weights[k] > 0.0 ? std::log(st.weights[k]) : -std::numeric_limits<double>::infinity()) -
        0.5 * (d * kLog2Pi + LogDetFromChol(l));
    Eigen::MatrixXd centred = (data.rowwise() - st.means[k].transpose()).transpose();  // D x N
    const Eigen::MatrixXd z = l.triangularView<Eigen::Lower>().solve(centred);
    resp->col(k) = (lw - 0.5 * z.colwise().squaredNorm().array()).matrix().transpose();
    // -1/2 tr(Psi Sigma^-1) with diagonal Psi: sum_j psi_j (Sigma^-1)_jj.
    const Eigen::MatrixXd linv =
        l.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(d, d));
    const Eigen::VectorXd inv_diag = linv.colwise().squaredNorm().transpose();
    *penalty -= 0.5 * psi.dot(inv_diag);
  }
  double ll = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd row = resp->row(i).transpose();
    const double lse = LogSumExp(row);
    ll += lse;
    resp->row(i) = (row.array() - lse).exp().matrix().transpose();
  }
  *log_lik = ll;
  return std::isfinite(ll);
}

void MStep(const Eigen::MatrixXd& data, const Eigen::MatrixXd& resp, const Eigen::VectorXd& psi,
           EmState* st) {
  const int n = static_cast<int>(data.rows());
  const int k_count = static_cast<int>(resp.cols());
  for (int k = 0; k < k_count; ++k) {
    const double nk = resp.col(k).sum();
    // A component that lost every point keeps its mean and takes the floor-only covariance
    // shape scaled up: it stays valid and may recapture points.
    const double nk_safe = std::max(nk, 1e-10);
    st->weights[k] = nk / n;
    if (nk > 1e-10) st->means[k] = (data.transpose() * resp.col(k)) / nk;
    const Eigen::MatrixXd centred = data.rowwise() - st->means[k].transpose();
    Eigen::MatrixXd s =
        centred.transpose() * (centred.array().colwise() * resp.col(k).array()).matrix();
    s.diagonal() += psi;
    st->covs[k] = s / nk_safe;
    st->covs[k] = Symmetrized(st->covs[k]);
  }
  double total = 0.0;
  for (double w : st->weights) total += w;
  if (total > 0.0) {
    for (double& w : st->weights) w /= total;
  }
}

EmState KMeansInit(const Eigen::MatrixXd& data, int k_count, int iterations,
                   const Eigen::VectorXd& psi, const Eigen::VectorXd& var, Rng& rng) {
  const int n = static_cast<int>(data.rows());
  const int d = static_cast<int>(data.cols());
  // Distances in units of each dimension's spread so one large-valued dim does not dominate.
  const Eigen::VectorXd inv_scale = var.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd x = data * inv_scale.asDiagonal();
  std::vector<Eigen::VectorXd> centres;
  centres.push_back(x.row(static_cast<int>(rng.Uniform() * n) % n).transpose());
  Eigen::VectorXd d2(n);
  for (int i = 0; i < n; ++i) d2[i] = (x.row(i).transpose() - centres[0]).squaredNorm();
  while (static_cast<int>(centres.size()) < k_count) {
    int pick = 0;
    if (d2.sum() > 0.0) {
      pick = rng.Categorical(d2);
    } else {
      pick = static_cast<int>(rng.Uniform() * n) % n;
    }
    centres.push_back(x.row(pick).transpose());
    for (int i = 0; i < n; ++i) {
      d2[i] = std::min(d2[i], (x.row(i).transpose() - centres.back()).squaredNorm());
    }
  }
  std::vector<int> assign(n, 0);
  for (int it = 0; it <= iterations; ++it) {
    for (int i = 0; i < n; ++i) {
      double best = std::numeric_limits<double>::infinity();
      for (int k = 0; k < k_count; ++k) {
        const double dist = (x.row(i).transpose() - centres[k]).squaredNorm();
        if (dist < best) {
          best = dist;
          assign[i] = k;
        }
      }
    }
    if (it == iterations) break;
    std::vector<Eigen::VectorXd> sum(k_count, Eigen::VectorXd::Zero(d));
    std::vector<int> count(k_count, 0);
    for (int i = 0; i < n; ++i) {
      sum[assign[i]] += x.row(i).transpose();
      ++count[assign[i]];
    }
    for (int k = 0; k < k_count; ++k) {
      if (count[k] > 0) centres[k] = sum[k] / count[k];
    }
  }
  Eigen::MatrixXd resp = Eigen::MatrixXd::Zero(n, k_count);
  for (int i = 0; i < n; ++i) resp(i, assign[i]) = 1.0;
  EmState st;
  st.weights.assign(k_count, 0.0);
  st.means.resize(k_count);
  st.covs.resize(k_count);
  for (int k = 0; k < k_count; ++k) {
    st.means[k] = centres[k].cwiseQuotient(inv_scale);
  }
  MStep(data, resp, psi, &st);
  // Empty clusters (duplicate seeds) start as a broad component with a small weight, so every
  // component starts alive and well conditioned.
  double total = 0.0;
  for (int k = 0; k < k_count; ++k) {
    double& w = st.weights[k];
    if (w <= 0.0) st.covs[k] = var.asDiagonal();
    w = std::max(w, 1.0 / (10.0 * n * k_count));
    total += w;
  }
  for (double& w : st.weights) w /= total;
  return st;
}

}  // namespace

Result<Gmm> FitGmm(const Eigen::MatrixXd& data, const GmmFitOptions& options) {
  return FitGmmDetailed(data, options, nullptr);
}

Result<Gmm> FitGmmDetailed(const Eigen::MatrixXd& data, const GmmFitOptions& options,
                           GmmFitReport* report) {
  if (data.rows() < 1 || data.cols() < 1) {
    return InvalidInput("", "GMM training data is empty (" + std::to_string(data.rows()) +
                                " rows, " + std::to_string(data.cols()) + " columns)");
  }
  if (!data.allFinite()) return InvalidInput("", "GMM training data has non-finite values");
  if (options.num_components < 1) {
    return InvalidInput("", "GMM needs at least one component");
  }
  if (!(options.covariance_floor_relative > 0.0)) {
    return InvalidInput("", "covariance_floor_relative must be > 0");
  }
  const int n = static_cast<int>(data.rows());
  const int d = static_cast<int>(data.cols());
  const int k_count = options.num_components;

  const Eigen::RowVectorXd mean = data.colwise().mean();
  Eigen::VectorXd var =
      ((data.rowwise() - mean).array().square().colwise().sum() / n).matrix().transpose();
  const double max_var = var.maxCoeff();
  for (int j = 0; j < d; ++j) {
    if (!(var[j] > 1e-12 * max_var) || var[j] <= 0.0) {
      // Constant (or numerically constant) dimension: an absolute floor relative to the
      // other dimensions or, if all are constant, to the values themselves.
      var[j] = max_var > 0.0
                   ? 1e-6 * max_var
                   : std::max(1e-12, 1e-12 * mean[j] * mean[j]) / options.covariance_floor_relative;
    }
  }
  // Prior scale so a component of typical size N/K gets about floor_relative * var added.
  const Eigen::VectorXd psi =
      options.covariance_floor_relative * var * (static_cast<double>(n) / k_count);

  const int restarts = std::max(1, k_count == 1 ? 1 : options.restarts);
  double best_objective = -std::numeric_limits<double>::infinity();
  EmState best;
  GmmFitReport best_report;
  for (int r = 0; r < restarts; ++r) {
    Rng rng(DeriveSeed(options.seed, static_cast<uint64_t>(r)));
    EmState st = KMeansInit(data, k_count, options.kmeans_iterations, psi, var, rng);
    GmmFitReport rep;
    Eigen::MatrixXd resp;
    double ll = 0.0, pen = 0.0;
    if (!EStep(data, st, &resp, &ll, &pen, psi)) continue;
    double objective = ll + pen;
    rep.objective_trace.push_back(objective);
    for (int it = 0; it < options.max_iterations; ++it) {
      EmState next = st;
      MStep(data, resp, psi, &next);
      Eigen::MatrixXd next_resp;
      double next_ll = 0.0, next_pen = 0.0;
      if (!EStep(data, next, &next_resp, &next_ll, &next_pen, psi)) break;
      const double next_objective = next_ll + next_pen;
      st = std::move(next);
      resp = std::move(next_resp);
      ll = next_ll;
      rep.objective_trace.push_back(next_objective);
      rep.iterations = it + 1;
      const double change =
          std::abs(next_objective - objective) / std::max(1.0, std::abs(next_objective));
      objective = next_objective;
      if (change < options.tolerance) {
        rep.converged = true;
        break;
      }
    }
    rep.log_likelihood = ll;
    rep.best_restart = r;
    if (objective > best_objective) {
      best_objective = objective;
      best = std::move(st);
      best_report = std::move(rep);
    }
  }
  if (best.weights.empty()) {
    return Internal("every GMM restart failed (non-positive-definite covariance)");
  }
  auto g = Gmm::Create(best.weights, best.means, best.covs, "fitted GMM");
  if (!g.ok()) return Internal("fitted GMM is invalid: " + g.status().message());
  if (report != nullptr) *report = std::move(best_report);
  return g;
}

}  // namespace headwarp::gmm
