// Beat consistency between head motion and speech (EMAGE / BEAT "BC", docs/references.md §6.1).
//
// Stages, in order:
//   1. motion beats: local minima of the head's angular speed (ComputeKinematics on SO(3), at
//      the analysis rate), kept when they stand out of the speed curve by at least
//      `min_prominence_fraction` x the mean speed (see BeatRule for the exact rule and why);
//   2. audio onsets from a FeatureTrack: onset strength = half-wave-rectified frame-to-frame
//      rise of openSMILE loudness (I/1e-6)^0.3, i.e. a one-band "energy flux"; peaks that are
//      the maximum within +-`peak_half_window_s`, rise above the local mean by
//      `delta_fraction` x the 95th percentile of the strength, and are at least
//      `min_gap_s` apart. (The FeatureTrack is the one signal every system shares; a
//      waveform spectral flux would need its own FFT framing and is not used.)
//   3. score = mean over audio onsets of exp(-dt^2 / (2 sigma^2)), dt = distance in seconds
//      to the nearest motion beat, sigma = 0.3 s. In [0, 1]; 1 = a motion beat at every onset.
// Times are seconds on the project clock (frame i at i / rate_hz). Speed sample k lies
// between frames k and k+1, so its time is (k + 0.5) / rate_hz.
#pragma once

#include <span>
#include <vector>

#include "core/curve.h"
#include "synth/eval/kinematics.h"
#include "synth/features/feature_track.h"

namespace headwarp::eval {

enum class BeatRule {
  // A local minimum k of speed s is a beat when min(left peak, right peak) - s[k] >=
  // fraction x mean(s), the peaks being the speed maxima between k and the neighbouring
  // local minima. Drops the jitter minima of a still or noisily tracked head. Default.
  kProminence,
  // The wording of docs/references.md §6.1 read literally: a local minimum with
  // s[k] > fraction x mean(s).
  kMinimumAboveFraction,
};

struct MotionBeatOptions {
  KinematicsOptions kinematics;          // analysis rate (default 30 Hz)
  double min_prominence_fraction = 0.1;  // of the mean speed
  BeatRule rule = BeatRule::kProminence;
};

struct OnsetOptions {
  double peak_half_window_s = 0.03;  // an onset is the maximum within +- this
  double mean_half_window_s = 0.1;   // the local mean it must exceed
  double delta_fraction = 0.1;       // x the 95th percentile of the onset strength
  double min_gap_s = 0.1;            // minimum spacing of consecutive onsets
};

// Motion-beat times (seconds), ascending.
std::vector<double> MotionBeatTimes(const RotationCurve& curve,
                                    const MotionBeatOptions& options = {});
// Speed minima of an already computed speed series at `rate_hz` (sample k at (k+0.5)/rate).
std::vector<double> SpeedMinimaTimes(std::span<const double> speed, double rate_hz, double fraction,
                                     BeatRule rule);

// Onset strength per frame of the track (0 for frame 0), and the picked onset times (s).
std::vector<double> OnsetStrength(const features::FeatureTrack& track);
std::vector<double> AudioOnsetTimes(const features::FeatureTrack& track,
                                    const OnsetOptions& options = {});

struct BeatConsistency {
  double score = 0.0;          // mean exp(-dt^2 / 2 sigma^2); NaN without audio onsets
  double mean_abs_dt_s = 0.0;  // mean distance from an onset to its nearest motion beat
  int num_audio_onsets = 0;
  int num_motion_beats = 0;
};

// Step 3 on given times. No motion beats gives score 0 (and mean_abs_dt_s = +inf).
BeatConsistency ScoreBeats(std::span<const double> audio_onsets_s,
                           std::span<const double> motion_beats_s, double sigma_s = 0.3);

}  // namespace headwarp::eval
