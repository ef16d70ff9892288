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
//   4. per angle x state: input model p(u | s) (state selection), duration model
//      p(log d, u | s) with 1 component and amplitude model p(log a, log d, u | s) with
//      3 components (gmm::FitGmm); each shrunk towards the pooled Gaussian of the same state
//      over all angles with weight n / (n + shrinkage_samples), and with fewer mixture
//      components when there are few samples; a state with no samples at all is the pooled
//      model (never dropped). Sample counts are kept. The input model's pooling (per angle or
//      over all angles) and component count are chosen per state by held-out likelihood in a
//      leave-one-clip-out over the training clips (TrainingOptions::input_model);
//   5. per angle: the state prior, the state transition matrix P(s_new | s_prev) (the
//      Markov part of the IOMM: s_prev is the state of the template that just ended; +1
//      smoothing per cell) and the range of natural positions and amplitudes; the weight w of
//      the transition term is fixed by the options or chosen by held-out balanced accuracy in
//      a leave-one-clip-out over the training clips (TrainingOptions::transition);
//   6. the state selector (TrainingOptions::state_selector): the generative choice of stages
//      4-5 ("gmm"), or a class-weighted multinomial logistic regression on
//      [u, angle one-hot, previous-state one-hot] (synth/model/logistic.h, "logistic"), or the
//      one of the two with the higher held-out balanced accuracy in a leave-one-clip-out over
//      the training clips ("select"). Either way the duration and amplitude GMMs of stage 4
//      sample the template given the chosen state, as in the paper.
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
// chosen template shape at every 100 Hz frame.
// Results depend only on the inputs and the seed.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/curve.h"
#include "core/status.h"
#include "synth/features/feature_track.h"
#include "synth/gmm/gmm.h"
#include "synth/model/logistic.h"
#include "synth/motion/states.h"
#include "synth/motion/templates.h"

namespace headwarp::model {

inline constexpr int kNumAngles = 3;           // rotation-vector components: 0 pitch, 1 yaw, 2 roll
inline constexpr int kNumStates = 3;           // motion::MotionState slow, medium, fast
inline constexpr int kModelFormatVersion = 4;  // 2: input_model / input_selection
                                               // 3: transitions (v2 loads without)
                                               // 4: state_selector (v2, v3 load as "gmm")

// The names of the inputs a model can condition on (TrainingOptions::inputs):
//   "prev_log_duration", "prev_log_amplitude"  the template of the same angle that just ended
//   "signed_position"                          direction of the new move x its start value (rad)
//   "other_log_duration", "other_log_amplitude" the current templates of the other two angles
//                                              (two values each, in angle order)
//   "other_phase"                              elapsed fraction of the other angles' templates
//   "log_energy", "d_log_energy", "loudness"   smoothed (13-frame) channels, z-scored per clip
//   "log_f0"                                   log F0 interpolated through unvoiced, z-scored
//   "voicing"                                  voicing probability (raw, [0, 1])
//   "log_energy_ahead", "voicing_ahead"        mean z-scored smoothed log-energy and voiced
//                                              fraction over the 0.5 s from the change on
//                                              (the paper's "window X_s around tau_s",
//                                              Eq. 14; frames at 100 Hz)
const std::vector<std::string>& KnownInputNames();
std::vector<std::string> DefaultInputs();

struct TrainingOptions {
  std::optional<motion::TemplateShape> shape;  // empty: motion::DefaultTemplateShape()
  motion::SegmentationOptions segmentation;
  // "stable_fit": 3-component mixture on log frequency (motion::FitStateThresholds) of the
  // training templates, one EM run from the 1/6, 1/2, 5/6 quantiles (MixtureStart::kQuantiles:
  // moves continuously with the data, so leave-one-clip-out folds share one definition);
  // "fit": the same mixture, best of many starts (MixtureStart::kGrid; on the real data it
  // jumps between two optima of nearly equal likelihood from fold to fold);
  // "hadar": Hadar et al.'s bands (1.85 / 3.65 Hz).
  std::string thresholds = "stable_fit";
  // "pooled": one pair of thresholds from the templates of all three angles (the paper's
  // Fig. 2); "angle": each angle's own pair from its own templates (same method), since
  // pitch, yaw and roll have different frequency distributions; "select": a model is trained
  // with each, and the one with the higher held-out balanced accuracy in the leave-one-clip-
  // out over the TRAINING clips (the transition selection's scores) is kept (ties: pooled).
  std::string threshold_scope = "select";
  std::vector<std::string> inputs = DefaultInputs();
  int duration_components = 1;   // the paper's duration model
  int amplitude_components = 3;  // the paper's amplitude model
  // The state-selection model p(u | s), per state:
  //   "angle":  one GMM per angle with `input_components` components, shrunk towards the
  //             pooled Gaussian of the state (like the duration and amplitude models);
  //   "pooled": one GMM over the events of all three angles, `input_components` components;
  //   "select": the candidate among {angle, pooled} x {1 .. input_components} components with
  //             the highest held-out log-likelihood log p(u | s) in a leave-one-clip-out over
  //             the TRAINING clips only (InputModelSelection records the scores). With fewer
  //             than 2 training clips: "angle" with `input_components`.
  std::string input_model = "select";
  int input_components = 3;
  // The transition term of the state choice (see the header comment), weight w:
  //   "none": w = 0 (p(s | u) ∝ prior_s p(u | s) only);
  //   "markov": w = 1 (the input-output Markov model);
  //   "select": w from kTransitionWeights with the highest balanced accuracy of the most
  //             likely state in a leave-one-clip-out over the TRAINING clips only (input
  //             models refitted per held-out clip with the chosen pooling and components;
  //             TransitionSelection records the scores). With fewer than 2 clips: "markov".
  std::string transition = "select";
  // The state selector (stage 6 of the header comment):
  //   "gmm": the generative choice p(s | s_prev, u) ∝ prior_s (P(s | s_prev) / prior_s)^w p(u | s);
  //   "logistic": class-weighted (balanced) multinomial logistic regression on
  //               SelectorFeatures (u, angle one-hot, previous-state one-hot), L2 `logistic_l2`;
  //   "select": the one with the higher balanced accuracy of the most likely state in a
  //             leave-one-clip-out over the TRAINING clips only (gmm: its best allowed
  //             transition weight's score; ties: gmm). With fewer than 2 clips: "gmm".
  std::string state_selector = "select";
  double logistic_l2 = 1.0;  // ridge on the standardised slopes, in units of samples
  // Pseudo-count of the pooled model in the shrinkage (see the header comment).
  double shrinkage_samples = 20.0;
  // A mixture component needs about this many samples; fewer samples use fewer components.
  int min_samples_per_component = 25;
  double covariance_floor_relative = 1e-2;
  uint64_t seed = 1;
  int threads = 1;  // GMM fits run in parallel; the result does not depend on this
  // The F0 tracker the features were extracted with (features::PitchTrackerName); synthesis
  // must extract its input features the same way. Recorded in the model file.
  std::string feature_tracker = "default";
};

Status ValidateTrainingOptions(const TrainingOptions& options);

// One training clip: speech features and natural motion on the 100 Hz clock.
struct TrainingClip {
  std::string id;
  features::FeatureTrack features;
  RotationCurve motion;
};

// Per-clip normalisation of the acoustic channels (z-scores; F0 over voiced frames only).
struct FeatureNormalisation {
  double log_energy_mean = 0, log_energy_sd = 1;
  double d_log_energy_mean = 0, d_log_energy_sd = 1;
  double loudness_mean = 0, loudness_sd = 1;
  double log_f0_mean = 0, log_f0_sd = 1;
};
FeatureNormalisation ComputeNormalisation(const features::FeatureTrack& track);

// A training tuple (Eq. 17): one template change of one angle.
struct ChangeEvent {
  int angle = 0;
  double time_s = 0;
  motion::MotionState state = motion::MotionState::kSlow;
  int prev_state = -1;  // state of the ended template; -1 when it is a clip-boundary part
  double log_duration = 0;
  double log_amplitude = 0;
  Eigen::VectorXd inputs;
};

// State thresholds per angle (all equal for TrainingOptions::threshold_scope "pooled").
using AngleThresholds = std::array<motion::StateThresholds, kNumAngles>;

// The template context of all angles at a change: what the inputs are computed from.
struct AngleContext {
  motion::Template current;  // for the changing angle: the template that just ended
  double phase = 0;          // elapsed fraction of `current` at the change time
};

// The selected inputs for a change of `angle` at frame `frame` of `track`.
Eigen::VectorXd ComputeInputs(const std::vector<std::string>& inputs, int angle,
                              const std::array<AngleContext, kNumAngles>& context,
                              const features::FeatureTrack& track, const FeatureNormalisation& norm,
                              int64_t frame, double min_amplitude_rad);

// Templates of a clip's (centred) motion and the change events with their inputs.
struct ClipEvents {
  std::array<std::vector<motion::Template>, kNumAngles> templates;
  std::vector<ChangeEvent> events;  // in time order
};
ClipEvents ExtractEvents(const TrainingClip& clip, const std::vector<std::string>& inputs,
                         motion::TemplateShape shape, const motion::SegmentationOptions& seg,
                         const AngleThresholds& thresholds);

// The clip's motion with each component's mean removed (the model works around 0).
RotationCurve CentreMotion(const RotationCurve& motion);

struct StateModel {
  int64_t samples = 0;          // training tuples of this angle and state
  double shrinkage_weight = 0;  // n / (n + shrinkage_samples): 1 = own data only
  gmm::Gmm input_model;         // p(u | s)
  gmm::Gmm duration_model;      // p(log d, u | s)
  gmm::Gmm amplitude_model;     // p(log a, log d, u | s)
  double min_log_duration = 0, max_log_duration = 0;  // state band within the natural range
  double min_log_amplitude = 0, max_log_amplitude = 0;
};

// How the state-selection model of one state was chosen (TrainingOptions::input_model).
struct InputModelSelection {
  std::string pooling = "angle";  // "angle" or "pooled"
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
  std::string selected = "gmm";  // "gmm" or "logistic"
  // Held-out balanced accuracy per candidate ("gmm", "logistic"); empty when fixed by the
  // options.
  std::vector<std::pair<std::string, double>> heldout_balanced_accuracy;
};

// The logistic selector's features of a change of `angle`: [u, angle one-hot (3),
// previous-state one-hot (3; all zero for an unknown previous state, prev_state -1)].
Eigen::VectorXd SelectorFeatures(int angle, int prev_state, const Eigen::VectorXd& u);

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
  kSample,      // sample p(s | u) ∝ prior_s p(u | s): the paper's choice, the default
  kMostLikely,  // argmax_s p(u | s), for analysis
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
  // missing fields, non-finite numbers and non-positive-definite covariances.
  Status Save(const std::filesystem::path& path) const;
  std::string ToJson() const;
  static Result<TemplateModel> Load(const std::filesystem::path& path);
  static Result<TemplateModel> FromJson(std::string_view text, const std::string& what);

  motion::TemplateShape shape() const { return shape_; }
  // The pooled thresholds (with threshold_scope "angle": the fit over all angles, kept for
  // reference); the states of angle a are defined by angle_thresholds()[a].
  const motion::StateThresholds& thresholds() const { return thresholds_; }
  const AngleThresholds& angle_thresholds() const { return angle_thresholds_; }
  // "pooled" or "angle": the scope in use (with threshold_scope "select", the one chosen).
  const std::string& selected_threshold_scope() const { return selected_threshold_scope_; }
  // Held-out balanced accuracy per scope (threshold_scope "select"), else empty.
  const std::vector<std::pair<std::string, double>>& threshold_scope_scores() const {
    return threshold_scope_scores_;
  }
  const std::vector<std::string>& inputs() const { return options_.inputs; }
  const TrainingOptions& options() const { return options_; }
  const AngleModel& angle(int a) const { return angles_[a]; }
  const InputModelSelection& input_selection(int state) const { return input_selection_[state]; }
  const TransitionSelection& transition_selection() const { return transition_selection_; }
  double transition_weight() const { return transition_selection_.weight; }
  // "gmm" or "logistic": the selector in use (with state_selector "select", the one chosen).
  const std::string& selected_state_selector() const { return selector_selection_.selected; }
  const StateSelectorSelection& state_selector_selection() const { return selector_selection_; }
  // The logistic selector; nullptr unless it is the selector in use.
  const LogisticRegression* logistic_selector() const {
    return logistic_.has_value() ? &*logistic_ : nullptr;
  }
  const Provenance& provenance() const { return provenance_; }
  void set_provenance(Provenance p) { provenance_ = std::move(p); }
  double min_amplitude_rad() const { return options_.segmentation.min_excursion_rad; }

 private:
  void BuildConditioners();
  // need_score: compute heldout_score_ even when no option asks for a held-out selection.
  static Result<TemplateModel> TrainWithScope(const std::vector<TrainingClip>& clips,
                                              const TrainingOptions& options, bool need_score);

  TrainingOptions options_;
  motion::TemplateShape shape_ = motion::TemplateShape::kHalfCosine;
  motion::StateThresholds thresholds_;
  AngleThresholds angle_thresholds_;
  std::string selected_threshold_scope_ = "pooled";
  std::vector<std::pair<std::string, double>> threshold_scope_scores_;
  std::array<AngleModel, kNumAngles> angles_;
  Provenance provenance_;
  std::array<int64_t, kNumStates> training_state_counts_{};
  std::array<InputModelSelection, kNumStates> input_selection_;
  TransitionSelection transition_selection_;
  StateSelectorSelection selector_selection_;
  std::optional<LogisticRegression> logistic_;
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
