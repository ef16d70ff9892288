#include "synth/model/events.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"
#include "core/clock.h"

namespace headwarp::model {
namespace {

using motion::Template;

double SafeLog(double v, double floor) { return std::log(std::max(v, floor)); }

struct MeanSd {
  double mean = 0, sd = 1;
};
MeanSd Moments(const std::vector<double>& v, const std::vector<uint8_t>* mask) {
  double s = 0, s2 = 0;
  int64_t n = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    if (mask != nullptr && (i >= mask->size() || (*mask)[i] == 0)) continue;
    if (!std::isfinite(v[i])) continue;
    s += v[i];
    s2 += v[i] * v[i];
    ++n;
  }
  MeanSd m;
  if (n == 0) return m;
  m.mean = s / n;
  const double var = std::max(0.0, s2 / n - m.mean * m.mean);
  m.sd = var > 1e-18 ? std::sqrt(var) : 1.0;
  return m;
}

double At(const std::vector<double>& v, int64_t frame) {
  if (v.empty()) return 0.0;
  return v[std::clamp<int64_t>(frame, 0, static_cast<int64_t>(v.size()) - 1)];
}

// Index of the template active at t (start_s <= t < start_s + d), clamped to the ends.
size_t ActiveTemplate(const std::vector<Template>& t, double time_s) {
  auto it = std::upper_bound(t.begin(), t.end(), time_s,
                             [](double x, const Template& tm) { return x < tm.start_s; });
  if (it == t.begin()) return 0;
  return static_cast<size_t>(it - t.begin()) - 1;
}

}  // namespace

Eigen::VectorXd SelectorFeatures(int angle, int prev_state, const Eigen::VectorXd& u) {
  HW_CHECK(angle >= 0 && angle < kNumAngles) << "angle " << angle;
  HW_CHECK(prev_state >= -1 && prev_state < kNumStates) << "prev_state " << prev_state;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(u.size() + 2 * kNumAngles);
  x.head(u.size()) = u;
  x[u.size() + angle] = 1.0;
  if (prev_state >= 0) x[u.size() + kNumAngles + prev_state] = 1.0;
  return x;
}

FeatureNormalisation ComputeNormalisation(const features::FeatureTrack& track) {
  FeatureNormalisation n;
  const MeanSd e = Moments(track.log_energy_smooth, nullptr);
  const MeanSd de = Moments(track.d_log_energy_smooth, nullptr);
  const MeanSd l = Moments(track.loudness_smooth, nullptr);
  bool any_voiced = false;
  for (uint8_t v : track.voiced) any_voiced = any_voiced || v != 0;
  const MeanSd f = Moments(track.log_f0_interp, any_voiced ? &track.voiced : nullptr);
  n.log_energy_mean = e.mean;
  n.log_energy_sd = e.sd;
  n.d_log_energy_mean = de.mean;
  n.d_log_energy_sd = de.sd;
  n.loudness_mean = l.mean;
  n.loudness_sd = l.sd;
  n.log_f0_mean = f.mean;
  n.log_f0_sd = f.sd;
  return n;
}

Eigen::VectorXd ComputeInputs(const std::vector<std::string>& inputs, int angle,
                              const std::array<AngleContext, kNumAngles>& context,
                              const features::FeatureTrack& track, const FeatureNormalisation& norm,
                              int64_t frame, double min_amplitude_rad) {
  const int width = InputDims(inputs);
  Eigen::VectorXd u(width);
  int i = 0;
  const Template& self = context[angle].current;
  const double min_d = 1e-3;
  for (const auto& name : inputs) {
    if (name == "prev_log_duration") {
      u[i++] = SafeLog(self.duration_s, min_d);
    } else if (name == "prev_log_amplitude") {
      u[i++] = SafeLog(self.amplitude, min_amplitude_rad);
    } else if (name == "signed_position") {
      // The new move goes against the ended one (Eq. 18 alternation).
      const double new_direction = self.direction > 0 ? -1.0 : 1.0;
      u[i++] = new_direction * self.end_value;
    } else if (name == "other_log_duration" || name == "other_log_amplitude" ||
               name == "other_phase") {
      for (int j = 0; j < kNumAngles; ++j) {
        if (j == angle) continue;
        const AngleContext& c = context[j];
        if (name == "other_log_duration") {
          u[i++] = SafeLog(c.current.duration_s, min_d);
        } else if (name == "other_log_amplitude") {
          u[i++] = SafeLog(c.current.amplitude, min_amplitude_rad);
        } else {
          u[i++] = std::clamp(c.phase, 0.0, 1.0);
        }
      }
    } else if (name == "log_energy") {
      u[i++] = (At(track.log_energy_smooth, frame) - norm.log_energy_mean) / norm.log_energy_sd;
    } else if (name == "d_log_energy") {
      u[i++] =
          (At(track.d_log_energy_smooth, frame) - norm.d_log_energy_mean) / norm.d_log_energy_sd;
    } else if (name == "loudness") {
      u[i++] = (At(track.loudness_smooth, frame) - norm.loudness_mean) / norm.loudness_sd;
    } else if (name == "log_f0") {
      u[i++] = (At(track.log_f0_interp, frame) - norm.log_f0_mean) / norm.log_f0_sd;
    } else if (name == "voicing") {
      u[i++] = At(track.voicing_prob, frame);
    } else if (name == "log_energy_ahead" || name == "voicing_ahead") {
      const int64_t last =
          std::min<int64_t>(frame + NumFrames(kAheadWindowS, track.rate_hz), track.size() - 1);
      double sum = 0;
      int64_t count = 0;
      for (int64_t k = std::max<int64_t>(frame, 0); k <= last; ++k, ++count) {
        const bool voiced = k < static_cast<int64_t>(track.voiced.size()) && track.voiced[k] != 0;
        sum += name == "voicing_ahead" ? (voiced ? 1.0 : 0.0) : At(track.log_energy_smooth, k);
      }
      const double mean = count > 0 ? sum / static_cast<double>(count) : 0.0;
      u[i++] = name == "voicing_ahead" ? mean : (mean - norm.log_energy_mean) / norm.log_energy_sd;
    } else {
      HW_CHECK(false) << "unknown input " << name;
    }
  }
  HW_CHECK_EQ(i, width);
  return u;
}

RotationCurve CentreMotion(const RotationCurve& motion) {
  RotationCurve out = motion;
  if (motion.empty()) return out;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& r : motion.r) mean += r;
  mean /= static_cast<double>(motion.size());
  for (Vec3& r : out.r) r -= mean;
  return out;
}

ClipEvents ExtractEvents(const TrainingClip& clip, const std::vector<std::string>& inputs,
                         motion::TemplateShape shape, const motion::SegmentationOptions& seg,
                         const AngleThresholds& thresholds) {
  ClipEvents out;
  const RotationCurve centred = CentreMotion(clip.motion);
  out.templates = motion::SegmentCurve(centred, seg);
  const FeatureNormalisation norm = ComputeNormalisation(clip.features);
  for (int a = 0; a < kNumAngles; ++a) {
    const auto& tl = out.templates[a];
    for (size_t i = 1; i < tl.size(); ++i) {
      const Template& t = tl[i];
      if (t.boundary || !(t.duration_s > 0)) continue;
      const double tau = t.start_s;
      std::array<AngleContext, kNumAngles> ctx;
      for (int j = 0; j < kNumAngles; ++j) {
        if (j == a) {
          ctx[j].current = tl[i - 1];
          ctx[j].phase = 1.0;
          continue;
        }
        const auto& other = out.templates[j];
        if (other.empty()) continue;
        const Template& c = other[ActiveTemplate(other, tau)];
        ctx[j].current = c;
        ctx[j].phase = c.duration_s > 0 ? (tau - c.start_s) / c.duration_s : 0.0;
      }
      ChangeEvent e;
      e.angle = a;
      e.time_s = tau;
      e.state = motion::StateOf(motion::TemplateFrequencyHz(t, shape), thresholds[a]);
      const Template& ended = tl[i - 1];
      if (!ended.boundary && ended.duration_s > 0) {
        e.prev_state = static_cast<int>(
            motion::StateOf(motion::TemplateFrequencyHz(ended, shape), thresholds[a]));
      }
      e.log_duration = std::log(t.duration_s);
      e.log_amplitude = SafeLog(t.amplitude, seg.min_excursion_rad);
      e.inputs = ComputeInputs(inputs, a, ctx, clip.features, norm,
                               NearestFrame(tau, clip.features.rate_hz), seg.min_excursion_rad);
      out.events.push_back(std::move(e));
    }
  }
  std::stable_sort(out.events.begin(), out.events.end(),
                   [](const ChangeEvent& x, const ChangeEvent& y) {
                     return x.time_s < y.time_s || (x.time_s == y.time_s && x.angle < y.angle);
                   });
  return out;
}

}  // namespace headwarp::model
