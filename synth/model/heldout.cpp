#include "synth/model/heldout.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/parallel.h"
#include "core/random.h"
#include "synth/model/fitting.h"

namespace headwarp::model {

Result<InputModelSelection> SelectInputModel(const std::vector<ChangeEvent>& events,
                                             const std::vector<int>& clip_of, int num_clips,
                                             int state, int u_dims, const TrainingOptions& options,
                                             uint64_t seed) {
  std::vector<InputModelSelection> candidates;
  for (InputPooling pooling : AllValues<InputPooling>()) {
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
      HW_ASSIGN_OR_RETURN(const auto models,
                          FitInputModels(events, train, candidates[c], pm, pc, options,
                                         DeriveSeed(seed, static_cast<uint64_t>(c * 1000 + held))));
      for (int i : test) total += models[events[i].angle].LogDensity(events[i].inputs);
      count += static_cast<int64_t>(test.size());
    }
    const double score =
        count > 0 ? total / static_cast<double>(count) : -std::numeric_limits<double>::infinity();
    best.heldout_log_likelihood.emplace_back(
        std::string(Name(candidates[c].pooling)) + "/" + std::to_string(candidates[c].components),
        score);
    if (score > best_score) {
      best_score = score;
      best.pooling = candidates[c].pooling;
      best.components = candidates[c].components;
    }
  }
  return best;
}

Result<TransitionSelection> SelectTransitionWeight(
    const std::vector<ChangeEvent>& events, const std::vector<int>& clip_of, int num_clips,
    const std::array<InputModelSelection, kNumStates>& choices, int u_dims,
    const TrainingOptions& options, uint64_t seed) {
  const int n = static_cast<int>(events.size());
  // log_lik: log p(u | s) + log prior_angle(s) - log prior_pooled(s), the decision score
  // without the transition term (see TemplateModel::DecisionScores).
  std::vector<StatePrior> log_lik(n), log_ratio(n);
  HW_RETURN_IF_ERROR(ParallelFor(num_clips, options.threads, "the training set", [&](int64_t held) {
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
    if (test.empty() || train_all.empty()) return Status::Ok();
    for (int s = 0; s < kNumStates; ++s) {
      Eigen::VectorXd pm;
      Eigen::MatrixXd pc;
      InputPool(events, train[s], train_all, u_dims, options.covariance_floor_relative, &pm, &pc);
      auto models = FitInputModels(events, train[s], choices[s], pm, pc, options,
                                   DeriveSeed(seed, static_cast<uint64_t>(held * kNumStates + s)));
      if (!models.ok()) return models.status();
      for (int i : test) log_lik[i][s] = (*models)[events[i].angle].LogDensity(events[i].inputs);
    }
    std::array<StatePrior, kNumAngles> prior;
    std::array<TransitionMatrix, kNumAngles> transition;
    StatePriorsAndTransitions(events, train_all, &prior, &transition);
    const StatePrior pooled = PooledPrior(events, train_all);
    for (int i : test) {
      const ChangeEvent& e = events[i];
      for (int s = 0; s < kNumStates; ++s) {
        log_lik[i][s] += std::log(prior[e.angle][s]) - std::log(pooled[s]);
        log_ratio[i][s] = TransitionTerm(transition[e.angle], prior[e.angle], e.prev_state, s, 1.0);
      }
    }
    return Status::Ok();
  }));
  TransitionSelection best;
  double best_score = -1;
  for (double w : kTransitionWeights) {
    Confusion counts{};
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

}  // namespace headwarp::model
