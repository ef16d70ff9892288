// The frame-wise baseline (paper §3, Eq. 19, after Le, Ma & Deng 2012): head rotation chosen
// frame by frame as the most probable pose given the speech features of that frame and the
// two previous poses.
//
// Per 100 Hz frame t the pose r_t = (alpha, beta, gamma) (rotation-vector components,
// radians, each training clip centred on its mean pose) enters the model through
//   y_t = (alpha, beta, gamma, v_t, a_t),  v_t = |r_t - r_{t-1}|,  a_t = |r_t - 2 r_{t-1} +
//   r_{t-2}|
// (radians per frame and per frame^2), together with the acoustic vector f_t = (log F0,
// loudness), each z-normalised over the file it comes from (so neither the recording level nor
// the speaker's pitch range matters; documented in docs/baseline.md). Two variants:
//   - kJoint (the paper, Eq. 19): one full-covariance GMM over (y_t, f_t); per frame
//       r_t* = argmax_r log p(alpha, beta, gamma, v(r), a(r), F0_t, L_t);
//   - kLe2012 (Le et al.'s original, as in the public VisualProsody re-implementation): one
//       GMM per angle over (angle, f_t), one over (v, f_t), one over (a, f_t); per frame
//       r_t* = argmin_r -sum_angles log p - 1/8 log p(v, f) - 1/16 log p(a, f).
// Stages of Synthesize, in order:
//   1. features -> per-frame acoustic vectors (the model's FeatureConfig);
//   2. per frame, each GMM conditioned on f_t (component weights and conditional means; the
//      conditional covariances are precomputed once);
//   3. maximise over r with MinimizeBoxNewton (analytic gradients and Hessians through v(r) and
//   a(r), which use
//      the smoothed norm sqrt(|d|^2 + eps^2) - eps, eps = speed_epsilon_rad), warm-started at
//      r_{t-1}, inside the pose limits recorded in the model;
//   4. unvoiced frames (F0 = 0): kSeparateModel uses GMMs trained on unvoiced frames over
//      (y, loudness) (motion goes on through pauses), kHold repeats r_{t-1} (Le et al.,
//      VisualProsody). Either way every frame of the audio gets a pose.
//   5. with global-variance compensation (GlobalVariance, after Toda, Black & Tokuda 2007;
//      variants "joint_gv", "le2012_gv"): the remedy for the over-smoothing of GMM regression,
//      made smoothness-aware, robust and tail-preserving. Three statistics of natural motion
//      are pulled to the training's, in two steps:
//      a. per angle (CompensateGlobalVariance): the median template amplitude (A: the
//         excursion between consecutive extrema, motion::SegmentAngle, as the evaluation
//         measures it) and the median absolute frame-to-frame change (S, the median of
//         |r_t - r_{t-1}|). Medians, not the variances of the classical GV: natural motion
//         concentrates its variance in rare large movements and slow drift, so a trajectory
//         holding natural variance spread evenly moves more than natural motion nearly all of
//         the time. The trajectory is smoothed (zero-phase first-order filter, forward and
//         backward, SmoothZeroPhase) with the coefficient lambda for which, scaled about its
//         mean to median |delta| S, its median template amplitude is A (bisection on lambda:
//         at a fixed median speed smoothing lengthens the movements and raises their
//         amplitude; lambda 0 when the amplitude is already at or above A, at most
//         kMaxGvSmoothing), then scaled about its mean to median |delta| S.
//      b. jointly (ExpandSpeedTails): the spread of the angular speed, R = p95 / p50 of the
//         frame speed |r_{t+1} - r_t| (three angles, pooled over the training frames). Step a
//         leaves the light tails of a smoothed GMM trajectory (p95 about 2x its median;
//         natural motion about 3.7x): every velocity is multiplied by (s_t / s50)^(q - 1),
//         s_t the frame's speed and s50 the utterance's median, with the exponent q that
//         makes the utterance's p95 / p50 equal R (q = ln R / ln(s95 / s50), within
//         [kMinGvExponent, kMaxGvExponent]). The speed map s -> s50 (s / s50)^q is monotone,
//         so the median speed is kept and the p95 becomes R s50 exactly; the direction of
//         motion is kept. The velocities are summed again from the first pose, and the
//         slow drift the summation accumulates (the difference to the step-a trajectory,
//         low-passed with time constant kGvDriftTimeConstantS, zero-phase) is subtracted,
//         which leaves movements faster than about 0.1 Hz as expanded.
//      a'. step b lengthens and enlarges the movements (slow stretches get slower, so small
//         reversals fall under the segmentation's hysteresis); so step a is run once more with
//         each angle's amplitude target divided by the factor step b raised its median
//         template amplitude by, then step b again (ApplyGlobalVariance).
//      c. the overall level (BalanceMotionLevel): one scale k about each angle's mean, the
//         geometric mean of the factors that would bring the median frame speed to the
//         training's (V) and the median template amplitude pooled over the angles to the
//         training's (P). The GMM trajectory's movements are longer than natural ones, so no
//         single scale lands both; k makes their ratios to the targets equal (k within
//         [kMinGvLevelScale, kMaxGvLevelScale]).
//      Then each angle is clamped to the pose limits. The result is continuous and smooth
//      wherever step a's is (a smooth gain on a smooth velocity, then linear maps). A, S, R, V
//      and P are recorded in the model file.
// The output covers the whole track: one pose per feature frame, 100 Hz, deterministic (no
// randomness; a pure function of the features and the model).
//
//   HW_ASSIGN_OR_RETURN(FramewiseModel m, FramewiseModel::Load("models/framewise.json"));
//   HW_ASSIGN_OR_RETURN(RotationCurve c, m.Synthesize(track));
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/curve.h"
#include "core/status.h"
#include "synth/baseline/box_minimizer.h"
#include "synth/features/feature_track.h"
#include "synth/gmm/gmm.h"

namespace headwarp::baseline {

// Version 2: each GMM in synth/gmm/gmm_json.h's layout (version 1 had its own).
inline constexpr int kFramewiseModelVersion = 2;

// Vectors and matrices of at most 8 entries per side, on the stack (no heap allocation in the
// per-frame loop).
using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 8, 1>;
using SmallMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 8, 8>;

enum class FramewiseVariant { kJoint, kLe2012 };
enum class UnvoicedPolicy { kSeparateModel, kHold };

std::string_view VariantName(FramewiseVariant v);       // "joint", "le2012"
std::string_view UnvoicedPolicyName(UnvoicedPolicy p);  // "separate_model", "hold"
Result<FramewiseVariant> ParseVariant(std::string_view name);
// "joint", "le2012", "joint_gv", "le2012_gv": the variant and whether global-variance
// compensation is on.
Result<std::pair<FramewiseVariant, bool>> ParseVariantAndGv(std::string_view name);
Result<UnvoicedPolicy> ParseUnvoicedPolicy(std::string_view name);

// How a FeatureTrack becomes acoustic vectors; stored in the model, applied identically at
// training and synthesis.
struct FeatureConfig {
  bool normalise_per_file = true;  // z-score ln F0 (over voiced frames) and loudness per file
  bool smoothed_loudness = false;  // the 13-frame loudness_smooth instead of raw loudness
};

// One GMM of the objective: over the motion dims listed (indices into y: 0..2 angles,
// 3 speed, 4 acceleration) followed by the acoustic dims (ln F0 z, loudness z when voiced;
// loudness z only for the unvoiced model).
struct FramewiseTerm {
  std::string name;  // "joint", "alpha", "speed", ...
  std::vector<int> motion_dims;
  double weight = 1.0;  // multiplies -log p in the objective
  gmm::Gmm gmm;
  // Held-out selection of the number of components (recorded in the model file).
  std::vector<int> candidates;
  std::vector<double> heldout_mean_loglik;  // per candidate, nats per frame
  int train_frames = 0;
  int heldout_frames = 0;
};

struct ProvenanceItem {
  std::string name;
  std::string audio;  // as given (relative paths stay relative)
  std::string audio_sha256;
  std::string motion;
  std::string motion_sha256;
  int64_t frames = 0;  // 100 Hz frames used
};

// Global-variance compensation (stage 5 of the header comment).
struct GlobalVariance {
  bool enabled = false;
  // Per angle, pooled over the training clips: A, the median amplitude of the templates
  // (non-boundary, motion::SegmentAngle's defaults), and S, the median |r_t - r_{t-1}| (rad per
  // 100 Hz frame).
  Vec3 target_amplitude_rad = Vec3::Zero();
  Vec3 target_abs_delta_rad = Vec3::Zero();
  // R: p95 / p50 of the frame speed |r_{t+1} - r_t| over the three angles, pooled; V: its
  // p50 (rad per 100 Hz frame); P: the median template amplitude pooled over the angles.
  double target_speed_p95_over_p50 = 0.0;
  double target_speed_p50_rad = 0.0;
  double target_amplitude_pooled_p50_rad = 0.0;
  int64_t clips = 0;  // training clips the targets were pooled over
  // Set by AdaptGlobalVariance (framewise_train.h): the speaker sample the targets now come
  // from, and the training targets they replaced. Empty sample: the training targets.
  std::vector<ProvenanceItem> adapted_sample;
  double adapted_seconds = 0.0;
  Vec3 trained_amplitude_rad = Vec3::Zero(), trained_abs_delta_rad = Vec3::Zero();
  double trained_speed_p95_over_p50 = 0.0;
  double trained_speed_p50_rad = 0.0, trained_amplitude_pooled_p50_rad = 0.0;
};

inline constexpr double kMaxGvSmoothing = 0.999;
// Step b: the exponent's range, and the time constant of the drift removed after summing.
inline constexpr double kMinGvExponent = 0.5;
inline constexpr double kMaxGvExponent = 4.0;
inline constexpr double kGvDriftTimeConstantS = 2.0;
// Step c: the range of the level scale.
inline constexpr double kMinGvLevelScale = 0.25;
inline constexpr double kMaxGvLevelScale = 4.0;

// The GV statistics of motion pooled over `curves`: per angle the median template amplitude
// and the median absolute frame-to-frame change (an angle without a complete template has
// amplitude 0); the median frame speed and its p95 / p50 (0 when the median speed is 0); the
// median template amplitude of the three angles' templates together.
struct GvStatistics {
  Vec3 amplitude_rad = Vec3::Zero();
  Vec3 abs_delta_rad = Vec3::Zero();
  double speed_p50_rad = 0.0;
  double speed_p95_over_p50 = 0.0;
  double amplitude_pooled_rad = 0.0;
};
GvStatistics MeasureGvStatistics(const std::vector<RotationCurve>& curves);

// The p-quantile of x, p in [0, 1]: linear interpolation between the order statistics at
// h = (n - 1) p (so the median is the mean of the two middle values for an even count); 0 when
// empty.
double Quantile(std::vector<double> x, double p);
double Median(std::vector<double> x);  // Quantile(x, 0.5)
// |r_{t+1} - r_t| over the three angles (x[a][t], equal lengths): n - 1 values.
std::vector<double> FrameSpeeds(const std::array<std::vector<double>, 3>& x);
// Median of |x_{t+1} - x_t| (0 for fewer than 2 values).
double MedianAbsDelta(const std::vector<double>& x);
// Median amplitude of x's non-boundary templates (motion::SegmentAngle); 0 when none.
double MedianTemplateAmplitude(const std::vector<double>& x, double rate_hz);
// The same over the templates of the three angles together.
double PooledMedianTemplateAmplitude(const std::array<std::vector<double>, 3>& x, double rate_hz);

// Stage 5 on one angle's trajectory x (in place, before clamping): the smoothing coefficient
// lambda chosen and the scale applied.
struct GvResult {
  double smoothing = 0.0;
  double scale = 1.0;
};
GvResult CompensateGlobalVariance(std::vector<double>& x, double target_amplitude,
                                  double target_abs_delta, double rate_hz);
// Step b on the three angles (in place): returns the exponent q applied (1: unchanged, when
// the utterance has no speed spread, e.g. it is still, or target_ratio is not above 1).
// drift_time_constant_s <= 0 skips the drift removal (then the p50 and p95 of FrameSpeeds
// are exactly s50 and target_ratio s50 when q is inside its range).
double ExpandSpeedTails(std::array<std::vector<double>, 3>& x, double target_ratio,
                        double drift_time_constant_s, double rate_hz);
// Step c on the three angles (in place): returns the scale k applied about each angle's mean,
// k = sqrt((target_speed / s50) (target_amplitude / a50)) with s50 the median frame speed and
// a50 the pooled median template amplitude, within [kMinGvLevelScale, kMaxGvLevelScale]; 1
// (unchanged) when the utterance has no speed or no complete template.
double BalanceMotionLevel(std::array<std::vector<double>, 3>& x, double target_speed,
                          double target_amplitude, double rate_hz);
// Stage 5 before clamping (steps a, b, a', b, c) on the three angles of `x`, in place.
struct GvStageResult {
  Vec3 smoothing = Vec3::Zero();         // step a' lambda per angle
  Vec3 scale = Vec3::Ones();             // step a' scale per angle
  Vec3 amplitude_factor = Vec3::Ones();  // per angle the factor step b raised A by (pass 1)
  double tail_exponent = 1.0;            // step b's q (second pass)
  double level_scale = 1.0;              // step c's k
};
GvStageResult ApplyGlobalVariance(std::array<std::vector<double>, 3>& x, const GlobalVariance& gv,
                                  double rate_hz);

struct Provenance {
  std::string software_version;
  std::string git_revision;
  std::string corpus;  // corpus file, if any
  std::string corpus_sha256;
  std::string training_command;
  std::string licence_note;
  std::vector<ProvenanceItem> items;
};

struct FramewiseSynthOptions {
  Vec3 start_pose_rad = Vec3::Zero();  // r_{-1} = r_{-2} (the training mean pose is 0)
  bool force_hold_unvoiced = false;    // kHold even when the model has unvoiced GMMs
  // Per-frame optimiser settings: 1e-9 rad steps and 1e-12 relative decrease are far below
  // anything visible (docs/baseline.md measures the effect).
  BoxMinimizerOptions minimizer{.max_iterations = 30,
                                .gradient_tolerance = 1e-6,
                                .step_tolerance = 1e-9,
                                .value_tolerance = 1e-12};
};

// Per-frame diagnostics of Synthesize (optional).
struct FramewiseSynthStats {
  int64_t frames = 0;
  int64_t voiced_frames = 0;
  int64_t held_frames = 0;
  int64_t optimiser_iterations = 0;
  int64_t optimiser_evaluations = 0;
  int64_t frames_at_limit = 0;              // some angle ended on a pose limit
  Vec3 gv_scale = Vec3::Ones();             // per angle S / median|delta| (1 without GV)
  Vec3 gv_smoothing = Vec3::Zero();         // per angle the smoothing coefficient lambda
  double gv_tail_exponent = 1.0;            // step b's exponent q
  Vec3 gv_amplitude_factor = Vec3::Ones();  // step a' correction per angle
  double gv_level_scale = 1.0;              // step c's k
};

class FramewiseModel {
 public:
  FramewiseVariant variant = FramewiseVariant::kJoint;
  UnvoicedPolicy unvoiced_policy = UnvoicedPolicy::kSeparateModel;
  FeatureConfig features;
  double rate_hz = 100.0;
  double speed_epsilon_rad = 1e-5;
  Vec3 lower_rad = Vec3::Constant(-DegToRad(90));
  Vec3 upper_rad = Vec3::Constant(DegToRad(90));
  std::vector<FramewiseTerm> voiced_terms;
  std::vector<FramewiseTerm> unvoiced_terms;  // empty with kHold
  GlobalVariance global_variance;
  Provenance provenance;

  // "joint", "le2012", "joint_gv", "le2012_gv".
  std::string VariantLabel() const;

  // Versioned JSON (kFramewiseModelVersion). Load rejects other versions, missing or unknown
  // fields, non-finite numbers and non-positive-definite covariances, naming file and field.
  static Result<FramewiseModel> Load(const std::filesystem::path& path);
  static Result<FramewiseModel> FromJson(std::string_view text, std::string_view what);
  std::string ToJson() const;
  Status Save(const std::filesystem::path& path) const;  // atomic

  // One pose per frame of `track` (rate must equal rate_hz). Errors: a track with
  // inconsistent channel lengths or non-finite values.
  Result<RotationCurve> Synthesize(const features::FeatureTrack& track,
                                   const FramewiseSynthOptions& options = {},
                                   FramewiseSynthStats* stats = nullptr) const;
};

// Acoustic vectors per frame (stage 1): column 0 ln F0 (z), column 1 loudness (z); ln F0 is
// NaN on unvoiced frames. Exposed for training and tests.
struct AcousticFrames {
  std::vector<std::array<double, 2>> f;
  std::vector<uint8_t> voiced;
};
Result<AcousticFrames> MakeAcousticFrames(const features::FeatureTrack& track,
                                          const FeatureConfig& config, std::string_view what);

// The objective of stage 3 at one frame, exposed for gradient tests: -sum_terms weight log p
// for pose r with previous poses r1, r2 and acoustic vector f (voiced or not).
class FrameObjective {
 public:
  FrameObjective(const FramewiseModel& model, bool voiced);
  void SetFrame(const Vec3& r1, const Vec3& r2, const std::array<double, 2>& f);
  double operator()(const Vec3& r, Vec3* gradient) const { return Evaluate(r, gradient, nullptr); }
  double operator()(const Vec3& r, Vec3* gradient, Mat3* hessian) const {
    return Evaluate(r, gradient, hessian);
  }
  // Value, gradient and Hessian (each output optional) of the objective at r.
  double Evaluate(const Vec3& r, Vec3* gradient, Mat3* hessian) const;

 private:
  struct Component {
    double log_weight_norm;  // log w_k - 1/2 log det(2 pi S_gg)
    SmallVec mu_x, mu_g;
    SmallMat chol_gg;      // lower Cholesky of S_gg
    SmallMat gain;         // S_xg S_gg^-1
    SmallMat precision;    // conditional precision (S_xx - S_xg S_gg^-1 S_gx)^-1
    double log_cond_norm;  // -1/2 log det(2 pi S_cond)
  };
  struct Term {
    std::vector<int> motion_dims;
    double weight;
    std::vector<Component> comps;
    // Per frame:
    std::vector<double> log_w;   // conditional component log weights
    std::vector<SmallVec> mean;  // conditional means
  };
  std::vector<Term> terms_;
  bool voiced_;
  double eps_;
  Vec3 r1_ = Vec3::Zero(), r2_ = Vec3::Zero();
};

}  // namespace headwarp::baseline
