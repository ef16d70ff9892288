// The state selector (template_model.h, stage 6): at a template change of `angle`, given the
// state of the ended template (prev_state, -1 when unknown) and the inputs u, the
// distribution of the new template's state. Synthesis samples LogPosterior; the
// most-likely-state analysis and every held-out selection use DecisionScores, whose argmax is
// the balanced-accuracy decision (the posterior divided by the pooled state proportions).
//
// One class per selector, each in its own file:
//   gmm_selector.cpp       StateSelectorKind::kGmm: the generative IOMM choice from the
//                          model's own p(u | s), priors, transitions and weight;
//   logistic_selector.cpp  StateSelectorKind::kLogistic: a class-weighted multinomial
//                          logistic regression (synth/model/logistic.h) on SelectorFeatures.
// Adding a selector: a StateSelectorKind value and its name (training_options.h), its class
// in its own file, and one line in MakeStateSelector (state_selector.cpp).
//
// Training (training.cpp) scores each candidate selector with HeldoutBalancedAccuracy when a
// selection needs it, then Fits the one in use on all training events, after every other
// stage; the model file keeps the selector's own parameters (ParametersJson) under
// state_selector.<its name> (docs/model.md). Internal to synth/model.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/status.h"
#include "synth/model/events.h"
#include "synth/model/model_json.h"
#include "synth/model/template_model.h"
#include "synth/model/training_options.h"

namespace headwarp::model {

using StateScores = std::array<double, kNumStates>;

// What a selector trains on: the change events of all training clips.
struct SelectorTrainingSet {
  const std::vector<ChangeEvent>& events;
  const std::vector<int>& clip_of;  // the training clip of each event
  int num_clips = 0;
  const TrainingOptions& options;
  // Held-out balanced accuracy of the GMM decision per transition weight (heldout.h,
  // SelectTransitionWeight) when training computed it, else nullptr.
  const TransitionSelection* transition_scores = nullptr;
};

class StateSelector {
 public:
  virtual ~StateSelector() = default;
  virtual StateSelectorKind kind() const = 0;

  // Whether HeldoutBalancedAccuracy reads SelectorTrainingSet::transition_scores.
  virtual bool needs_transition_scores() const { return false; }
  // Balanced accuracy of the most likely state in a leave-one-clip-out over the training
  // clips (confusion pooled over the held-out clips).
  virtual Result<double> HeldoutBalancedAccuracy(const SelectorTrainingSet& set) const = 0;
  // Fits the selector's own parameters on all training events.
  virtual Status Fit(const SelectorTrainingSet& set) = 0;

  // log p(s | s_prev, u, angle) - log prior_pooled(s) + const (see TemplateModel::
  // DecisionScores).
  virtual StateScores DecisionScores(const TemplateModel& model, int angle, int prev_state,
                                     const Eigen::VectorXd& u) const = 0;
  // log p(s | s_prev, u, angle) + const.
  virtual StateScores LogPosterior(const TemplateModel& model, int angle, int prev_state,
                                   const Eigen::VectorXd& u) const = 0;

  // Whether the selector has parameters of its own beyond the rest of the model (saved under
  // state_selector.<name>; null there for a model that uses another selector).
  virtual bool has_own_parameters() const { return false; }
  virtual nlohmann::json ParametersJson() const { return nullptr; }
  // Reads ParametersJson back; `path` names the field in errors, u_dims is the input width.
  virtual Status LoadParameters(const nlohmann::json& /*parameters*/, ModelJsonReader& /*reader*/,
                                const std::string& /*path*/, int /*u_dims*/) {
    return Status::Ok();
  }
};

std::unique_ptr<StateSelector> MakeStateSelector(StateSelectorKind kind);

// The selectors' constructors (one per file).
std::unique_ptr<StateSelector> MakeGmmSelector();
std::unique_ptr<StateSelector> MakeLogisticSelector();
// The regression of a logistic selector; nullptr for any other selector.
const LogisticRegression* LogisticSelectorRegression(const StateSelector& selector);

}  // namespace headwarp::model
