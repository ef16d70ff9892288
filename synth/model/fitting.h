// The fitting blocks shared by training (training.cpp) and the held-out selections
// (heldout.cpp): pooled Gaussians, GMMs shrunk towards them (template_model.h, stage 4), the
// state-selection models p(u | s), state priors and transition matrices, and the balanced
// accuracy of a confusion matrix. Internal to synth/model.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/status.h"
#include "synth/gmm/gmm.h"
#include "synth/model/events.h"
#include "synth/model/template_model.h"
#include "synth/model/training_options.h"

namespace headwarp::model {

// [true state][predicted state] counts.
using Confusion = std::array<std::array<int64_t, kNumStates>, kNumStates>;
using StatePrior = std::array<double, kNumStates>;

// Mean and covariance (with a relative diagonal floor) of the rows.
void PooledGaussian(const Eigen::MatrixXd& rows, double floor_relative, Eigen::VectorXd* mean,
                    Eigen::MatrixXd* cov);

// A GMM for `rows` shrunk towards the pooled Gaussian (pool_mean, pool_cov), with fewer
// components when there are few rows; the pooled Gaussian itself for fewer than 2 rows.
Result<gmm::Gmm> FitShrunk(const Eigen::MatrixXd& rows, const Eigen::VectorXd& pool_mean,
                           const Eigen::MatrixXd& pool_cov, int components,
                           const TrainingOptions& options, uint64_t seed);

// Columns / entries / the square block of the given indices.
Eigen::MatrixXd SelectColumns(const Eigen::MatrixXd& r, const std::vector<int>& cols);
Eigen::VectorXd SelectEntries(const Eigen::VectorXd& v, const std::vector<int>& cols);
Eigen::MatrixXd SelectBlock(const Eigen::MatrixXd& mm, const std::vector<int>& cols);

// The inputs u of the events `idx`, one row each.
Eigen::MatrixXd InputRows(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                          int u_dims);

// The state-selection models p(u | s) of the three angles for one state, from the events
// `idx` of that state (all angles) and the pooled Gaussian of u it is shrunk towards.
Result<std::array<gmm::Gmm, kNumAngles>> FitInputModels(
    const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
    const InputModelSelection& choice, const Eigen::VectorXd& pool_mean,
    const Eigen::MatrixXd& pool_cov, const TrainingOptions& options, uint64_t seed);

// Mean and covariance of u over the events `idx` of one state; over `fallback` (all events)
// when the state has too few.
void InputPool(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
               const std::vector<int>& fallback, int u_dims, double floor_relative,
               Eigen::VectorXd* mean, Eigen::MatrixXd* cov);

// Per angle: the state prior (training proportions, +1 smoothing) and the transition matrix
// P(s_new | s_prev) (+1 per cell) of the events `idx` whose ended template has a state.
void StatePriorsAndTransitions(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                               std::array<StatePrior, kNumAngles>* prior,
                               std::array<TransitionMatrix, kNumAngles>* transition);

// State proportions over all angles' events `idx` (+1 smoothing).
StatePrior PooledPrior(const std::vector<ChangeEvent>& events, const std::vector<int>& idx);

// The transition term of the GMM selector's evidence: w (log P(s | s_prev) - log prior_s),
// 0 when s_prev is unknown (-1).
double TransitionTerm(const TransitionMatrix& t, const StatePrior& prior, int prev_state, int s,
                      double weight);

// Mean recall over the true states that occur; 0 when none occurs.
double BalancedAccuracyOf(const Confusion& counts);

// The events of held-out clip `held` (test) and of all other clips (train), in event order.
void SplitHeldOut(const std::vector<int>& clip_of, int held, std::vector<int>* train,
                  std::vector<int>* test);

}  // namespace headwarp::model
