// Objective evaluation of the template model as in the paper §3.2, by folds (leave one clip
// out, or leave one speaker out: synth/model/folds.h): for each fold, a model is trained on
// the fold's training clips (same TrainingOptions) and, on every held-out clip,
//   1. state prediction (Table 1): at every natural template change of the held-out clip, the
//      true state (from the natural template's frequency) against the state the model picks
//      from the inputs and the state of the ended natural template: the most likely
//      (TemplateModel::MostLikelyState) and, as in synthesis, a sample of p(s | s_prev, u)
//      (TemplateModel::StatePosterior). Counts, per-state recall, balanced accuracy;
//   2. distributions (Fig. 3): the held-out audio is synthesised (seeded), the synthetic curve
//      segmented like natural motion, and template frequency (Hz) and amplitude (degrees)
//      compared per angle with the held-out natural templates: 1-D Wasserstein distance and
//      Jensen-Shannon divergence (synth/eval/distributions.h) on the pooled samples.
// Folds run in parallel on `threads`; results do not depend on it.
//
// WriteEvaluation(result, dir) writes confusion_most_likely.csv, confusion_sampled.csv,
// templates.csv (system, clip, angle, state, frequency_hz, amplitude_deg, duration_s),
// divergences.csv, summary.json, and, when python3 with matplotlib is available, PNG figures
// (fig3_frequency.png, fig3_amplitude.png, table1_confusion.png) drawn by plot_evaluation.py.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "synth/model/adapt.h"
#include "synth/model/folds.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

struct ConfusionMatrix {
  std::array<std::array<int64_t, kNumStates>, kNumStates> counts{};  // [true][predicted]
  void Add(int truth, int predicted) { ++counts[truth][predicted]; }
  void Add(const ConfusionMatrix& other);
  int64_t RowTotal(int truth) const;
  double Recall(int state) const;   // NaN for a state with no true samples
  double BalancedAccuracy() const;  // mean recall over states that occur
  double Accuracy() const;
};

// One natural or synthetic template, for the distributions.
struct TemplateSample {
  std::string system;  // "natural" or "template" (others may add "framewise")
  std::string clip;
  int angle = 0;
  motion::MotionState state = motion::MotionState::kSlow;
  double frequency_hz = 0;
  double amplitude_deg = 0;
  double duration_s = 0;
};

struct DistributionDistance {
  std::string system;      // compared against "natural"
  int angle = 0;           // 0..2, or 3 for all angles pooled
  std::string measure;     // "frequency_hz" or "amplitude_deg"
  double wasserstein = 0;  // in the measure's unit
  double jensen_shannon_bits = 0;
  int64_t natural_count = 0, system_count = 0;
};

struct EvaluationOptions {
  TrainingOptions training;
  uint64_t synthesis_seed = 1;
  int threads = 1;
  int histogram_bins = 30;
  // With folds that have an adaptation sample (MakeFolds with an adaptation fraction): every
  // fold's model is also adapted to its sample (AdaptTemplateModel) and scored as the system
  // "template_adapted" on the same held-out material, beside the unadapted "template". A fold
  // whose sample cannot be adapted to (none, or AdaptTemplateModel refuses it as bad input:
  // too short, too few template changes) is not an error: its "template_adapted" is the
  // unadapted model, the reason is recorded (fold_not_adapted, summary.json) and warned.
  std::optional<AdaptationOptions> adaptation;
};

struct EvaluationResult {
  std::string fold_kind = "clip";  // FoldKindName
  std::vector<std::string> folds;  // per fold: the held-out clip or speaker
  // The scored held-out items (clips or the scored parts of clips), in fold order, with
  // their fold, and per item the synthesised curves.
  std::vector<std::string> clips;
  std::vector<int> item_fold;
  std::vector<RotationCurve> curves;          // the fold's model ("template")
  std::vector<RotationCurve> adapted_curves;  // the adapted model; empty without adaptation
  std::vector<ConfusionMatrix> fold_most_likely, fold_sampled;
  ConfusionMatrix most_likely, sampled;  // summed over folds
  // The adapted models' confusions (empty / zero without adaptation).
  std::vector<ConfusionMatrix> fold_most_likely_adapted;
  ConfusionMatrix most_likely_adapted, sampled_adapted;
  std::vector<std::string> fold_adaptation;   // per fold: the model's adaptation record (JSON)
  std::vector<std::string> fold_not_adapted;  // per fold: why not adapted; empty: adapted
  std::vector<double> fold_adaptation_seconds, fold_scored_seconds;
  std::vector<TemplateSample> templates;
  std::vector<DistributionDistance> distances;
  motion::TemplateShape shape = motion::TemplateShape::kHalfCosine;
  std::vector<motion::StateThresholds> fold_thresholds;
  std::vector<AngleThresholds> fold_angle_thresholds;
  std::vector<double> fold_transition_weights;    // TemplateModel::transition_weight per fold
  std::vector<std::string> fold_state_selectors;  // TemplateModel::selected_state_selector
};

// Every fold (synth/model/folds.h): a model trained on the fold's training clips is scored on
// its held-out material (and, with options.adaptation, adapted to the fold's sample first).
Result<EvaluationResult> EvaluateFolds(const std::vector<TrainingClip>& clips,
                                       const std::vector<Fold>& folds,
                                       const EvaluationOptions& options);
// EvaluateFolds with one fold per clip.
Result<EvaluationResult> EvaluateLeaveOneClipOut(const std::vector<TrainingClip>& clips,
                                                 const EvaluationOptions& options);

// Templates of a curve as TemplateSamples (non-boundary templates only).
std::vector<TemplateSample> CurveTemplates(const RotationCurve& curve, const std::string& system,
                                           const std::string& clip, motion::TemplateShape shape,
                                           const motion::SegmentationOptions& seg,
                                           const motion::StateThresholds& thresholds);
// The same with each angle's own thresholds (TemplateModel::angle_thresholds).
std::vector<TemplateSample> CurveTemplates(const RotationCurve& curve, const std::string& system,
                                           const std::string& clip, motion::TemplateShape shape,
                                           const motion::SegmentationOptions& seg,
                                           const AngleThresholds& thresholds);

// Distances of every non-natural system in `samples` against "natural", per angle and pooled.
std::vector<DistributionDistance> CompareDistributions(const std::vector<TemplateSample>& samples,
                                                       int histogram_bins);

// Writes the files listed in the header comment into `dir` (created). `plot_script` empty:
// the script installed next to this module's sources; figures are skipped with a warning
// when python3 or matplotlib is missing.
Status WriteEvaluation(const EvaluationResult& result, const std::filesystem::path& dir,
                       const std::string& plot_script = "");

}  // namespace headwarp::model
