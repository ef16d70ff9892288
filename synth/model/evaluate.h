// Objective evaluation of the template model as in the paper §3.2, leave-one-clip-out:
// for each clip, a model is trained on all the other clips (same TrainingOptions) and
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
#include <string>
#include <vector>

#include "core/status.h"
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
};

struct EvaluationResult {
  std::vector<std::string> clips;
  std::vector<ConfusionMatrix> fold_most_likely, fold_sampled;
  ConfusionMatrix most_likely, sampled;  // summed over folds
  std::vector<TemplateSample> templates;
  std::vector<DistributionDistance> distances;
  motion::TemplateShape shape = motion::TemplateShape::kHalfCosine;
  std::vector<motion::StateThresholds> fold_thresholds;
  std::vector<AngleThresholds> fold_angle_thresholds;
  std::vector<double> fold_transition_weights;    // TemplateModel::transition_weight per fold
  std::vector<std::string> fold_state_selectors;  // TemplateModel::selected_state_selector
  std::vector<RotationCurve> fold_curves;         // per fold, the synthesised held-out clip
};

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
