// TemplateModel::Train: the stages of template_model.h in order, one function each
// (ModelTrainer), and the threshold-scope selection around them.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <string>

#include "core/check.h"
#include "core/parallel.h"
#include "core/random.h"
#include "synth/model/fitting.h"
#include "synth/model/heldout.h"
#include "synth/model/state_selector.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

using motion::MotionState;
using motion::Template;

namespace {

std::string StateName(int s) {
  return std::string(motion::MotionStateName(static_cast<MotionState>(s)));
}

// The training events of all clips, and how they split by angle and state.
struct EventSet {
  std::vector<ChangeEvent> events;
  std::vector<int> clip_of;  // the clip of each event
  int num_clips = 0;
  int u_dims = 0;
  std::array<std::array<std::vector<int>, kNumStates>, kNumAngles> by_angle_state;
  std::array<std::vector<int>, kNumStates> by_state;  // all angles
  std::vector<int> all;

  // Rows [log a, log d, u] of the events `idx`.
  Eigen::MatrixXd Rows(const std::vector<int>& idx) const {
    Eigen::MatrixXd r(static_cast<int>(idx.size()), 2 + u_dims);
    for (int k = 0; k < static_cast<int>(idx.size()); ++k) {
      const ChangeEvent& e = events[idx[k]];
      r(k, 0) = e.log_amplitude;
      r(k, 1) = e.log_duration;
      r.row(k).tail(u_dims) = e.inputs.transpose();
    }
    return r;
  }
};

// The pooled Gaussian of [log a, log d, u] per state (all angles), over everything for a
// near-empty state: what sparse (angle, state) models are shrunk towards.
struct StatePools {
  std::array<Eigen::VectorXd, kNumStates> mean;
  std::array<Eigen::MatrixXd, kNumStates> cov;
  std::array<Eigen::MatrixXd, kNumStates> rows;
};

Result<motion::StateThresholds> FitThresholds(const std::vector<double>& freqs_hz,
                                              ThresholdMethod method) {
  if (method == ThresholdMethod::kHadar) return motion::HadarThresholds();
  motion::MixtureOptions mo;
  mo.start = method == ThresholdMethod::kStableFit ? motion::MixtureStart::kQuantiles
                                                   : motion::MixtureStart::kGrid;
  auto th = motion::FitStateThresholds(freqs_hz, mo);
  if (!th.ok()) {
    return InvalidInput("", "cannot fit state thresholds: " + th.status().message(),
                        "use more training motion or --thresholds hadar");
  }
  return *th;
}

}  // namespace

// The stages for one threshold scope; each fills its part of the model.
class ModelTrainer {
 public:
  // need_score: compute heldout_score_ even when no option asks for a held-out selection.
  static Result<TemplateModel> Train(const std::vector<TrainingClip>& clips,
                                     const TrainingOptions& options, bool need_score) {
    ModelTrainer t(clips, options);
    HW_RETURN_IF_ERROR(t.FitThresholdsAndRanges());
    HW_RETURN_IF_ERROR(t.CollectEvents());
    t.PoolStates();
    HW_RETURN_IF_ERROR(t.FitInputModelsPerState());
    HW_RETURN_IF_ERROR(t.FitEmissions());
    t.FitPriorsAndTransitions();
    HW_RETURN_IF_ERROR(t.ChooseAndFitSelector(need_score));
    t.FitTypicalValues();
    t.m_.BuildConditioners();
    return std::move(t.m_);
  }

 private:
  ModelTrainer(const std::vector<TrainingClip>& clips, const TrainingOptions& options)
      : clips_(clips), options_(options) {
    m_.options_ = options;
    m_.selected_threshold_scope_ = options.threshold_scope.fixed();
    m_.shape_ = options.shape.value_or(motion::DefaultTemplateShape());
    m_.options_.shape = m_.shape_;
  }

  // Fewer than 2 clips leave nothing to hold out: the "select" choices fall back.
  bool CanHoldOut() const { return clips_.size() >= 2; }

  // Stages 1-2: templates, their frequencies, the thresholds, the natural position ranges.
  Status FitThresholdsAndRanges() {
    std::vector<double> freqs;
    std::array<std::vector<double>, kNumAngles> angle_freqs;
    pos_lo_.fill(std::numeric_limits<double>::infinity());
    pos_hi_.fill(-std::numeric_limits<double>::infinity());
    for (const TrainingClip& clip : clips_) {
      if (clip.motion.size() < 2) return InvalidInput(clip.id, "motion has fewer than 2 frames");
      if (!(clip.features.rate_hz > 0)) {
        return InvalidInput(clip.id, "feature track rate must be > 0");
      }
      const RotationCurve centred = CentreMotion(clip.motion);
      for (const Vec3& r : centred.r) {
        for (int a = 0; a < kNumAngles; ++a) {
          pos_lo_[a] = std::min(pos_lo_[a], r[a]);
          pos_hi_[a] = std::max(pos_hi_[a], r[a]);
        }
      }
      const auto tl = motion::SegmentCurve(centred, options_.segmentation);
      for (int a = 0; a < kNumAngles; ++a) {
        for (const Template& t : tl[a]) {
          if (!t.boundary && t.duration_s > 0) {
            freqs.push_back(motion::TemplateFrequencyHz(t, m_.shape_));
            angle_freqs[a].push_back(freqs.back());
          }
        }
      }
    }
    HW_ASSIGN_OR_RETURN(m_.thresholds_, FitThresholds(freqs, options_.thresholds));
    m_.angle_thresholds_.fill(m_.thresholds_);
    if (m_.selected_threshold_scope_ == ThresholdScope::kAngle) {
      for (int a = 0; a < kNumAngles; ++a) {
        HW_ASSIGN_OR_RETURN(m_.angle_thresholds_[a],
                            FitThresholds(angle_freqs[a], options_.thresholds));
      }
    }
    return Status::Ok();
  }

  // Stage 3: the training tuples of every clip.
  Status CollectEvents() {
    EventSet& es = set_;
    es.num_clips = static_cast<int>(clips_.size());
    for (int c = 0; c < es.num_clips; ++c) {
      ClipEvents ce = ExtractEvents(clips_[c], options_.inputs, m_.shape_, options_.segmentation,
                                    m_.angle_thresholds_);
      for (auto& e : ce.events) {
        es.events.push_back(std::move(e));
        es.clip_of.push_back(c);
      }
    }
    if (es.events.size() < 6) {
      return InvalidInput(
          "",
          "only " + std::to_string(es.events.size()) + " template changes in the training motion",
          "use more (or more expressive) motion");
    }
    es.u_dims = static_cast<int>(es.events[0].inputs.size());
    for (int i = 0; i < static_cast<int>(es.events.size()); ++i) {
      const int s = static_cast<int>(es.events[i].state);
      es.by_angle_state[es.events[i].angle][s].push_back(i);
      es.by_state[s].push_back(i);
    }
    es.all.resize(es.events.size());
    std::iota(es.all.begin(), es.all.end(), 0);
    return Status::Ok();
  }

  void PoolStates() {
    const Eigen::MatrixXd all_rows = set_.Rows(set_.all);
    for (int s = 0; s < kNumStates; ++s) {
      pools_.rows[s] = static_cast<int>(set_.by_state[s].size()) >= set_.u_dims + 4
                           ? set_.Rows(set_.by_state[s])
                           : all_rows;
      PooledGaussian(pools_.rows[s], options_.covariance_floor_relative, &pools_.mean[s],
                     &pools_.cov[s]);
    }
  }

  // Stage 4a: the state-selection models p(u | s), per state: pooling and component count
  // fixed by the options or chosen by held-out likelihood over the training clips.
  Status FitInputModelsPerState() {
    std::vector<int> u_cols(set_.u_dims);
    std::iota(u_cols.begin(), u_cols.end(), 2);
    return ParallelFor(kNumStates, options_.threads, "the training set", [&](int64_t task) {
      const int s = static_cast<int>(task);
      const auto fail = [&](const Status& st) {
        return st.WithContext("state-selection model, state " + StateName(s));
      };
      const uint64_t seed = DeriveSeed(options_.seed, 1000 + static_cast<uint64_t>(s));
      InputModelSelection choice;
      choice.pooling = options_.input_model.value_or(InputPooling::kAngle);
      choice.components = options_.input_components;
      if (options_.input_model.is_select() && CanHoldOut()) {
        auto selected = SelectInputModel(set_.events, set_.clip_of, set_.num_clips, s, set_.u_dims,
                                         options_, seed);
        if (!selected.ok()) return fail(selected.status());
        choice = std::move(*selected);
      }
      auto models = FitInputModels(set_.events, set_.by_state[s], choice,
                                   SelectEntries(pools_.mean[s], u_cols),
                                   SelectBlock(pools_.cov[s], u_cols), options_, seed + 1);
      if (!models.ok()) return fail(models.status());
      input_models_[s] = std::move(*models);
      m_.input_selection_[s] = std::move(choice);
      return Status::Ok();
    });
  }

  // Stage 4b: the nine (angle, state) emission fits, in parallel, each with its own seed.
  Status FitEmissions() {
    const int u_dims = set_.u_dims;
    return ParallelFor(
        kNumAngles * kNumStates, options_.threads, "the training set", [&](int64_t task) {
          const int a = static_cast<int>(task / kNumStates);
          const int s = static_cast<int>(task % kNumStates);
          const Eigen::MatrixXd rows = set_.Rows(set_.by_angle_state[a][s]);
          const Eigen::MatrixXd& range_rows = rows.rows() >= 2 ? rows : pools_.rows[s];
          StateModel& sm = m_.angles_[a].states[s];
          sm.samples = rows.rows();
          sm.shrinkage_weight =
              static_cast<double>(sm.samples) /
              (static_cast<double>(sm.samples) + std::max(options_.shrinkage_samples, 1e-12));
          sm.min_log_amplitude = range_rows.col(0).minCoeff();
          sm.max_log_amplitude = range_rows.col(0).maxCoeff();
          sm.min_log_duration = range_rows.col(1).minCoeff();
          sm.max_log_duration = range_rows.col(1).maxCoeff();
          const uint64_t seed = DeriveSeed(options_.seed, static_cast<uint64_t>(task) * 3);
          // Duration model p(log d, u | s): the trailing u_dims + 1 columns.
          std::vector<int> du_cols(u_dims + 1);
          std::iota(du_cols.begin(), du_cols.end(), 1);
          auto duration =
              FitShrunk(SelectColumns(rows, du_cols), SelectEntries(pools_.mean[s], du_cols),
                        SelectBlock(pools_.cov[s], du_cols), options_.duration_components, options_,
                        seed + 1);
          auto amplitude = FitShrunk(rows, pools_.mean[s], pools_.cov[s],
                                     options_.amplitude_components, options_, seed + 2);
          if (!duration.ok() || !amplitude.ok()) {
            return (!duration.ok() ? duration.status() : amplitude.status())
                .WithContext("angle " + std::to_string(a) + ", state " + StateName(s));
          }
          sm.input_model = input_models_[s][a];
          sm.duration_model = std::move(*duration);
          sm.amplitude_model = std::move(*amplitude);
          return Status::Ok();
        });
  }

  // Stage 5: priors and transitions; the weight as fixed by the options (ChooseAndFitSelector
  // replaces it when it is selected).
  void FitPriorsAndTransitions() {
    std::array<StatePrior, kNumAngles> prior;
    std::array<TransitionMatrix, kNumAngles> transition;
    StatePriorsAndTransitions(set_.events, set_.all, &prior, &transition);
    for (int a = 0; a < kNumAngles; ++a) {
      m_.angles_[a].state_prior = prior[a];
      m_.angles_[a].transition = transition[a];
    }
    m_.transition_selection_ = TransitionSelection{};
    m_.transition_selection_.weight = options_.transition.is(Transition::kNone) ? 0.0 : 1.0;
    for (const ChangeEvent& e : set_.events) {
      ++m_.training_state_counts_[static_cast<int>(e.state)];
    }
  }

  // Stages 5-6: the held-out scores that some choice needs (the transition weights', the
  // candidate selectors'), the transition weight, the selector, fitted on all events.
  Status ChooseAndFitSelector(bool need_score) {
    const Choice<StateSelectorKind>& choice = options_.state_selector;
    const bool select_selector = choice.is_select() && CanHoldOut();
    std::vector<std::unique_ptr<StateSelector>> candidates;
    if (select_selector) {
      for (StateSelectorKind kind : AllValues<StateSelectorKind>()) {
        candidates.push_back(MakeStateSelector(kind));
      }
    } else {
      candidates.push_back(MakeStateSelector(choice.value_or(StateSelectorKind::kGmm)));
    }
    const bool score = CanHoldOut() && (select_selector || need_score);
    bool need_transition_scores = CanHoldOut() && options_.transition.is_select();
    for (const auto& c : candidates) {
      need_transition_scores = need_transition_scores || (score && c->needs_transition_scores());
    }
    std::optional<TransitionSelection> transition_scores;
    if (need_transition_scores) {
      HW_ASSIGN_OR_RETURN(
          transition_scores,
          SelectTransitionWeight(set_.events, set_.clip_of, set_.num_clips, m_.input_selection_,
                                 set_.u_dims, options_, DeriveSeed(options_.seed, 2000)));
      if (options_.transition.is_select()) m_.transition_selection_ = *transition_scores;
    }
    const SelectorTrainingSet training_set{set_.events, set_.clip_of, set_.num_clips, options_,
                                           transition_scores ? &*transition_scores : nullptr};
    m_.selector_selection_ = StateSelectorSelection{};
    size_t best = 0;
    double best_score = -1;
    for (size_t c = 0; c < candidates.size(); ++c) {
      double sc = -1;
      if (score) {
        HW_ASSIGN_OR_RETURN(sc, candidates[c]->HeldoutBalancedAccuracy(training_set));
      }
      if (select_selector) {
        m_.selector_selection_.heldout_balanced_accuracy.emplace_back(candidates[c]->kind(), sc);
      }
      if (c == 0 || sc > best_score) {
        best = c;
        best_score = sc;
      }
    }
    m_.heldout_score_ = best_score;
    HW_RETURN_IF_ERROR(candidates[best]->Fit(training_set));
    m_.selector_selection_.selected = candidates[best]->kind();
    m_.selector_ = std::move(candidates[best]);
    return Status::Ok();
  }

  // Stage 5: per angle, the natural position range and the typical (median) template.
  void FitTypicalValues() {
    for (int a = 0; a < kNumAngles; ++a) {
      AngleModel& am = m_.angles_[a];
      am.min_position_rad = pos_lo_[a];
      am.max_position_rad = pos_hi_[a];
      std::vector<double> ld, la;
      for (const ChangeEvent& e : set_.events) {
        if (e.angle != a) continue;
        ld.push_back(e.log_duration);
        la.push_back(e.log_amplitude);
      }
      if (ld.empty()) {
        for (const ChangeEvent& e : set_.events) {
          ld.push_back(e.log_duration);
          la.push_back(e.log_amplitude);
        }
      }
      std::nth_element(ld.begin(), ld.begin() + ld.size() / 2, ld.end());
      std::nth_element(la.begin(), la.begin() + la.size() / 2, la.end());
      am.typical_log_duration = ld[ld.size() / 2];
      am.typical_log_amplitude = la[la.size() / 2];
    }
  }

  const std::vector<TrainingClip>& clips_;
  const TrainingOptions& options_;
  TemplateModel m_;
  std::array<double, kNumAngles> pos_lo_{}, pos_hi_{};
  EventSet set_;
  StatePools pools_;
  std::array<std::array<gmm::Gmm, kNumAngles>, kNumStates> input_models_;
};

Result<TemplateModel> TemplateModel::Train(const std::vector<TrainingClip>& clips,
                                           const TrainingOptions& options) {
  HW_RETURN_IF_ERROR(ValidateTrainingOptions(options));
  if (clips.empty()) return InvalidInput("", "no training clips", "add items to the corpus");
  if (!options.threshold_scope.is_select()) return ModelTrainer::Train(clips, options, false);
  // "select": a model per scope; the one whose held-out balanced accuracy over the training
  // clips (that of the state selector in use: heldout_score_) is higher wins, ties to the
  // first (pooled).
  std::vector<std::pair<ThresholdScope, double>> scores;
  std::optional<TemplateModel> best;
  double best_score = -2;
  for (ThresholdScope scope : AllValues<ThresholdScope>()) {
    TrainingOptions o = options;
    o.threshold_scope = scope;
    HW_ASSIGN_OR_RETURN(TemplateModel m, ModelTrainer::Train(clips, o, true));
    scores.emplace_back(scope, m.heldout_score_);
    if (m.heldout_score_ > best_score) {
      best_score = m.heldout_score_;
      best = std::move(m);
    }
  }
  HW_CHECK(best.has_value());
  best->options_.threshold_scope = Choice<ThresholdScope>::Select();
  best->threshold_scope_scores_ = std::move(scores);
  return std::move(*best);
}

}  // namespace headwarp::model
