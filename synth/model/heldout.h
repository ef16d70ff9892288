// The held-out selections of training (TrainingOptions' "select" choices): each candidate is
// scored in a leave-one-clip-out over the TRAINING clips only, so a model's choices never see
// the clips it is later evaluated on (synth/model/evaluate.h holds out a clip first). The
// selections, in the order training makes them:
//   1. per state, the state-selection model's pooling and component count, by the mean
//      held-out log p(u | s) (SelectInputModel);
//   2. the transition weight w of the GMM selector, by the balanced accuracy of the most
//      likely state of the held-out events (SelectTransitionWeight);
//   3. the state selector, by the same balanced accuracy (StateSelector::
//      HeldoutBalancedAccuracy; training.cpp compares them);
//   4. the threshold scope, by the held-out balanced accuracy of the selector in use
//      (TemplateModel::Train trains one model per scope).
// Ties go to the candidate listed first. Internal to synth/model.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "synth/model/events.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

// Selection 1 for one state: every candidate (pooling x 1..input_components components) is
// scored by the mean held-out log p(u | s) of the state's events (`clip_of` gives each
// event's clip); the best one wins, ties to the simpler candidate (listed first).
Result<InputModelSelection> SelectInputModel(const std::vector<ChangeEvent>& events,
                                             const std::vector<int>& clip_of, int num_clips,
                                             int state, int u_dims, const TrainingOptions& options,
                                             uint64_t seed);

// Selection 2: for each training clip, the state-selection models (with the pooling and
// components already chosen per state), priors and transitions are refitted on the other
// clips; each candidate weight of kTransitionWeights predicts the most likely state of the
// held-out clip's events; the weight with the highest balanced accuracy (pooled over the
// held-out clips) wins, ties to the smaller weight. Every candidate's score is recorded.
Result<TransitionSelection> SelectTransitionWeight(
    const std::vector<ChangeEvent>& events, const std::vector<int>& clip_of, int num_clips,
    const std::array<InputModelSelection, kNumStates>& choices, int u_dims,
    const TrainingOptions& options, uint64_t seed);

}  // namespace headwarp::model
