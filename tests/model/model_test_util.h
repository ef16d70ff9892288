// Test helpers: a known template process (states with known proportions, log-normal durations
// and amplitudes per state) rendered to a RotationCurve, and synthetic feature tracks.
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include "core/random.h"
#include "synth/features/feature_track.h"
#include "synth/model/template_model.h"
#include "synth/motion/templates.h"

namespace headwarp::model::testing {

struct KnownProcess {
  std::array<double, 3> state_prob = {0.6, 0.3, 0.1};
  // Half-cosine durations (s) per state, medians, inside Hadar's bands (f = 1/(2d)).
  std::array<double, 3> median_duration_s = {0.6, 0.2, 0.1};
  std::array<double, 3> min_duration_s = {0.30, 0.15, 0.07};
  std::array<double, 3> max_duration_s = {2.00, 0.26, 0.13};
  std::array<double, 3> median_amplitude_deg = {3.0, 1.5, 0.9};
  double log_sd = 0.25;
  // When set, states follow this Markov chain ([previous][next]) instead of being drawn
  // independently with state_prob.
  std::optional<std::array<std::array<double, 3>, 3>> transition;
};

// Generated templates and their states, per angle.
struct GeneratedMotion {
  RotationCurve curve;
  std::array<std::vector<motion::Template>, 3> templates;
  std::array<std::vector<int>, 3> states;
};

inline GeneratedMotion GenerateKnownMotion(const KnownProcess& p, double duration_s,
                                           uint64_t seed) {
  GeneratedMotion g;
  Rng rng(seed);
  const double rate = 100.0;
  const int64_t n = static_cast<int64_t>(duration_s * rate);
  Eigen::VectorXd w(3);
  w << p.state_prob[0], p.state_prob[1], p.state_prob[2];
  for (int a = 0; a < 3; ++a) {
    motion::Template t;
    t.start_s = 0;
    t.duration_s = 0.5;
    t.amplitude = 0.02;
    t.start_value = 0;
    t.end_value = 0.02;
    t.offset = 0.02;
    t.direction = 1;
    g.templates[a].push_back(t);
    g.states[a].push_back(0);
    while (g.templates[a].back().start_s + g.templates[a].back().duration_s < duration_s) {
      const int prev = g.states[a].back();
      Eigen::VectorXd row = w;
      if (p.transition)
        row << (*p.transition)[prev][0], (*p.transition)[prev][1], (*p.transition)[prev][2];
      const int s = rng.Categorical(row);
      double d = p.median_duration_s[s] * std::exp(p.log_sd * rng.Normal());
      d = std::clamp(d, p.min_duration_s[s], p.max_duration_s[s]);
      d = std::round(d * rate) / rate;  // extrema on frames
      double amp_deg = p.median_amplitude_deg[s] * std::exp(p.log_sd * rng.Normal());
      amp_deg = std::max(amp_deg, 0.6);
      motion::Template next =
          motion::NextTemplate(g.templates[a].back(), d, amp_deg * 0.017453292519943295);
      // Mean reversion so the angle stays near 0: a move away from 0 beyond 6 degrees is
      // shortened (kept above the segmentation threshold).
      const double limit = 6.0 * 0.017453292519943295;
      if (std::abs(next.end_value) > limit && next.end_value * next.direction > 0) {
        next = motion::NextTemplate(g.templates[a].back(), d, 0.6 * 0.017453292519943295);
      }
      g.templates[a].push_back(next);
      g.states[a].push_back(s);
    }
  }
  g.curve.rate_hz = rate;
  g.curve.r.assign(n, Vec3::Zero());
  for (int a = 0; a < 3; ++a) {
    const auto x = motion::Reconstruct(g.templates[a], motion::TemplateShape::kHalfCosine, rate, n);
    for (int64_t i = 0; i < n; ++i) g.curve.r[i][a] = x[i];
  }
  return g;
}

inline features::FeatureTrack SyntheticFeatures(int64_t frames, uint64_t seed) {
  features::FeatureTrack t;
  Rng rng(seed);
  t.rate_hz = 100.0;
  double e = 0, f = 0;
  for (int64_t i = 0; i < frames; ++i) {
    e = 0.97 * e + 0.3 * rng.Normal();
    f = 0.99 * f + 0.05 * rng.Normal();
    const bool voiced = e > -0.5;
    const double f0 = 150.0 * std::exp(0.2 * f);
    t.f0_hz.push_back(voiced ? f0 : 0.0);
    t.voicing_prob.push_back(voiced ? 0.8 : 0.2);
    t.log_energy.push_back(-6.0 + e);
    t.log_energy_smooth.push_back(-6.0 + e);
    t.d_log_energy.push_back(0.0);
    t.d_log_energy_smooth.push_back(0.0);
    t.loudness.push_back(1.0 + 0.1 * e);
    t.loudness_smooth.push_back(1.0 + 0.1 * e);
    t.log_f0_interp.push_back(std::log(f0));
    t.voiced.push_back(voiced ? 1 : 0);
  }
  for (size_t i = 1; i < t.log_energy_smooth.size(); ++i) {
    t.d_log_energy_smooth[i] = t.log_energy_smooth[i] - t.log_energy_smooth[i - 1];
    t.d_log_energy[i] = t.d_log_energy_smooth[i];
  }
  return t;
}

// Training clips from the known process, each with its own synthetic features.
inline std::vector<TrainingClip> KnownClips(const KnownProcess& p, int count, double seconds,
                                            uint64_t seed) {
  std::vector<TrainingClip> clips;
  for (int c = 0; c < count; ++c) {
    TrainingClip clip;
    clip.id = "clip" + std::to_string(c);
    clip.motion = GenerateKnownMotion(p, seconds, seed + 17 * c).curve;
    clip.features = SyntheticFeatures(clip.motion.size(), seed + 1000 + c);
    clips.push_back(std::move(clip));
  }
  return clips;
}

// The tests' training options: the per-angle one-component input model instead of the
// default "select" (which fits every candidate over held-out clips, about 30 times the work;
// it has its own test, InputModelSelectionIsHeldOutAndRecorded), so that the tests of
// everything else stay quick under the sanitizers.
inline TrainingOptions TestOptions() {
  TrainingOptions o;
  o.shape = motion::TemplateShape::kHalfCosine;
  o.thresholds = ThresholdMethod::kHadar;
  o.input_model = InputPooling::kAngle;
  o.input_components = 1;
  o.transition = Transition::kMarkov;  // "select" refits per held-out clip; it has its own test
  o.threshold_scope = ThresholdScope::kPooled;  // "select" trains twice; it has its own test
  o.state_selector = StateSelectorKind::kGmm;   // "logistic" and "select" have their own tests
  return o;
}

}  // namespace headwarp::model::testing
