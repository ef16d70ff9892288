// The GMM state selector (StateSelectorKind::kGmm), the paper's generative choice:
//   p(s | s_prev, u) ∝ prior_s (P(s | s_prev) / prior_s)^w p(u | s)
// from the model's own state-selection likelihoods p(u | s) (stage 4), state priors,
// transition matrices and transition weight w (stage 5); it has no parameters of its own.
// Its held-out score is that of the best transition weight the options allow.
#include <algorithm>
#include <cmath>

#include "synth/model/state_selector.h"

namespace headwarp::model {
namespace {

class GmmSelector final : public StateSelector {
 public:
  StateSelectorKind kind() const override { return StateSelectorKind::kGmm; }

  bool needs_transition_scores() const override { return true; }

  Result<double> HeldoutBalancedAccuracy(const SelectorTrainingSet& set) const override {
    HW_CHECK(set.transition_scores != nullptr);
    const Choice<Transition>& transition = set.options.transition;
    const double fixed_weight = transition.is(Transition::kNone) ? 0.0 : 1.0;
    double score = -1;
    for (const auto& [w, ba] : set.transition_scores->heldout_balanced_accuracy) {
      if (transition.is_select() || w == fixed_weight) score = std::max(score, ba);
    }
    return score;
  }

  Status Fit(const SelectorTrainingSet& /*set*/) override { return Status::Ok(); }

  StateScores DecisionScores(const TemplateModel& model, int angle, int prev_state,
                             const Eigen::VectorXd& u) const override {
    StateScores d = model.StateEvidence(angle, prev_state, u);
    const StateScores pooled = model.PooledStatePrior();
    for (int s = 0; s < kNumStates; ++s) {
      d[s] += std::log(model.angle(angle).state_prior[s]) - std::log(pooled[s]);
    }
    return d;
  }

  StateScores LogPosterior(const TemplateModel& model, int angle, int prev_state,
                           const Eigen::VectorXd& u) const override {
    StateScores lp = model.StateEvidence(angle, prev_state, u);
    for (int s = 0; s < kNumStates; ++s) lp[s] += std::log(model.angle(angle).state_prior[s]);
    return lp;
  }
};

}  // namespace

std::unique_ptr<StateSelector> MakeGmmSelector() { return std::make_unique<GmmSelector>(); }

}  // namespace headwarp::model
