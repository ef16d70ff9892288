// Training the frame-wise baseline (synth/baseline/framewise.h) from clips of speech
// features and natural head motion on the same 100 Hz clock.
//
// Stages, in order:
//   1. per clip: the first min(feature frames, motion frames) frames; the pose centred on the
//      clip's mean rotation vector (tracked and captured data have arbitrary rest poses);
//      acoustic vectors as the model's FeatureConfig says (MakeAcousticFrames);
//   2. per frame t >= 2: y_t = (alpha, beta, gamma, |r_t - r_t-1|, |r_t - 2 r_t-1 + r_t-2|);
//      voiced frames (F0 > 0) give rows (y_t, ln F0 z, loudness z), unvoiced frames rows
//      (y_t, loudness z) for the separate unvoiced model;
//   3. hold-out split: the last `heldout_fraction` of every clip (a contiguous block, because
//      neighbouring frames are nearly identical and a random split would overstate fit);
//   4. per GMM of the variant (kJoint: one over all of y; kLe2012: alpha, beta, gamma, speed
//      (weight 1/8), acceleration (1/16)): EM fits with every candidate component count on the
//      training part, the count with the best held-out mean log-likelihood kept, then refit
//      on all frames with that count; the scores are stored in the model;
//   5. pose limits: the training range of each angle widened by limit_margin_fraction of its
//      span on both sides, within +-90 degrees (Le et al.'s box);
//   6. with global_variance: the GV targets, per angle the median template amplitude and the
//      median absolute frame-to-frame change, the median and p95 / p50 of the frame speed over
//      the three angles, and the median template amplitude of all angles, pooled over the
//      clips (MeasureGvStatistics; framewise.h, stage 5 of synthesis).
// Deterministic for a given seed.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/curve.h"
#include "core/status.h"
#include "synth/baseline/framewise.h"
#include "synth/features/feature_track.h"
#include "synth/gmm/gmm.h"

namespace headwarp::baseline {

struct TrainingClip {
  std::string name;
  features::FeatureTrack track;
  RotationCurve motion;  // at the model rate (100 Hz)
  ProvenanceItem provenance;
};

struct FramewiseTrainOptions {
  FramewiseVariant variant = FramewiseVariant::kJoint;
  UnvoicedPolicy unvoiced = UnvoicedPolicy::kSeparateModel;
  FeatureConfig features;
  bool global_variance = false;  // variants joint_gv / le2012_gv
  std::vector<int> candidate_components = {1, 2, 4, 6, 8, 12, 16};
  double heldout_fraction = 0.2;
  double limit_margin_fraction = 0.1;
  double speed_epsilon_rad = 1e-5;
  gmm::GmmFitOptions fit{.num_components = 1,
                         .max_iterations = 200,
                         .tolerance = 1e-6,
                         .restarts = 2};  // num_components is set per candidate
  // Fixed component counts, one per GMM in the variant's term order (joint: 1; le2012: alpha,
  // beta, gamma, speed, acceleration), instead of the held-out selection (stages 3-4 then fit
  // once on all frames; the selection record stays empty). Empty: select. Leave-one-clip-out
  // evaluation refits a given model's structure this way on every fold (RefitOptions).
  std::vector<int> fixed_voiced_components;
  std::vector<int> fixed_unvoiced_components;
};

// Options that retrain `model`'s structure (variant, global variance, unvoiced policy,
// features, epsilon and every GMM's component count, fixed) on other clips.
FramewiseTrainOptions RefitOptions(const FramewiseModel& model);

// Frame-wise adaptation to a speaker (`headwarp adapt` on a GV model): the GV targets A, S, R,
// V and P set to the speaker's, pooled over the sample's clips (MeasureGvStatistics, as training
// pools them), so the GV trajectory gets the speaker's amplitude and
// speed; the GMMs are kept (a few thousand frames of one speaker do not re-estimate a joint
// density over 7 dimensions). `items` (one per sample clip) and the replaced targets are
// recorded in the model file. Errors: a model without global variance, a sample shorter than
// min_sample_seconds, a clip without motion (no template or no change in some angle),
// non-finite motion. Deterministic.
Result<FramewiseModel> AdaptGlobalVariance(const FramewiseModel& model,
                                           const std::vector<RotationCurve>& sample,
                                           const std::vector<ProvenanceItem>& items,
                                           double min_sample_seconds = 20.0);

// Errors: no clips, a clip with fewer than 3 usable frames, motion not at 100 Hz, no voiced
// frame at all, non-finite values.
Result<FramewiseModel> TrainFramewise(const std::vector<TrainingClip>& clips,
                                      const FramewiseTrainOptions& options,
                                      Provenance provenance = {});

}  // namespace headwarp::baseline
