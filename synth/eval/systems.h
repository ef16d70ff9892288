// Side-by-side evaluation of head-motion systems (docs/evaluation.md): natural motion, the
// template-warping model and the frame-wise baselines (joint, le2012) through the same
// measures.
//
// CompareSystems(clips): given per clip the speech features and one curve per system ("natural"
// first), computes per system, pooled over clips:
//   1. kinematics on SO(3) at the analysis rate (ComputeKinematics): angular speed,
//      acceleration and jerk magnitudes (deg/s, deg/s^2, deg/s^3), their quantiles, and against
//      natural motion the Wasserstein-1 distance and the Jensen-Shannon divergence on 20 bins
//      equally probable under natural motion (JensenShannonQuantileBins);
//   2. template statistics: every curve segmented like natural motion (model::CurveTemplates
//      with the options' shape and segmentation and the clip's state thresholds), template
//      frequency (Hz) and amplitude (deg), per angle and pooled, W1 and JS against natural
//      (model::CompareDistributions, as the template model's Fig. 3 evaluation);
//   3. beat consistency with the onsets of the clip's audio (AudioOnsetTimes, MotionBeatTimes,
//      ScoreBeats), the mean over clips that have onsets; motion beats per second;
//   4. L1 diversity, the frame-weighted mean over clips.
// EvaluateSystemsLeaveOneClipOut(clips, options): for every clip, the template model (through
// model::EvaluateLeaveOneClipOut, which also gives Table 1) and every frame-wise model are
// retrained on the other clips with the given models' options, each synthesises the held-out
// clip, and CompareSystems runs on the held-out curves.
// WriteSystemComparison writes systems.csv (one row per system), groups.csv (per held-out
// group and system: speed and amplitude medians and W1), systems.json, samples.csv
// (every kinematic and template sample), beats.csv (per clip and system) and, with python3 +
// matplotlib, kinematics.png (plot_kinematics.py). Deterministic; results do not depend on the
// thread count.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/curve.h"
#include "core/status.h"
#include "synth/baseline/framewise.h"
#include "synth/eval/beats.h"
#include "synth/eval/distributions.h"
#include "synth/eval/kinematics.h"
#include "synth/features/feature_track.h"
#include "synth/model/evaluate.h"
#include "synth/model/template_model.h"

namespace headwarp::eval {

struct SystemCurve {
  std::string system;
  RotationCurve curve;
};

struct ClipSystems {
  std::string clip;
  std::string group;  // the fold's held-out speaker or clip (per-group medians); empty: clip
  features::FeatureTrack track;
  std::vector<SystemCurve> curves;     // "natural" first; the same systems in every clip
  motion::StateThresholds thresholds;  // state bands of the template statistics
};

struct ComparisonOptions {
  KinematicsOptions kinematics;  // analysis rate, also used for the motion beats
  double beat_min_prominence_fraction = 0.1;
  OnsetOptions onsets;
  double beat_sigma_s = 0.3;
  int kinematics_js_bins = 20;  // equally probable under natural motion
  int template_histogram_bins = 30;
  motion::TemplateShape shape = motion::TemplateShape::kHalfCosine;
  motion::SegmentationOptions segmentation;
};

struct MeasureComparison {
  Summary summary;  // count, mean, sd, min, max, p05 ... p95
  double p99 = 0.0;
  double wasserstein = 0.0;  // against natural, in the measure's unit (0 for natural)
  double jensen_shannon_bits = 0.0;
};

struct SystemResult {
  std::string system;
  MeasureComparison speed, acceleration, jerk;               // deg/s, deg/s^2, deg/s^3
  MeasureComparison template_frequency, template_amplitude;  // Hz, deg; angles pooled
  double jerk_per_speed_s2 = 0.0;                            // median jerk / median speed (1/s^2)
  double beat_consistency = 0.0;  // mean over clips with audio onsets; NaN if none
  int64_t audio_onsets = 0, motion_beats = 0;
  double motion_beats_per_s = 0.0;
  double l1_diversity_rad = 0.0;
  double seconds = 0.0;  // of motion
  // Pooled samples (deg units), for samples.csv and the figure.
  std::vector<double> speed_samples, acceleration_samples, jerk_samples;
};

struct ClipBeats {
  std::string clip, system;
  BeatConsistency beats;
  double l1_diversity_rad = 0.0;
};

// One system on the held-out material of one group (speaker or clip).
struct GroupResult {
  std::string group, system;
  double seconds = 0.0;
  double speed_p50 = 0.0, speed_w1 = 0.0;          // deg/s; W1 against the group's natural
  double amplitude_p50 = 0.0, amplitude_w1 = 0.0;  // deg (templates, angles pooled)
};

struct SystemComparison {
  double analysis_rate_hz = 0.0;
  double audio_seconds = 0.0;
  std::vector<SystemResult> systems;  // natural first
  std::vector<ClipBeats> clip_beats;
  std::vector<model::TemplateSample> templates;
  std::vector<model::DistributionDistance> template_distances;
  std::vector<GroupResult> groups;  // per group (first-appearance order), then per system
};

// Errors: no clips, a clip whose first curve is not "natural", clips with different systems,
// an invalid curve.
Result<SystemComparison> CompareSystems(const std::vector<ClipSystems>& clips,
                                        const ComparisonOptions& options);

struct FramewiseSystem {
  std::string name;                // the system's name in the tables ("framewise", "le2012")
  baseline::FramewiseModel model;  // its options and component counts are refitted per fold
};

struct SystemsEvaluationOptions {
  // The template model's leave-one-clip-out evaluation (training options, seed, threads);
  // nullopt leaves the template system out.
  std::optional<model::EvaluationOptions> template_evaluation;
  // State thresholds of the template statistics when the template system is left out (with
  // it, each fold's own thresholds are used).
  motion::StateThresholds thresholds;
  std::vector<FramewiseSystem> framewise;
  // false: every fold refits each frame-wise GMM with the given model's component count;
  // true: every fold selects it again by held-out likelihood among `candidate_components`.
  bool reselect_components = false;
  std::vector<int> candidate_components = {1, 2, 4, 6, 8, 12, 16};
  int threads = 1;  // folds in parallel
  ComparisonOptions comparison;
};

struct SystemsEvaluation {
  std::optional<model::EvaluationResult> template_result;  // Table 1, when evaluated
  SystemComparison comparison;
  // Per frame-wise system (in options order): synthesis wall time summed over folds.
  std::vector<double> framewise_synthesis_seconds;
};

// Every fold (synth/model/folds.h): each system retrained on the fold's training clips and
// scored on its held-out material; with adaptation (template_evaluation->adaptation and
// folds with a sample) also "template_adapted".
Result<SystemsEvaluation> EvaluateSystems(const std::vector<model::TrainingClip>& clips,
                                          const std::vector<model::Fold>& folds,
                                          const SystemsEvaluationOptions& options);
// EvaluateSystems with one fold per clip.
Result<SystemsEvaluation> EvaluateSystemsLeaveOneClipOut(
    const std::vector<model::TrainingClip>& clips, const SystemsEvaluationOptions& options);

// The side-by-side table as text: one column per system, one row per measure.
std::string FormatSystemTable(const SystemComparison& comparison);
// Per group: seconds, and per system the speed and template amplitude medians (and their
// ratio to natural).
std::string FormatGroupTable(const SystemComparison& comparison);

// The files listed in the header comment, into `dir` (created). `plot_script` empty: the
// source tree's plot_kinematics.py; the figure is skipped with a warning when python3 or
// matplotlib is missing.
Status WriteSystemComparison(const SystemComparison& comparison, const std::filesystem::path& dir,
                             const std::string& plot_script = "");

}  // namespace headwarp::eval
