// Event extraction (template_model.h, stages 1 and 3): a clip's centred motion -> templates
// per angle (motion::SegmentCurve) -> one ChangeEvent per template change (Eq. 17): the new
// template (log d, log a), its state under the angle's thresholds, the state of the ended
// template, and the input vector u at the change time tau, computed from the templates of
// all angles and the clip's per-clip z-scored acoustic channels (FeatureNormalisation).
// Times are seconds; frames are those of the feature track (core/clock.h).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/curve.h"
#include "synth/features/feature_track.h"
#include "synth/model/training_options.h"
#include "synth/motion/states.h"
#include "synth/motion/templates.h"

namespace headwarp::model {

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

// State thresholds per angle (all equal for ThresholdScope::kPooled).
using AngleThresholds = std::array<motion::StateThresholds, kNumAngles>;

// The template context of all angles at a change: what the inputs are computed from.
struct AngleContext {
  motion::Template current;  // for the changing angle: the template that just ended
  double phase = 0;          // elapsed fraction of `current` at the change time
};

// The window of the "*_ahead" inputs: the speech from the change time on.
inline constexpr double kAheadWindowS = 0.5;

// The selected inputs for a change of `angle` at frame `frame` of `track`.
Eigen::VectorXd ComputeInputs(const std::vector<std::string>& inputs, int angle,
                              const std::array<AngleContext, kNumAngles>& context,
                              const features::FeatureTrack& track, const FeatureNormalisation& norm,
                              int64_t frame, double min_amplitude_rad);

// Templates of a clip's (centred) motion and the change events with their inputs.
struct ClipEvents {
  std::array<std::vector<motion::Template>, kNumAngles> templates;
  std::vector<ChangeEvent> events;  // in time order (ties: lower angle first)
};
ClipEvents ExtractEvents(const TrainingClip& clip, const std::vector<std::string>& inputs,
                         motion::TemplateShape shape, const motion::SegmentationOptions& seg,
                         const AngleThresholds& thresholds);

// The clip's motion with each component's mean removed (the model works around 0).
RotationCurve CentreMotion(const RotationCurve& motion);

// The logistic selector's features of a change of `angle`: [u, angle one-hot (3),
// previous-state one-hot (3; all zero for an unknown previous state, prev_state -1)].
Eigen::VectorXd SelectorFeatures(int angle, int prev_state, const Eigen::VectorXd& u);

}  // namespace headwarp::model
