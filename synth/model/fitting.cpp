#include "synth/model/fitting.h"

#include <algorithm>
#include <cmath>

namespace headwarp::model {

void PooledGaussian(const Eigen::MatrixXd& rows, double floor_relative, Eigen::VectorXd* mean,
                    Eigen::MatrixXd* cov) {
  const int d = static_cast<int>(rows.cols());
  *mean = rows.colwise().mean().transpose();
  const Eigen::MatrixXd c = rows.rowwise() - mean->transpose();
  *cov = rows.rows() > 1 ? Eigen::MatrixXd(c.transpose() * c / static_cast<double>(rows.rows()))
                         : Eigen::MatrixXd::Zero(d, d);
  const double max_var = std::max(cov->diagonal().maxCoeff(), 1e-12);
  for (int j = 0; j < d; ++j) {
    const double v = (*cov)(j, j);
    (*cov)(j, j) += floor_relative * (v > 1e-9 * max_var ? v : 1e-3 * max_var);
  }
}

Result<gmm::Gmm> FitShrunk(const Eigen::MatrixXd& rows, const Eigen::VectorXd& pool_mean,
                           const Eigen::MatrixXd& pool_cov, int components,
                           const TrainingOptions& options, uint64_t seed) {
  const int64_t n = rows.rows();
  if (n < 2) {
    return gmm::Gmm::Create({1.0}, {pool_mean}, {pool_cov}, "pooled model");
  }
  const int k_eff = static_cast<int>(
      std::clamp<int64_t>(n / std::max(1, options.min_samples_per_component), 1, components));
  gmm::GmmFitOptions fo;
  fo.num_components = k_eff;
  fo.seed = seed;
  fo.covariance_floor_relative = options.covariance_floor_relative;
  HW_ASSIGN_OR_RETURN(gmm::Gmm own, gmm::FitGmm(rows, fo));
  std::vector<double> w = own.weights();
  std::vector<Eigen::VectorXd> mu = own.means();
  std::vector<Eigen::MatrixXd> cov = own.covariances();
  for (int k = 0; k < own.num_components(); ++k) {
    const double nk = w[k] * static_cast<double>(n);
    const double lambda = nk / (nk + options.shrinkage_samples);
    mu[k] = lambda * mu[k] + (1.0 - lambda) * pool_mean;
    cov[k] = lambda * cov[k] + (1.0 - lambda) * pool_cov;
    const Eigen::MatrixXd sym = 0.5 * (cov[k] + cov[k].transpose());
    cov[k] = sym;
  }
  return gmm::Gmm::Create(std::move(w), std::move(mu), std::move(cov), "shrunk model");
}

Eigen::MatrixXd SelectColumns(const Eigen::MatrixXd& r, const std::vector<int>& cols) {
  Eigen::MatrixXd o(r.rows(), static_cast<int>(cols.size()));
  for (int c = 0; c < static_cast<int>(cols.size()); ++c) o.col(c) = r.col(cols[c]);
  return o;
}
Eigen::VectorXd SelectEntries(const Eigen::VectorXd& v, const std::vector<int>& cols) {
  Eigen::VectorXd o(static_cast<int>(cols.size()));
  for (int c = 0; c < static_cast<int>(cols.size()); ++c) o[c] = v[cols[c]];
  return o;
}
Eigen::MatrixXd SelectBlock(const Eigen::MatrixXd& mm, const std::vector<int>& cols) {
  const int n = static_cast<int>(cols.size());
  Eigen::MatrixXd o(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) o(i, j) = mm(cols[i], cols[j]);
  }
  return o;
}

Eigen::MatrixXd InputRows(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                          int u_dims) {
  Eigen::MatrixXd r(static_cast<int>(idx.size()), u_dims);
  for (int k = 0; k < static_cast<int>(idx.size()); ++k) r.row(k) = events[idx[k]].inputs;
  return r;
}

Result<std::array<gmm::Gmm, kNumAngles>> FitInputModels(
    const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
    const InputModelSelection& choice, const Eigen::VectorXd& pool_mean,
    const Eigen::MatrixXd& pool_cov, const TrainingOptions& options, uint64_t seed) {
  const int u_dims = static_cast<int>(pool_mean.size());
  std::array<gmm::Gmm, kNumAngles> out;
  if (choice.pooling == InputPooling::kPooled) {
    HW_ASSIGN_OR_RETURN(gmm::Gmm g, FitShrunk(InputRows(events, idx, u_dims), pool_mean, pool_cov,
                                              choice.components, options, seed));
    out.fill(g);
    return out;
  }
  for (int a = 0; a < kNumAngles; ++a) {
    std::vector<int> own;
    for (int i : idx) {
      if (events[i].angle == a) own.push_back(i);
    }
    HW_ASSIGN_OR_RETURN(
        out[a], FitShrunk(InputRows(events, own, u_dims), pool_mean, pool_cov, choice.components,
                          options, DeriveSeed(seed, static_cast<uint64_t>(a))));
  }
  return out;
}

void InputPool(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
               const std::vector<int>& fallback, int u_dims, double floor_relative,
               Eigen::VectorXd* mean, Eigen::MatrixXd* cov) {
  const bool enough = static_cast<int>(idx.size()) >= u_dims + 4;
  PooledGaussian(InputRows(events, enough ? idx : fallback, u_dims), floor_relative, mean, cov);
}

void StatePriorsAndTransitions(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                               std::array<StatePrior, kNumAngles>* prior,
                               std::array<TransitionMatrix, kNumAngles>* transition) {
  std::array<std::array<double, kNumStates>, kNumAngles> counts{};
  std::array<TransitionMatrix, kNumAngles> pair_counts{};
  for (int i : idx) {
    const ChangeEvent& e = events[i];
    const int s = static_cast<int>(e.state);
    counts[e.angle][s] += 1;
    if (e.prev_state >= 0) pair_counts[e.angle][e.prev_state][s] += 1;
  }
  for (int a = 0; a < kNumAngles; ++a) {
    double n = 0;
    for (int s = 0; s < kNumStates; ++s) n += counts[a][s];
    for (int s = 0; s < kNumStates; ++s) (*prior)[a][s] = (counts[a][s] + 1.0) / (n + kNumStates);
    for (int p = 0; p < kNumStates; ++p) {
      double row = 0;
      for (int s = 0; s < kNumStates; ++s) row += pair_counts[a][p][s] + 1.0;
      for (int s = 0; s < kNumStates; ++s) {
        (*transition)[a][p][s] = (pair_counts[a][p][s] + 1.0) / row;
      }
    }
  }
}

StatePrior PooledPrior(const std::vector<ChangeEvent>& events, const std::vector<int>& idx) {
  StatePrior p{};
  for (int i : idx) p[static_cast<int>(events[i].state)] += 1;
  const double n = static_cast<double>(idx.size());
  for (double& x : p) x = (x + 1.0) / (n + kNumStates);
  return p;
}

double TransitionTerm(const TransitionMatrix& t, const StatePrior& prior, int prev_state, int s,
                      double weight) {
  if (prev_state < 0 || weight == 0.0) return 0.0;
  return weight * (std::log(t[prev_state][s]) - std::log(prior[s]));
}

double BalancedAccuracyOf(const Confusion& counts) {
  double recall_sum = 0;
  int present = 0;
  for (int t = 0; t < kNumStates; ++t) {
    const int64_t row = counts[t][0] + counts[t][1] + counts[t][2];
    if (row == 0) continue;
    recall_sum += static_cast<double>(counts[t][t]) / static_cast<double>(row);
    ++present;
  }
  return present > 0 ? recall_sum / present : 0.0;
}

void SplitHeldOut(const std::vector<int>& clip_of, int held, std::vector<int>* train,
                  std::vector<int>* test) {
  for (int i = 0; i < static_cast<int>(clip_of.size()); ++i) {
    (clip_of[i] == held ? test : train)->push_back(i);
  }
}

}  // namespace headwarp::model
