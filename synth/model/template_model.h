// The template-warping model (paper §2, Eq. 1-18, §2.1): an input-output Markov model whose
// hidden state (slow / medium / fast motion) and emissions (template duration and amplitude)
// are Gaussian mixtures conditioned on the speech and on the current templates of all angles.
//
// Training (TemplateModel::Train), stages in order:
//   1. per clip: motion (RotationCurve, 100 Hz, centred per clip on its mean pose) ->
//      motion::SegmentCurve -> templates per angle; features (FeatureTrack, 100 Hz) ->
//      per-clip z-scored acoustic channels (log-energy, log F0, ...; FeatureNormalisation);
//   2. state thresholds on the template frequency (motion::FitStateThresholds or Hadar's bands);
//   3. training tuples (Eq. 17): at each change time tau of angle k (the start of each
//      non-boundary template), the new template (log d, log a), the state of the new template,
//      and the input vector u = [selected inputs]: the ended template of k (log d, log a), the
//      signed position of k (the direction of the new move times its start value, so the
//      model learns to move back towards the mean), the current templates of the other angles,
//      and the acoustic vector at tau;
//   4. per angle x state: input model p(u | s) (the GMM selector's likelihood), duration model
//      p(log d, u | s) with 1 component and amplitude model p(log a, log d, u | s) with
//      3 components (gmm::FitGmm); each shrunk towards the pooled Gaussian of the same state
//      over all angles with weight n / (n + shrinkage_samples), and with fewer mixture
//      components when there are few samples; a state with no samples at all is the pooled
//      model (never dropped). Sample counts are kept. The input model's pooling (per angle or
//      over all angles) and component count are chosen per state by held-out likelihood in a
//      leave-one-clip-out over the training clips (TrainingOptions::input_model; heldout.h);
//   5. per angle: the state prior, the state transition matrix P(s_new | s_prev) (the
//      Markov part of the IOMM: s_prev is the state of the template that just ended; +1
//      smoothing per cell) and the range of natural positions and amplitudes; the weight w of
//      the transition term is fixed by the options or chosen by held-out balanced accuracy in
//      a leave-one-clip-out over the training clips (TrainingOptions::transition);
//   6. the state selector (TrainingOptions::state_selector; a StateSelector, one class per
//      selector: state_selector.h): the generative choice of stages 4-5 ("gmm",
//      gmm_selector.cpp), or a class-weighted multinomial logistic regression on
//      [u, angle one-hot, previous-state one-hot] ("logistic", logistic_selector.cpp), or the
//      one with the higher held-out balanced accuracy in a leave-one-clip-out over the
//      training clips ("select"). Either way the duration and amplitude GMMs of stage 4
//      sample the template given the chosen state, as in the paper.
//   The threshold scope (pooled or per angle) is fixed or "select": a model per scope, the
//   one whose selector has the higher held-out balanced accuracy is kept.
//
// Files: training_options.h (the choices), events.h (stages 1 and 3), heldout.h (the
// held-out selections), fitting.h (the GMM and count blocks), training.cpp (the stages in
// order), state_selector.h (stage 6), synthesis.cpp, model_io.cpp (the model file).
//
// Synthesis (TemplateModel::Synthesize): event-driven, each angle on its own template clock.
// At the earliest pending change time tau (ties: lower angle first) that angle only gets a
// new template: the state is SAMPLED from
//   p(s | s_prev, u) ∝ prior_s (P(s | s_prev) / prior_s)^w p(u | s)
// (w = 1: the input-output Markov model P(s | s_prev) p(u | s); w = 0: no transition term; an
// unknown s_prev, at the start, has no transition term), or with the logistic selector from
//   p(s | s_prev, u, angle) ∝ p_w(s | s_prev, u, angle) prior_pooled(s)
// (p_w the class-weighted regression's posterior, which assumes equal state proportions), or,
// for analysis, the most likely state (argmax of the posterior divided by the state
// proportion over all angles: the balanced-accuracy decision), then log d from the duration
// model conditioned on u (redrawn until it falls in the state's frequency band, else
// clamped), then log a from the amplitude model conditioned on (log d, u), clamped to the
// natural amplitude range and so that the end value stays in the natural position range. The
// offset follows from continuity (Eq. 4, motion::NextTemplate). Rendering evaluates the
// chosen template shape at every frame of the track's clock (core/clock.h).
// Results depend only on the inputs and the seed.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/curve.h"
#include "core/status.h"
#include "synth/features/feature_track.h"
#include "synth/gmm/gmm.h"
#include "synth/model/events.h"
#include "synth/model/logistic.h"
#include "synth/model/training_options.h"
#include "synth/motion/states.h"
#include "synth/motion/templates.h"

namespace headwarp::model {

inline constexpr int kModelFormatVersion = 4;  // 2: input_model / input_selection
                                               // 3: transitions (v2 loads without)
                                               // 4: state_selector (v2, v3 load as "gmm")

struct StateModel {
  int64_t samples = 0;          // training tuples of this angle and state
  double shrinkage_weight = 0;  // n / (n + shrinkage_samples): 1 = own data only
  gmm::Gmm input_model;         // p(u | s), the GMM selector's likelihood
  gmm::Gmm duration_model;      // p(log d, u | s)
  gmm::Gmm amplitude_model;     // p(log a, log d, u | s)
  double min_log_duration = 0, max_log_duration = 0;  // state band within the natural range
  double min_log_amplitude = 0, max_log_amplitude = 0;
};

// How the state-selection model of one state was chosen (TrainingOptions::input_model).
struct InputModelSelection {
  InputPooling pooling = InputPooling::kAngle;
  int components = 1;
  // Held-out mean log p(u | s) per candidate ("angle/1", "pooled/2", ...); empty when the
  // choice was fixed by the options.
  std::vector<std::pair<std::string, double>> heldout_log_likelihood;
};

// Candidate weights of the transition term for TrainingOptions::transition "select".
inline constexpr std::array<double, 4> kTransitionWeights = {0.0, 0.5, 1.0, 2.0};

// How the transition weight was chosen (TrainingOptions::transition).
struct TransitionSelection {
  double weight = 1.0;
  // Held-out balanced accuracy per candidate weight; empty when fixed by the options.
  std::vector<std::pair<double, double>> heldout_balanced_accuracy;
};

using TransitionMatrix = std::array<std::array<double, kNumStates>, kNumStates>;

// How the state selector was chosen (TrainingOptions::state_selector).
struct StateSelectorSelection {
  StateSelectorKind selected = StateSelectorKind::kGmm;
  // Held-out balanced accuracy per candidate, in StateSelectorKind order; empty when fixed by
  // the options.
  std::vector<std::pair<StateSelectorKind, double>> heldout_balanced_accuracy;
};

class StateSelector;  // state_selector.h

struct AngleModel {
  std::array<double, kNumStates> state_prior{};  // training proportions (with +1 smoothing)
  TransitionMatrix transition{};  // [s_prev][s_new] = P(s_new | s_prev), rows sum to 1
  std::array<StateModel, kNumStates> states;
  double min_position_rad = 0, max_position_rad = 0;           // natural range of the centred angle
  double typical_log_duration = 0, typical_log_amplitude = 0;  // medians, for the start
};

struct ProvenanceItem {
  std::string id;
  std::string audio;
  std::string audio_sha256;
  std::string motion;
  std::string motion_sha256;
};

struct Provenance {
  std::string corpus;  // the corpus file as given on the command line
  std::string software_version;
  std::string git_revision;
  std::string created_by;  // the command line or test that trained it
  std::vector<ProvenanceItem> items;
};

enum class StateSelection {
  kSample,      // sample StatePosterior p(s | s_prev, u): the paper's choice, the default
  kMostLikely,  // MostLikelyState: argmax of DecisionScores (balanced-accuracy decision)
};

struct SynthesisOptions {
  uint64_t seed = 1;
  double amplitude_scale = 1.0;        // multiplies every sampled amplitude and the natural range
  Vec3 start_pose_rad = Vec3::Zero();  // the pose the head starts at and moves around
  StateSelection state_selection = StateSelection::kSample;
};

// What synthesis produced, besides the curve: every template, for analysis and tests.
struct SynthesisTrace {
  std::array<std::vector<motion::Template>, kNumAngles> templates;
  std::array<std::vector<motion::MotionState>, kNumAngles> states;
};

class TemplateModel {
 public:
  TemplateModel() = default;

  static Result<TemplateModel> Train(const std::vector<TrainingClip>& clips,
                                     const TrainingOptions& options);

  // Curve at the track's rate with track.size() frames. The track must be non-empty.
  Result<RotationCurve> Synthesize(const features::FeatureTrack& track,
                                   const SynthesisOptions& options,
                                   SynthesisTrace* trace = nullptr) const;

  // log p(u | s) for each state of `angle` (the state-selection likelihoods).
  std::array<double, kNumStates> StateLogLikelihoods(int angle, const Eigen::VectorXd& u) const;
  // log of (P(s | s_prev) / prior_s)^w p(u | s) per state: the generative (gmm) selector's
  // evidence for each state beyond its prior. prev_state -1 (unknown): log p(u | s).
  std::array<double, kNumStates> StateEvidence(int angle, int prev_state,
                                               const Eigen::VectorXd& u) const;
  // The decision that maximises balanced accuracy over the events of all angles together:
  // log p(s | s_prev, u, angle) - log prior_pooled(s) + const, i.e. StateEvidence +
  // log prior_angle(s) - log prior_pooled(s) (gmm selector) or log p_w(s | features)
  // (logistic selector, trained with balanced class weights). (Dividing by the angle's own prior
  // instead would throw away what the angle says about the state when the angles' state proportions
  // differ.)
  std::array<double, kNumStates> DecisionScores(int angle, int prev_state,
                                                const Eigen::VectorXd& u) const;
  motion::MotionState MostLikelyState(int angle, int prev_state, const Eigen::VectorXd& u) const;
  // State proportions of the training events over all angles (+1 smoothing).
  std::array<double, kNumStates> PooledStatePrior() const;
  // p(s | s_prev, u) ∝ prior_s exp(StateEvidence) (gmm selector), or
  // ∝ p_w(s | SelectorFeatures) prior_pooled(s) (logistic selector).
  std::array<double, kNumStates> StatePosterior(int angle, int prev_state,
                                                const Eigen::VectorXd& u) const;

  // JSON model files (docs/model.md). Save is atomic. Load rejects unknown format versions,
  // unknown keys, missing fields, non-finite numbers and non-positive-definite covariances,
  // naming the field.
  Status Save(const std::filesystem::path& path) const;
  std::string ToJson() const;
  static Result<TemplateModel> Load(const std::filesystem::path& path);
  static Result<TemplateModel> FromJson(std::string_view text, const std::string& what);

  motion::TemplateShape shape() const { return shape_; }
  // The pooled thresholds (with threshold_scope "angle": the fit over all angles, kept for
  // reference); the states of angle a are defined by angle_thresholds()[a].
  const motion::StateThresholds& thresholds() const { return thresholds_; }
  const AngleThresholds& angle_thresholds() const { return angle_thresholds_; }
  // The scope in use (with threshold_scope "select", the one chosen).
  ThresholdScope selected_threshold_scope() const { return selected_threshold_scope_; }
  // Held-out balanced accuracy per scope (threshold_scope "select"), else empty.
  const std::vector<std::pair<ThresholdScope, double>>& threshold_scope_scores() const {
    return threshold_scope_scores_;
  }
  const std::vector<std::string>& inputs() const { return options_.inputs; }
  const TrainingOptions& options() const { return options_; }
  const AngleModel& angle(int a) const { return angles_[a]; }
  const InputModelSelection& input_selection(int state) const { return input_selection_[state]; }
  const TransitionSelection& transition_selection() const { return transition_selection_; }
  double transition_weight() const { return transition_selection_.weight; }
  // The selector in use (with state_selector "select", the one chosen).
  StateSelectorKind selected_state_selector() const { return selector_selection_.selected; }
  const StateSelectorSelection& state_selector_selection() const { return selector_selection_; }
  // The logistic selector's regression; nullptr unless it is the selector in use.
  const LogisticRegression* logistic_selector() const;
  const Provenance& provenance() const { return provenance_; }
  void set_provenance(Provenance p) { provenance_ = std::move(p); }
  // What AdaptTemplateModel and ScaleMotionLevel (synth/model/adapt.h) did to this model, in
  // order, one JSON object each (the model file's "edits"); empty for a trained model.
  const std::vector<std::string>& edits() const { return edits_json_; }
  double min_amplitude_rad() const { return options_.segmentation.min_excursion_rad; }

 private:
  friend class ModelTrainer;  // training.cpp: the training stages fill the model
  friend class ModelEditor;   // adapt.cpp: adaptation and motion scales edit a copy
  void BuildConditioners();

  TrainingOptions options_;
  motion::TemplateShape shape_ = motion::TemplateShape::kHalfCosine;
  motion::StateThresholds thresholds_;
  AngleThresholds angle_thresholds_;
  ThresholdScope selected_threshold_scope_ = ThresholdScope::kPooled;
  std::vector<std::pair<ThresholdScope, double>> threshold_scope_scores_;
  std::array<AngleModel, kNumAngles> angles_;
  Provenance provenance_;
  std::array<int64_t, kNumStates> training_state_counts_{};
  std::array<InputModelSelection, kNumStates> input_selection_;
  TransitionSelection transition_selection_;
  StateSelectorSelection selector_selection_;
  // The selector in use (immutable once trained or loaded, so copies of a model share it).
  std::shared_ptr<const StateSelector> selector_;
  // Set by adaptation: replaces the training proportions in PooledStatePrior.
  std::optional<std::array<double, kNumStates>> pooled_prior_;
  std::vector<std::string> edits_json_;
  // Held-out balanced accuracy over the training clips of the selector in use (the threshold
  // scope selection's score); -1 when not computed. Not saved.
  double heldout_score_ = -1;

  // Derived at load/train time (not saved).
  struct Conditioners {
    gmm::GmmConditioner duration;   // log d | u
    gmm::GmmConditioner amplitude;  // log a | log d, u
  };
  std::array<std::array<Conditioners, kNumStates>, kNumAngles> conditioners_;
};

}  // namespace headwarp::model
