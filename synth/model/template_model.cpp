#include "synth/model/template_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include <Eigen/Cholesky>

#include "core/check.h"
#include "core/log.h"
#include "synth/model/parallel.h"

namespace headwarp::model {
namespace {

using motion::MotionState;
using motion::Template;

double SafeLog(double v, double floor) { return std::log(std::max(v, floor)); }

struct MeanSd {
  double mean = 0, sd = 1;
};
MeanSd Moments(const std::vector<double>& v, const std::vector<uint8_t>* mask) {
  double s = 0, s2 = 0;
  int64_t n = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (mask != nullptr && (i >= mask->size() || (*mask)[i] == 0)) continue;
    if (!std::isfinite(v[i])) continue;
    s += v[i];
    s2 += v[i] * v[i];
    ++n;
  }
  MeanSd m;
  if (n == 0) return m;
  m.mean = s / n;
  const double var = std::max(0.0, s2 / n - m.mean * m.mean);
  m.sd = var > 1e-18 ? std::sqrt(var) : 1.0;
  return m;
}

double At(const std::vector<double>& v, int64_t frame) {
  if (v.empty()) return 0.0;
  return v[std::clamp<int64_t>(frame, 0, static_cast<int64_t>(v.size()) - 1)];
}

// Index of the template active at t (start_s <= t < start_s + d), clamped to the ends.
size_t ActiveTemplate(const std::vector<Template>& t, double time_s) {
  auto it = std::upper_bound(t.begin(), t.end(), time_s,
                             [](double x, const Template& tm) { return x < tm.start_s; });
  if (it == t.begin()) return 0;
  return static_cast<size_t>(it - t.begin()) - 1;
}

// The window of the "*_ahead" inputs: the 0.5 s of speech from the change time on.
constexpr int64_t kAheadFrames = 50;

int InputWidth(const std::string& name) {
  if (name == "other_log_duration" || name == "other_log_amplitude" || name == "other_phase") {
    return kNumAngles - 1;
  }
  return 1;
}

// Mean and covariance (with a relative diagonal floor) of the rows.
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

// A GMM for `rows` shrunk towards the pooled Gaussian (pool_mean, pool_cov); see the header.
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

// The inputs u of the events `idx`, one row each.
Eigen::MatrixXd InputRows(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                          int u_dims) {
  Eigen::MatrixXd r(static_cast<int>(idx.size()), u_dims);
  for (int k = 0; k < static_cast<int>(idx.size()); ++k) r.row(k) = events[idx[k]].inputs;
  return r;
}

// The state-selection models p(u | s) of the three angles for one state, from the events
// `idx` of that state (all angles) and the pooled Gaussian of u it is shrunk towards.
Result<std::array<gmm::Gmm, kNumAngles>> FitInputModels(
    const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
    const InputModelSelection& choice, const Eigen::VectorXd& pool_mean,
    const Eigen::MatrixXd& pool_cov, const TrainingOptions& options, uint64_t seed) {
  const int u_dims = static_cast<int>(pool_mean.size());
  std::array<gmm::Gmm, kNumAngles> out;
  if (choice.pooling == "pooled") {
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
                          options, gmm::Rng::DeriveSeed(seed, static_cast<uint64_t>(a))));
  }
  return out;
}

// Mean and covariance of u over the events `idx` of one state; over `fallback` (all events)
// when the state has too few.
void InputPool(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
               const std::vector<int>& fallback, int u_dims, double floor_relative,
               Eigen::VectorXd* mean, Eigen::MatrixXd* cov) {
  const bool enough = static_cast<int>(idx.size()) >= u_dims + 4;
  PooledGaussian(InputRows(events, enough ? idx : fallback, u_dims), floor_relative, mean, cov);
}

// TrainingOptions::input_model "select" for one state: every candidate (pooling x components)
// is scored by the mean held-out log p(u | s) of the state's events in a leave-one-clip-out
// over the training clips (`clip_of` gives each event's clip); the best one wins, ties to the
// simpler candidate (listed first).
Result<InputModelSelection> SelectInputModel(const std::vector<ChangeEvent>& events,
                                             const std::vector<int>& clip_of, int num_clips,
                                             int state, int u_dims, const TrainingOptions& options,
                                             uint64_t seed) {
  std::vector<InputModelSelection> candidates;
  for (const char* pooling : {"angle", "pooled"}) {
    for (int k = 1; k <= options.input_components; ++k) {
      InputModelSelection c;
      c.pooling = pooling;
      c.components = k;
      candidates.push_back(c);
    }
  }
  InputModelSelection best = candidates.front();
  double best_score = -std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < candidates.size(); ++c) {
    double total = 0;
    int64_t count = 0;
    for (int held = 0; held < num_clips; ++held) {
      std::vector<int> train, test, train_all;
      for (int i = 0; i < static_cast<int>(events.size()); ++i) {
        const bool in_state = static_cast<int>(events[i].state) == state;
        if (clip_of[i] == held) {
          if (in_state) test.push_back(i);
        } else {
          train_all.push_back(i);
          if (in_state) train.push_back(i);
        }
      }
      if (test.empty() || train_all.empty()) continue;
      Eigen::VectorXd pm;
      Eigen::MatrixXd pc;
      InputPool(events, train, train_all, u_dims, options.covariance_floor_relative, &pm, &pc);
      HW_ASSIGN_OR_RETURN(
          const auto models,
          FitInputModels(events, train, candidates[c], pm, pc, options,
                         gmm::Rng::DeriveSeed(seed, static_cast<uint64_t>(c * 1000 + held))));
      for (int i : test) total += models[events[i].angle].LogDensity(events[i].inputs);
      count += static_cast<int64_t>(test.size());
    }
    const double score =
        count > 0 ? total / static_cast<double>(count) : -std::numeric_limits<double>::infinity();
    best.heldout_log_likelihood.emplace_back(
        candidates[c].pooling + "/" + std::to_string(candidates[c].components), score);
    if (score > best_score) {
      best_score = score;
      best.pooling = candidates[c].pooling;
      best.components = candidates[c].components;
    }
  }
  return best;
}

// Per angle: the state prior (training proportions, +1 smoothing) and the transition matrix
// P(s_new | s_prev) (+1 per cell) of the events `idx` whose ended template has a state.
void StatePriorsAndTransitions(const std::vector<ChangeEvent>& events, const std::vector<int>& idx,
                               std::array<std::array<double, kNumStates>, kNumAngles>* prior,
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

// State proportions over all angles' events `idx` (+1 smoothing).
std::array<double, kNumStates> PooledPrior(const std::vector<ChangeEvent>& events,
                                           const std::vector<int>& idx) {
  std::array<double, kNumStates> p{};
  for (int i : idx) p[static_cast<int>(events[i].state)] += 1;
  const double n = static_cast<double>(idx.size());
  for (double& x : p) x = (x + 1.0) / (n + kNumStates);
  return p;
}

// The transition term of StateEvidence: w (log P(s | s_prev) - log prior_s), 0 when s_prev is
// unknown.
double TransitionTerm(const TransitionMatrix& t, const std::array<double, kNumStates>& prior,
                      int prev_state, int s, double weight) {
  if (prev_state < 0 || weight == 0.0) return 0.0;
  return weight * (std::log(t[prev_state][s]) - std::log(prior[s]));
}

// Mean recall over the true states that occur ([true][predicted] counts); 0 when none occurs.
double BalancedAccuracyOf(const std::array<std::array<int64_t, kNumStates>, kNumStates>& counts) {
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

// The logistic selector (TrainingOptions::state_selector "logistic") fitted on the events
// `idx`, with balanced class weights over all angles' events.
Result<LogisticRegression> FitLogisticSelector(const std::vector<ChangeEvent>& events,
                                               const std::vector<int>& idx,
                                               const TrainingOptions& options) {
  const int dims = static_cast<int>(events[idx.front()].inputs.size()) + 2 * kNumAngles;
  Eigen::MatrixXd x(static_cast<int>(idx.size()), dims);
  std::vector<int> y(idx.size());
  for (int k = 0; k < static_cast<int>(idx.size()); ++k) {
    const ChangeEvent& e = events[idx[k]];
    x.row(k) = SelectorFeatures(e.angle, e.prev_state, e.inputs).transpose();
    y[k] = static_cast<int>(e.state);
  }
  LogisticOptions lo;
  lo.l2 = options.logistic_l2;
  return LogisticRegression::Fit(x, y, kNumStates, lo);
}

// Balanced accuracy of the logistic selector's most likely state in a leave-one-clip-out
// over the training clips (pooled confusion over the held-out clips).
Result<double> LogisticHeldoutBalancedAccuracy(const std::vector<ChangeEvent>& events,
                                               const std::vector<int>& clip_of, int num_clips,
                                               const TrainingOptions& options) {
  std::array<std::array<int64_t, kNumStates>, kNumStates> counts{};
  for (int held = 0; held < num_clips; ++held) {
    std::vector<int> train, test;
    for (int i = 0; i < static_cast<int>(events.size()); ++i) {
      (clip_of[i] == held ? test : train).push_back(i);
    }
    if (test.empty() || train.empty()) continue;
    HW_ASSIGN_OR_RETURN(const LogisticRegression lr, FitLogisticSelector(events, train, options));
    for (int i : test) {
      const ChangeEvent& e = events[i];
      const Eigen::VectorXd lp = lr.LogPosterior(SelectorFeatures(e.angle, e.prev_state, e.inputs));
      int arg = 0;
      lp.maxCoeff(&arg);
      ++counts[static_cast<int>(e.state)][arg];
    }
  }
  return BalancedAccuracyOf(counts);
}

// TrainingOptions::transition "select": for each clip of the training set, the state-selection
// models (with the pooling and components already chosen per state), priors and transitions
// are refitted on the other clips; each candidate weight predicts the most likely state of the
// held-out clip's events; the weight with the highest balanced accuracy (pooled over the
// held-out clips) wins, ties to the smaller weight.
Result<TransitionSelection> SelectTransitionWeight(
    const std::vector<ChangeEvent>& events, const std::vector<int>& clip_of, int num_clips,
    const std::array<InputModelSelection, kNumStates>& choices, int u_dims,
    const TrainingOptions& options, uint64_t seed) {
  const int n = static_cast<int>(events.size());
  // log_lik: log p(u | s) + log prior_angle(s) - log prior_pooled(s), the decision score
  // without the transition term (see TemplateModel::DecisionScores).
  std::vector<std::array<double, kNumStates>> log_lik(n), log_ratio(n);
  std::vector<Status> errors(num_clips);
  ParallelFor(num_clips, options.threads, [&](int64_t held) {
    std::vector<int> train_all, test;
    std::array<std::vector<int>, kNumStates> train;
    for (int i = 0; i < n; ++i) {
      if (clip_of[i] == held) {
        test.push_back(i);
      } else {
        train_all.push_back(i);
        train[static_cast<int>(events[i].state)].push_back(i);
      }
    }
    if (test.empty() || train_all.empty()) return;
    for (int s = 0; s < kNumStates; ++s) {
      Eigen::VectorXd pm;
      Eigen::MatrixXd pc;
      InputPool(events, train[s], train_all, u_dims, options.covariance_floor_relative, &pm, &pc);
      auto models =
          FitInputModels(events, train[s], choices[s], pm, pc, options,
                         gmm::Rng::DeriveSeed(seed, static_cast<uint64_t>(held * kNumStates + s)));
      if (!models.ok()) {
        errors[held] = models.status();
        return;
      }
      for (int i : test) log_lik[i][s] = (*models)[events[i].angle].LogDensity(events[i].inputs);
    }
    std::array<std::array<double, kNumStates>, kNumAngles> prior;
    std::array<TransitionMatrix, kNumAngles> transition;
    StatePriorsAndTransitions(events, train_all, &prior, &transition);
    const std::array<double, kNumStates> pooled = PooledPrior(events, train_all);
    for (int i : test) {
      const ChangeEvent& e = events[i];
      for (int s = 0; s < kNumStates; ++s) {
        log_lik[i][s] += std::log(prior[e.angle][s]) - std::log(pooled[s]);
        log_ratio[i][s] = TransitionTerm(transition[e.angle], prior[e.angle], e.prev_state, s, 1.0);
      }
    }
  });
  for (const Status& st : errors) HW_RETURN_IF_ERROR(st);
  TransitionSelection best;
  double best_score = -1;
  for (double w : kTransitionWeights) {
    std::array<std::array<int64_t, kNumStates>, kNumStates> counts{};
    for (int i = 0; i < n; ++i) {
      int arg = 0;
      double mx = -std::numeric_limits<double>::infinity();
      for (int s = 0; s < kNumStates; ++s) {
        const double v = log_lik[i][s] + w * log_ratio[i][s];
        if (v > mx) {
          mx = v;
          arg = s;
        }
      }
      ++counts[static_cast<int>(events[i].state)][arg];
    }
    const double score = BalancedAccuracyOf(counts);
    best.heldout_balanced_accuracy.emplace_back(w, score);
    if (score > best_score) {
      best_score = score;
      best.weight = w;
    }
  }
  return best;
}

}  // namespace

const std::vector<std::string>& KnownInputNames() {
  static const std::vector<std::string> kNames = {"prev_log_duration",
                                                  "prev_log_amplitude",
                                                  "signed_position",
                                                  "other_log_duration",
                                                  "other_log_amplitude",
                                                  "other_phase",
                                                  "log_energy",
                                                  "d_log_energy",
                                                  "loudness",
                                                  "log_f0",
                                                  "voicing",
                                                  "log_energy_ahead",
                                                  "voicing_ahead"};
  return kNames;
}

Eigen::VectorXd SelectorFeatures(int angle, int prev_state, const Eigen::VectorXd& u) {
  HW_CHECK(angle >= 0 && angle < kNumAngles) << "angle " << angle;
  HW_CHECK(prev_state >= -1 && prev_state < kNumStates) << "prev_state " << prev_state;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(u.size() + 2 * kNumAngles);
  x.head(u.size()) = u;
  x[u.size() + angle] = 1.0;
  if (prev_state >= 0) x[u.size() + kNumAngles + prev_state] = 1.0;
  return x;
}

std::vector<std::string> DefaultInputs() {
  return {"prev_log_duration", "prev_log_amplitude", "signed_position", "log_energy", "log_f0"};
}

Status ValidateTrainingOptions(const TrainingOptions& o) {
  if (o.inputs.empty()) return InvalidInput("", "the model needs at least one input");
  for (const std::string& name : o.inputs) {
    const auto& known = KnownInputNames();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      return InvalidInput("", "unknown model input '" + name + "'", "use one of: " + list);
    }
    if (std::count(o.inputs.begin(), o.inputs.end(), name) > 1) {
      return InvalidInput("", "model input '" + name + "' is listed twice");
    }
  }
  if (o.thresholds != "stable_fit" && o.thresholds != "fit" && o.thresholds != "hadar") {
    return InvalidInput("", "unknown threshold method '" + o.thresholds + "'",
                        "use 'stable_fit', 'fit' or 'hadar'");
  }
  if (o.threshold_scope != "pooled" && o.threshold_scope != "angle" &&
      o.threshold_scope != "select") {
    return InvalidInput("", "unknown threshold scope '" + o.threshold_scope + "'",
                        "use 'pooled', 'angle' or 'select'");
  }
  if (o.transition != "none" && o.transition != "markov" && o.transition != "select") {
    return InvalidInput("", "unknown transition term '" + o.transition + "'",
                        "use 'none', 'markov' or 'select'");
  }
  if (o.state_selector != "gmm" && o.state_selector != "logistic" && o.state_selector != "select") {
    return InvalidInput("", "unknown state selector '" + o.state_selector + "'",
                        "use 'gmm', 'logistic' or 'select'");
  }
  if (!(o.logistic_l2 > 0) || !std::isfinite(o.logistic_l2)) {
    return InvalidInput("", "logistic_l2 must be finite and > 0");
  }
  if (o.input_model != "angle" && o.input_model != "pooled" && o.input_model != "select") {
    return InvalidInput("", "unknown input model '" + o.input_model + "'",
                        "use 'angle', 'pooled' or 'select'");
  }
  if (o.duration_components < 1 || o.amplitude_components < 1 || o.input_components < 1) {
    return InvalidInput("", "mixture component counts must be >= 1");
  }
  if (!(o.shrinkage_samples >= 0) || o.min_samples_per_component < 1 ||
      !(o.covariance_floor_relative > 0)) {
    return InvalidInput("",
                        "shrinkage_samples must be >= 0, min_samples_per_component >= 1 "
                        "and covariance_floor_relative > 0");
  }
  if (!(o.segmentation.min_excursion_rad > 0)) {
    return InvalidInput("", "segmentation min_excursion_rad must be > 0");
  }
  return Status::Ok();
}

FeatureNormalisation ComputeNormalisation(const features::FeatureTrack& track) {
  FeatureNormalisation n;
  const MeanSd e = Moments(track.log_energy_smooth, nullptr);
  const MeanSd de = Moments(track.d_log_energy_smooth, nullptr);
  const MeanSd l = Moments(track.loudness_smooth, nullptr);
  bool any_voiced = false;
  for (uint8_t v : track.voiced) any_voiced = any_voiced || v != 0;
  const MeanSd f = Moments(track.log_f0_interp, any_voiced ? &track.voiced : nullptr);
  n.log_energy_mean = e.mean;
  n.log_energy_sd = e.sd;
  n.d_log_energy_mean = de.mean;
  n.d_log_energy_sd = de.sd;
  n.loudness_mean = l.mean;
  n.loudness_sd = l.sd;
  n.log_f0_mean = f.mean;
  n.log_f0_sd = f.sd;
  return n;
}

Eigen::VectorXd ComputeInputs(const std::vector<std::string>& inputs, int angle,
                              const std::array<AngleContext, kNumAngles>& context,
                              const features::FeatureTrack& track, const FeatureNormalisation& norm,
                              int64_t frame, double min_amplitude_rad) {
  int width = 0;
  for (const auto& name : inputs) width += InputWidth(name);
  Eigen::VectorXd u(width);
  int i = 0;
  const Template& self = context[angle].current;
  const double min_d = 1e-3;
  for (const auto& name : inputs) {
    if (name == "prev_log_duration") {
      u[i++] = SafeLog(self.duration_s, min_d);
    } else if (name == "prev_log_amplitude") {
      u[i++] = SafeLog(self.amplitude, min_amplitude_rad);
    } else if (name == "signed_position") {
      // The new move goes against the ended one (Eq. 18 alternation).
      const double new_direction = self.direction > 0 ? -1.0 : 1.0;
      u[i++] = new_direction * self.end_value;
    } else if (name == "other_log_duration" || name == "other_log_amplitude" ||
               name == "other_phase") {
      for (int j = 0; j < kNumAngles; ++j) {
        if (j == angle) continue;
        const AngleContext& c = context[j];
        if (name == "other_log_duration") {
          u[i++] = SafeLog(c.current.duration_s, min_d);
        } else if (name == "other_log_amplitude") {
          u[i++] = SafeLog(c.current.amplitude, min_amplitude_rad);
        } else {
          u[i++] = std::clamp(c.phase, 0.0, 1.0);
        }
      }
    } else if (name == "log_energy") {
      u[i++] = (At(track.log_energy_smooth, frame) - norm.log_energy_mean) / norm.log_energy_sd;
    } else if (name == "d_log_energy") {
      u[i++] =
          (At(track.d_log_energy_smooth, frame) - norm.d_log_energy_mean) / norm.d_log_energy_sd;
    } else if (name == "loudness") {
      u[i++] = (At(track.loudness_smooth, frame) - norm.loudness_mean) / norm.loudness_sd;
    } else if (name == "log_f0") {
      u[i++] = (At(track.log_f0_interp, frame) - norm.log_f0_mean) / norm.log_f0_sd;
    } else if (name == "voicing") {
      u[i++] = At(track.voicing_prob, frame);
    } else if (name == "log_energy_ahead" || name == "voicing_ahead") {
      const int64_t last = std::min<int64_t>(frame + kAheadFrames, track.size() - 1);
      double sum = 0;
      int64_t count = 0;
      for (int64_t k = std::max<int64_t>(frame, 0); k <= last; ++k, ++count) {
        const bool voiced = k < static_cast<int64_t>(track.voiced.size()) && track.voiced[k] != 0;
        sum += name == "voicing_ahead" ? (voiced ? 1.0 : 0.0) : At(track.log_energy_smooth, k);
      }
      const double mean = count > 0 ? sum / static_cast<double>(count) : 0.0;
      u[i++] = name == "voicing_ahead" ? mean : (mean - norm.log_energy_mean) / norm.log_energy_sd;
    } else {
      HW_CHECK(false) << "unknown input " << name;
    }
  }
  HW_CHECK_EQ(i, width);
  return u;
}

RotationCurve CentreMotion(const RotationCurve& motion) {
  RotationCurve out = motion;
  if (motion.empty()) return out;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& r : motion.r) mean += r;
  mean /= static_cast<double>(motion.size());
  for (Vec3& r : out.r) r -= mean;
  return out;
}

ClipEvents ExtractEvents(const TrainingClip& clip, const std::vector<std::string>& inputs,
                         motion::TemplateShape shape, const motion::SegmentationOptions& seg,
                         const AngleThresholds& thresholds) {
  ClipEvents out;
  const RotationCurve centred = CentreMotion(clip.motion);
  out.templates = motion::SegmentCurve(centred, seg);
  const FeatureNormalisation norm = ComputeNormalisation(clip.features);
  const double rate = clip.features.rate_hz > 0 ? clip.features.rate_hz : 100.0;
  for (int a = 0; a < kNumAngles; ++a) {
    const auto& tl = out.templates[a];
    for (size_t i = 1; i < tl.size(); ++i) {
      const Template& t = tl[i];
      if (t.boundary || !(t.duration_s > 0)) continue;
      const double tau = t.start_s;
      std::array<AngleContext, kNumAngles> ctx;
      for (int j = 0; j < kNumAngles; ++j) {
        if (j == a) {
          ctx[j].current = tl[i - 1];
          ctx[j].phase = 1.0;
          continue;
        }
        const auto& other = out.templates[j];
        if (other.empty()) continue;
        const Template& c = other[ActiveTemplate(other, tau)];
        ctx[j].current = c;
        ctx[j].phase = c.duration_s > 0 ? (tau - c.start_s) / c.duration_s : 0.0;
      }
      ChangeEvent e;
      e.angle = a;
      e.time_s = tau;
      e.state = motion::StateOf(motion::TemplateFrequencyHz(t, shape), thresholds[a]);
      const Template& ended = tl[i - 1];
      if (!ended.boundary && ended.duration_s > 0) {
        e.prev_state = static_cast<int>(
            motion::StateOf(motion::TemplateFrequencyHz(ended, shape), thresholds[a]));
      }
      e.log_duration = std::log(t.duration_s);
      e.log_amplitude = SafeLog(t.amplitude, seg.min_excursion_rad);
      e.inputs =
          ComputeInputs(inputs, a, ctx, clip.features, norm,
                        static_cast<int64_t>(std::llround(tau * rate)), seg.min_excursion_rad);
      out.events.push_back(std::move(e));
    }
  }
  std::stable_sort(out.events.begin(), out.events.end(),
                   [](const ChangeEvent& x, const ChangeEvent& y) {
                     return x.time_s < y.time_s || (x.time_s == y.time_s && x.angle < y.angle);
                   });
  return out;
}

Result<TemplateModel> TemplateModel::Train(const std::vector<TrainingClip>& clips,
                                           const TrainingOptions& options) {
  HW_RETURN_IF_ERROR(ValidateTrainingOptions(options));
  if (clips.empty()) return InvalidInput("", "no training clips", "add items to the corpus");
  if (options.threshold_scope != "select") return TrainWithScope(clips, options, false);
  // "select": a model per scope; the one whose held-out balanced accuracy over the training
  // clips (that of the state selector in use: heldout_score_) is higher wins, ties to pooled.
  std::vector<std::pair<std::string, double>> scores;
  std::optional<TemplateModel> best;
  double best_score = -2;
  for (const char* scope : {"pooled", "angle"}) {
    TrainingOptions o = options;
    o.threshold_scope = scope;
    HW_ASSIGN_OR_RETURN(TemplateModel m, TrainWithScope(clips, o, true));
    scores.emplace_back(scope, m.heldout_score_);
    if (m.heldout_score_ > best_score) {
      best_score = m.heldout_score_;
      best = std::move(m);
    }
  }
  HW_CHECK(best.has_value());
  best->selected_threshold_scope_ = best->options_.threshold_scope;
  best->options_.threshold_scope = "select";
  best->threshold_scope_scores_ = std::move(scores);
  return std::move(*best);
}

Result<TemplateModel> TemplateModel::TrainWithScope(const std::vector<TrainingClip>& clips,
                                                    const TrainingOptions& options,
                                                    bool need_score) {
  TemplateModel m;
  m.options_ = options;
  m.selected_threshold_scope_ = options.threshold_scope;
  m.shape_ = options.shape.value_or(motion::DefaultTemplateShape());
  m.options_.shape = m.shape_;

  // Stage 1-2: templates, frequencies, thresholds, position ranges.
  std::vector<double> freqs;
  std::array<std::vector<double>, kNumAngles> angle_freqs;
  std::array<double, kNumAngles> pos_lo, pos_hi;
  pos_lo.fill(std::numeric_limits<double>::infinity());
  pos_hi.fill(-std::numeric_limits<double>::infinity());
  for (const TrainingClip& clip : clips) {
    if (clip.motion.size() < 2) {
      return InvalidInput(clip.id, "motion has fewer than 2 frames");
    }
    const RotationCurve centred = CentreMotion(clip.motion);
    for (const Vec3& r : centred.r) {
      for (int a = 0; a < kNumAngles; ++a) {
        pos_lo[a] = std::min(pos_lo[a], r[a]);
        pos_hi[a] = std::max(pos_hi[a], r[a]);
      }
    }
    const auto tl = motion::SegmentCurve(centred, options.segmentation);
    for (int a = 0; a < kNumAngles; ++a) {
      for (const Template& t : tl[a]) {
        if (!t.boundary && t.duration_s > 0) {
          freqs.push_back(motion::TemplateFrequencyHz(t, m.shape_));
          angle_freqs[a].push_back(freqs.back());
        }
      }
    }
  }
  auto fit_thresholds = [&](const std::vector<double>& f) -> Result<motion::StateThresholds> {
    if (options.thresholds == "hadar") return motion::HadarThresholds();
    motion::MixtureOptions mo;
    mo.start = options.thresholds == "stable_fit" ? motion::MixtureStart::kQuantiles
                                                  : motion::MixtureStart::kGrid;
    auto th = motion::FitStateThresholds(f, mo);
    if (!th.ok()) {
      return InvalidInput("", "cannot fit state thresholds: " + th.status().message(),
                          "use more training motion or --thresholds hadar");
    }
    return *th;
  };
  HW_ASSIGN_OR_RETURN(m.thresholds_, fit_thresholds(freqs));
  m.angle_thresholds_.fill(m.thresholds_);
  if (options.threshold_scope == "angle") {
    for (int a = 0; a < kNumAngles; ++a) {
      HW_ASSIGN_OR_RETURN(m.angle_thresholds_[a], fit_thresholds(angle_freqs[a]));
    }
  }

  // Stage 3: tuples.
  std::vector<ChangeEvent> events;
  std::vector<int> clip_of;
  for (int c = 0; c < static_cast<int>(clips.size()); ++c) {
    ClipEvents ce = ExtractEvents(clips[c], options.inputs, m.shape_, options.segmentation,
                                  m.angle_thresholds_);
    for (auto& e : ce.events) {
      events.push_back(std::move(e));
      clip_of.push_back(c);
    }
  }
  if (events.size() < 6) {
    return InvalidInput(
        "", "only " + std::to_string(events.size()) + " template changes in the training motion",
        "use more (or more expressive) motion");
  }
  const int u_dims = static_cast<int>(events[0].inputs.size());

  // Rows per (angle, state) and per state over all angles, as [log a, log d, u].
  std::array<std::array<std::vector<int>, kNumStates>, kNumAngles> index;
  std::array<std::vector<int>, kNumStates> by_state;
  for (int i = 0; i < static_cast<int>(events.size()); ++i) {
    const int s = static_cast<int>(events[i].state);
    index[events[i].angle][s].push_back(i);
    by_state[s].push_back(i);
  }
  auto rows_of = [&](const std::vector<int>& idx) {
    Eigen::MatrixXd r(static_cast<int>(idx.size()), 2 + u_dims);
    for (int k = 0; k < static_cast<int>(idx.size()); ++k) {
      const ChangeEvent& e = events[idx[k]];
      r(k, 0) = e.log_amplitude;
      r(k, 1) = e.log_duration;
      r.row(k).tail(u_dims) = e.inputs.transpose();
    }
    return r;
  };
  std::vector<int> all(events.size());
  std::iota(all.begin(), all.end(), 0);
  const Eigen::MatrixXd all_rows = rows_of(all);

  // Pooled Gaussians per state (all angles), or over everything for a near-empty state.
  std::array<Eigen::VectorXd, kNumStates> pool_mean;
  std::array<Eigen::MatrixXd, kNumStates> pool_cov;
  std::array<Eigen::MatrixXd, kNumStates> pool_rows;
  for (int s = 0; s < kNumStates; ++s) {
    pool_rows[s] =
        static_cast<int>(by_state[s].size()) >= u_dims + 4 ? rows_of(by_state[s]) : all_rows;
    PooledGaussian(pool_rows[s], options.covariance_floor_relative, &pool_mean[s], &pool_cov[s]);
  }

  // Stage 4a: the state-selection models p(u | s), per state: pooling and component count
  // fixed by the options or chosen by held-out likelihood over the training clips.
  const std::vector<int> u_cols = [&] {
    std::vector<int> c(u_dims);
    std::iota(c.begin(), c.end(), 2);
    return c;
  }();
  std::array<std::array<gmm::Gmm, kNumAngles>, kNumStates> input_models;
  std::vector<Status> input_errors(kNumStates);
  ParallelFor(kNumStates, options.threads, [&](int64_t task) {
    const int s = static_cast<int>(task);
    const uint64_t seed = gmm::Rng::DeriveSeed(options.seed, 1000 + static_cast<uint64_t>(s));
    InputModelSelection choice;
    choice.pooling = options.input_model == "pooled" ? "pooled" : "angle";
    choice.components = options.input_components;
    if (options.input_model == "select" && clips.size() >= 2) {
      auto selected = SelectInputModel(events, clip_of, static_cast<int>(clips.size()), s, u_dims,
                                       options, seed);
      if (!selected.ok()) {
        input_errors[s] = selected.status();
        return;
      }
      choice = std::move(*selected);
    }
    auto models = FitInputModels(events, by_state[s], choice, SelectEntries(pool_mean[s], u_cols),
                                 SelectBlock(pool_cov[s], u_cols), options, seed + 1);
    if (!models.ok()) {
      input_errors[s] = models.status();
      return;
    }
    input_models[s] = std::move(*models);
    m.input_selection_[s] = std::move(choice);
  });
  for (int s = 0; s < kNumStates; ++s) {
    if (!input_errors[s].ok()) {
      return input_errors[s].WithContext(
          "state-selection model, state " +
          std::string(motion::MotionStateName(static_cast<MotionState>(s))));
    }
  }

  // Stage 4b: the nine (angle, state) emission fits, in parallel, each with its own seed.
  std::vector<Status> errors(kNumAngles * kNumStates);
  ParallelFor(kNumAngles * kNumStates, options.threads, [&](int64_t task) {
    const int a = static_cast<int>(task / kNumStates);
    const int s = static_cast<int>(task % kNumStates);
    const Eigen::MatrixXd rows = rows_of(index[a][s]);
    const Eigen::MatrixXd& range_rows = rows.rows() >= 2 ? rows : pool_rows[s];
    StateModel& sm = m.angles_[a].states[s];
    sm.samples = rows.rows();
    sm.shrinkage_weight =
        static_cast<double>(sm.samples) /
        (static_cast<double>(sm.samples) + std::max(options.shrinkage_samples, 1e-12));
    sm.min_log_amplitude = range_rows.col(0).minCoeff();
    sm.max_log_amplitude = range_rows.col(0).maxCoeff();
    sm.min_log_duration = range_rows.col(1).minCoeff();
    sm.max_log_duration = range_rows.col(1).maxCoeff();
    const uint64_t seed = gmm::Rng::DeriveSeed(options.seed, static_cast<uint64_t>(task) * 3);
    // Duration model p(log d, u | s): the trailing u_dims + 1 columns.
    std::vector<int> du_cols(u_dims + 1);
    std::iota(du_cols.begin(), du_cols.end(), 1);
    auto duration = FitShrunk(SelectColumns(rows, du_cols), SelectEntries(pool_mean[s], du_cols),
                              SelectBlock(pool_cov[s], du_cols), options.duration_components,
                              options, seed + 1);
    auto amplitude =
        FitShrunk(rows, pool_mean[s], pool_cov[s], options.amplitude_components, options, seed + 2);
    if (!duration.ok() || !amplitude.ok()) {
      errors[task] = !duration.ok() ? duration.status() : amplitude.status();
      return;
    }
    sm.input_model = input_models[s][a];
    sm.duration_model = std::move(*duration);
    sm.amplitude_model = std::move(*amplitude);
  });
  for (int task = 0; task < kNumAngles * kNumStates; ++task) {
    if (!errors[task].ok()) {
      return errors[task].WithContext(
          "angle " + std::to_string(task / kNumStates) + ", state " +
          std::string(motion::MotionStateName(static_cast<MotionState>(task % kNumStates))));
    }
  }

  // Stage 5: priors, transitions and their weight, ranges, typical values.
  {
    std::array<std::array<double, kNumStates>, kNumAngles> prior;
    std::array<TransitionMatrix, kNumAngles> transition;
    StatePriorsAndTransitions(events, all, &prior, &transition);
    for (int a = 0; a < kNumAngles; ++a) {
      m.angles_[a].state_prior = prior[a];
      m.angles_[a].transition = transition[a];
    }
    m.transition_selection_ = TransitionSelection{};
    m.transition_selection_.weight = options.transition == "none" ? 0.0 : 1.0;
  }
  // Stage 5-6: the held-out scores of the selectors (only those some choice needs), the
  // transition weight, the selector.
  const bool inner = clips.size() >= 2;
  const bool select_selector = options.state_selector == "select" && inner;
  const bool score_gmm = inner && (options.transition == "select" || select_selector ||
                                   (need_score && options.state_selector == "gmm"));
  const bool score_logistic =
      inner && (select_selector || (need_score && options.state_selector == "logistic"));
  double gmm_score = -1, logistic_score = -1;
  if (score_gmm) {
    HW_ASSIGN_OR_RETURN(
        TransitionSelection ts,
        SelectTransitionWeight(events, clip_of, static_cast<int>(clips.size()), m.input_selection_,
                               u_dims, options, gmm::Rng::DeriveSeed(options.seed, 2000)));
    // The GMM selector's score: that of its best weight among those the options allow.
    for (const auto& [w, ba] : ts.heldout_balanced_accuracy) {
      if (options.transition == "select" || w == m.transition_selection_.weight) {
        gmm_score = std::max(gmm_score, ba);
      }
    }
    if (options.transition == "select") m.transition_selection_ = std::move(ts);
  }
  if (score_logistic) {
    HW_ASSIGN_OR_RETURN(
        logistic_score,
        LogisticHeldoutBalancedAccuracy(events, clip_of, static_cast<int>(clips.size()), options));
  }
  m.selector_selection_ = StateSelectorSelection{};
  m.selector_selection_.selected = options.state_selector == "logistic" ? "logistic" : "gmm";
  if (select_selector) {
    m.selector_selection_.heldout_balanced_accuracy = {{"gmm", gmm_score},
                                                       {"logistic", logistic_score}};
    if (logistic_score > gmm_score) m.selector_selection_.selected = "logistic";
  }
  m.heldout_score_ = m.selector_selection_.selected == "logistic" ? logistic_score : gmm_score;
  if (m.selector_selection_.selected == "logistic") {
    HW_ASSIGN_OR_RETURN(m.logistic_, FitLogisticSelector(events, all, options));
  }
  for (int a = 0; a < kNumAngles; ++a) {
    AngleModel& am = m.angles_[a];
    am.min_position_rad = pos_lo[a];
    am.max_position_rad = pos_hi[a];
    std::vector<double> ld, la;
    for (const ChangeEvent& e : events) {
      if (e.angle != a) continue;
      ld.push_back(e.log_duration);
      la.push_back(e.log_amplitude);
    }
    if (ld.empty()) {
      for (const ChangeEvent& e : events) {
        ld.push_back(e.log_duration);
        la.push_back(e.log_amplitude);
      }
    }
    std::nth_element(ld.begin(), ld.begin() + ld.size() / 2, ld.end());
    std::nth_element(la.begin(), la.begin() + la.size() / 2, la.end());
    am.typical_log_duration = ld[ld.size() / 2];
    am.typical_log_amplitude = la[la.size() / 2];
  }
  for (const ChangeEvent& e : events) ++m.training_state_counts_[static_cast<int>(e.state)];
  m.BuildConditioners();
  return m;
}

void TemplateModel::BuildConditioners() {
  for (int a = 0; a < kNumAngles; ++a) {
    for (int s = 0; s < kNumStates; ++s) {
      const StateModel& sm = angles_[a].states[s];
      const int du = sm.duration_model.dims();
      const int da = sm.amplitude_model.dims();
      std::vector<int> u_in_d(du - 1), du_in_a(da - 1);
      std::iota(u_in_d.begin(), u_in_d.end(), 1);
      std::iota(du_in_a.begin(), du_in_a.end(), 1);
      conditioners_[a][s].duration = gmm::GmmConditioner(sm.duration_model, u_in_d);
      conditioners_[a][s].amplitude = gmm::GmmConditioner(sm.amplitude_model, du_in_a);
    }
  }
}

std::array<double, kNumStates> TemplateModel::StateLogLikelihoods(int angle,
                                                                  const Eigen::VectorXd& u) const {
  std::array<double, kNumStates> ll{};
  for (int s = 0; s < kNumStates; ++s) ll[s] = angles_[angle].states[s].input_model.LogDensity(u);
  return ll;
}

std::array<double, kNumStates> TemplateModel::StateEvidence(int angle, int prev_state,
                                                            const Eigen::VectorXd& u) const {
  HW_CHECK(prev_state >= -1 && prev_state < kNumStates) << "prev_state " << prev_state;
  auto ll = StateLogLikelihoods(angle, u);
  const AngleModel& am = angles_[angle];
  for (int s = 0; s < kNumStates; ++s) {
    ll[s] += TransitionTerm(am.transition, am.state_prior, prev_state, s, transition_weight());
  }
  return ll;
}

std::array<double, kNumStates> TemplateModel::PooledStatePrior() const {
  std::array<double, kNumStates> p{};
  double n = 0;
  for (int s = 0; s < kNumStates; ++s) n += static_cast<double>(training_state_counts_[s]);
  for (int s = 0; s < kNumStates; ++s) {
    p[s] = (static_cast<double>(training_state_counts_[s]) + 1.0) / (n + kNumStates);
  }
  return p;
}

std::array<double, kNumStates> TemplateModel::DecisionScores(int angle, int prev_state,
                                                             const Eigen::VectorXd& u) const {
  if (logistic_.has_value()) {
    const Eigen::VectorXd lp = logistic_->LogPosterior(SelectorFeatures(angle, prev_state, u));
    return {lp[0], lp[1], lp[2]};
  }
  auto d = StateEvidence(angle, prev_state, u);
  const auto pooled = PooledStatePrior();
  for (int s = 0; s < kNumStates; ++s) {
    d[s] += std::log(angles_[angle].state_prior[s]) - std::log(pooled[s]);
  }
  return d;
}

MotionState TemplateModel::MostLikelyState(int angle, int prev_state,
                                           const Eigen::VectorXd& u) const {
  const auto d = DecisionScores(angle, prev_state, u);
  return static_cast<MotionState>(std::max_element(d.begin(), d.end()) - d.begin());
}

std::array<double, kNumStates> TemplateModel::StatePosterior(int angle, int prev_state,
                                                             const Eigen::VectorXd& u) const {
  std::array<double, kNumStates> lp{};
  double mx = -std::numeric_limits<double>::infinity();
  if (logistic_.has_value()) {
    // The regression's posterior assumes equal state proportions; p(s | x) ∝ p_w(s | x) pi_s.
    const auto d = DecisionScores(angle, prev_state, u);
    const auto pooled = PooledStatePrior();
    for (int s = 0; s < kNumStates; ++s) {
      lp[s] = d[s] + std::log(pooled[s]);
      mx = std::max(mx, lp[s]);
    }
  } else {
    const auto ll = StateEvidence(angle, prev_state, u);
    for (int s = 0; s < kNumStates; ++s) {
      lp[s] = std::log(angles_[angle].state_prior[s]) + ll[s];
      mx = std::max(mx, lp[s]);
    }
  }
  std::array<double, kNumStates> p{};
  double total = 0;
  for (int s = 0; s < kNumStates; ++s) {
    p[s] = std::isfinite(mx) ? std::exp(lp[s] - mx) : angles_[angle].state_prior[s];
    total += p[s];
  }
  for (double& x : p) x /= total;
  return p;
}

Result<RotationCurve> TemplateModel::Synthesize(const features::FeatureTrack& track,
                                                const SynthesisOptions& options,
                                                SynthesisTrace* trace) const {
  if (track.size() == 0) {
    return InvalidInput(track.rate_hz > 0 ? "" : "", "the feature track is empty",
                        "give audio of at least 25 ms");
  }
  if (!(track.rate_hz > 0)) return InvalidInput("", "feature track rate must be > 0");
  if (!std::isfinite(options.amplitude_scale) || options.amplitude_scale < 0) {
    return InvalidInput("", "amplitude scale must be finite and >= 0");
  }
  if (!options.start_pose_rad.allFinite()) return InvalidInput("", "start pose is not finite");
  const int64_t n = track.size();
  const double rate = track.rate_hz;
  const double end_s = static_cast<double>(n - 1) / rate;
  const FeatureNormalisation norm = ComputeNormalisation(track);
  const double min_amp = min_amplitude_rad();
  gmm::Rng rng(options.seed);

  std::array<std::vector<Template>, kNumAngles> tl;
  std::array<std::vector<MotionState>, kNumAngles> states;
  std::array<double, kNumAngles> next_change{};
  std::array<int, kNumAngles> prev_state;
  prev_state.fill(-1);  // the held start has no state
  for (int a = 0; a < kNumAngles; ++a) {
    // A held start: value 0, a typical duration, a random phase, a random first direction,
    // so the three clocks do not tick together.
    Template t0;
    t0.duration_s = std::exp(angles_[a].typical_log_duration);
    t0.start_s = -rng.Uniform() * t0.duration_s;
    t0.amplitude = 0.0;
    t0.direction = rng.Uniform() < 0.5 ? 1 : -1;
    t0.boundary = true;
    tl[a].push_back(t0);
    states[a].push_back(MotionState::kSlow);
    next_change[a] = t0.start_s + t0.duration_s;
  }
  while (true) {
    int a = 0;
    for (int j = 1; j < kNumAngles; ++j) {
      if (next_change[j] < next_change[a]) a = j;
    }
    const double tau = next_change[a];
    if (tau > end_s) break;
    std::array<AngleContext, kNumAngles> ctx;
    for (int j = 0; j < kNumAngles; ++j) {
      ctx[j].current = tl[j].back();
      ctx[j].phase = j == a ? 1.0 : (tau - ctx[j].current.start_s) / ctx[j].current.duration_s;
    }
    const int64_t frame = std::clamp<int64_t>(std::llround(tau * rate), 0, n - 1);
    const Eigen::VectorXd u = ComputeInputs(options_.inputs, a, ctx, track, norm, frame, min_amp);
    int s = 0;
    if (options.state_selection == StateSelection::kMostLikely) {
      s = static_cast<int>(MostLikelyState(a, prev_state[a], u));
    } else {
      const auto p = StatePosterior(a, prev_state[a], u);
      s = rng.Categorical(Eigen::Map<const Eigen::VectorXd>(p.data(), kNumStates));
    }
    const StateModel& sm = angles_[a].states[s];
    const Conditioners& cond = conditioners_[a][s];
    // Duration (1 component), redrawn a few times to stay in the state's band.
    double log_d = 0;
    bool in_band = false;
    for (int attempt = 0; attempt < 8 && !in_band; ++attempt) {
      log_d = cond.duration.Sample(u, rng)[0];
      in_band = log_d >= sm.min_log_duration && log_d <= sm.max_log_duration;
    }
    log_d = std::clamp(log_d, sm.min_log_duration, sm.max_log_duration);
    // Amplitude (3 components) conditioned on the sampled duration and the inputs.
    Eigen::VectorXd given(u.size() + 1);
    given[0] = log_d;
    given.tail(u.size()) = u;
    double log_a = cond.amplitude.Sample(given, rng)[0];
    log_a = std::clamp(log_a, sm.min_log_amplitude, sm.max_log_amplitude);
    double amp = std::exp(log_a);
    // Stay inside the natural range of positions.
    const Template& prev = tl[a].back();
    const int dir = prev.direction > 0 ? -1 : 1;
    const double room = dir > 0 ? angles_[a].max_position_rad - prev.end_value
                                : prev.end_value - angles_[a].min_position_rad;
    amp = std::clamp(amp, 0.0, std::max(room, 0.0));
    Template next = motion::NextTemplate(prev, std::exp(log_d), amp);  // Eq. 3-4
    next.start_s = tau;
    next.boundary = false;
    tl[a].push_back(next);
    states[a].push_back(static_cast<MotionState>(s));
    prev_state[a] = s;
    next_change[a] = tau + next.duration_s;
  }

  RotationCurve curve;
  curve.rate_hz = rate;
  curve.r.assign(n, options.start_pose_rad);
  for (int a = 0; a < kNumAngles; ++a) {
    size_t k = 0;
    const auto& t = tl[a];
    for (int64_t i = 0; i < n; ++i) {
      const double time = static_cast<double>(i) / rate;
      while (k + 1 < t.size() && t[k + 1].start_s <= time) ++k;
      const double v = motion::TemplateValue(t[k], shape_, time - t[k].start_s);
      curve.r[i][a] += options.amplitude_scale * v;
    }
  }
  if (trace != nullptr) {
    trace->templates = std::move(tl);
    trace->states = std::move(states);
  }
  return curve;
}

}  // namespace headwarp::model
