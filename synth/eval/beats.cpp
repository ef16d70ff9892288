#include "synth/eval/beats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/check.h"
#include "synth/eval/distributions.h"

namespace headwarp::eval {

std::vector<double> SpeedMinimaTimes(std::span<const double> speed, double rate_hz, double fraction,
                                     BeatRule rule) {
  HW_CHECK(rate_hz > 0.0);
  std::vector<double> times;
  const size_t n = speed.size();
  if (n < 3) return times;
  double mean = 0.0;
  for (double s : speed) mean += s;
  mean /= static_cast<double>(n);
  const double threshold = fraction * mean;

  // Local minima; a flat bottom (equal neighbours) counts once, at its first sample.
  std::vector<size_t> minima;
  for (size_t k = 1; k + 1 < n; ++k) {
    if (!(speed[k] < speed[k - 1])) continue;
    size_t e = k;
    while (e + 1 < n && speed[e + 1] == speed[k]) ++e;
    if (e + 1 < n && speed[e + 1] > speed[k]) minima.push_back(k);
    k = e;
  }
  for (size_t m = 0; m < minima.size(); ++m) {
    const size_t k = minima[m];
    bool keep = false;
    if (rule == BeatRule::kMinimumAboveFraction) {
      keep = speed[k] > threshold;
    } else {
      const size_t left_begin = m == 0 ? 0 : minima[m - 1];
      const size_t right_end = m + 1 == minima.size() ? n - 1 : minima[m + 1];
      const double left_peak =
          *std::max_element(speed.begin() + static_cast<std::ptrdiff_t>(left_begin),
                            speed.begin() + static_cast<std::ptrdiff_t>(k) + 1);
      const double right_peak =
          *std::max_element(speed.begin() + static_cast<std::ptrdiff_t>(k),
                            speed.begin() + static_cast<std::ptrdiff_t>(right_end) + 1);
      keep = std::min(left_peak, right_peak) - speed[k] >= threshold && threshold > 0.0;
    }
    if (keep) times.push_back((static_cast<double>(k) + 0.5) / rate_hz);
  }
  return times;
}

std::vector<double> MotionBeatTimes(const RotationCurve& curve, const MotionBeatOptions& options) {
  const Kinematics k = ComputeKinematics(curve, options.kinematics);
  return SpeedMinimaTimes(k.speed_rad_s, k.rate_hz, options.min_prominence_fraction, options.rule);
}

std::vector<double> OnsetStrength(const features::FeatureTrack& track) {
  const auto& loud = track.loudness;
  std::vector<double> strength(loud.size(), 0.0);
  for (size_t i = 1; i < loud.size(); ++i) strength[i] = std::max(0.0, loud[i] - loud[i - 1]);
  return strength;
}

std::vector<double> AudioOnsetTimes(const features::FeatureTrack& track,
                                    const OnsetOptions& options) {
  HW_CHECK(track.rate_hz > 0.0);
  const std::vector<double> s = OnsetStrength(track);
  std::vector<double> times;
  if (s.size() < 3) return times;
  std::vector<double> positive;
  for (double v : s) {
    if (v > 0.0) positive.push_back(v);
  }
  if (positive.empty()) return times;  // silence or monotone fade: no onsets
  const double delta = options.delta_fraction * Quantile(positive, 0.95);
  const auto n = static_cast<int64_t>(s.size());
  const auto peak_w =
      static_cast<int64_t>(std::llround(options.peak_half_window_s * track.rate_hz));
  const auto mean_w =
      static_cast<int64_t>(std::llround(options.mean_half_window_s * track.rate_hz));
  const double min_gap_frames = options.min_gap_s * track.rate_hz;
  // Prefix sums for the local mean.
  std::vector<double> prefix(s.size() + 1, 0.0);
  for (size_t i = 0; i < s.size(); ++i) prefix[i + 1] = prefix[i] + s[i];
  int64_t last = std::numeric_limits<int64_t>::min() / 2;
  for (int64_t i = 1; i < n; ++i) {
    if (s[i] <= 0.0) continue;
    const int64_t a = std::max<int64_t>(0, i - peak_w), b = std::min<int64_t>(n - 1, i + peak_w);
    bool is_max = true;
    for (int64_t j = a; j <= b && is_max; ++j) {
      // Ties go to the earliest sample so a plateau gives one onset.
      if (s[j] > s[i] || (j < i && s[j] == s[i])) is_max = false;
    }
    if (!is_max) continue;
    const int64_t ma = std::max<int64_t>(0, i - mean_w), mb = std::min<int64_t>(n - 1, i + mean_w);
    const double local_mean = (prefix[mb + 1] - prefix[ma]) / static_cast<double>(mb - ma + 1);
    if (s[i] < local_mean + delta) continue;
    if (static_cast<double>(i - last) < min_gap_frames) continue;
    times.push_back(FrameTime(i, track.rate_hz));
    last = i;
  }
  return times;
}

BeatConsistency ScoreBeats(std::span<const double> audio_onsets_s,
                           std::span<const double> motion_beats_s, double sigma_s) {
  HW_CHECK(sigma_s > 0.0);
  BeatConsistency bc;
  bc.num_audio_onsets = static_cast<int>(audio_onsets_s.size());
  bc.num_motion_beats = static_cast<int>(motion_beats_s.size());
  if (audio_onsets_s.empty()) {
    bc.score = std::numeric_limits<double>::quiet_NaN();
    bc.mean_abs_dt_s = std::numeric_limits<double>::quiet_NaN();
    return bc;
  }
  if (motion_beats_s.empty()) {
    bc.score = 0.0;
    bc.mean_abs_dt_s = std::numeric_limits<double>::infinity();
    return bc;
  }
  std::vector<double> beats(motion_beats_s.begin(), motion_beats_s.end());
  std::sort(beats.begin(), beats.end());
  double score = 0.0, dt_sum = 0.0;
  for (double t : audio_onsets_s) {
    const auto it = std::lower_bound(beats.begin(), beats.end(), t);
    double dt = std::numeric_limits<double>::infinity();
    if (it != beats.end()) dt = std::min(dt, *it - t);
    if (it != beats.begin()) dt = std::min(dt, t - *(it - 1));
    score += std::exp(-dt * dt / (2.0 * sigma_s * sigma_s));
    dt_sum += dt;
  }
  bc.score = score / static_cast<double>(audio_onsets_s.size());
  bc.mean_abs_dt_s = dt_sum / static_cast<double>(audio_onsets_s.size());
  return bc;
}

}  // namespace headwarp::eval
