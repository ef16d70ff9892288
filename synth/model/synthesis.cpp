// TemplateModel::Synthesize (template_model.h, "Synthesis") and the state choice it makes
// at every template change through the model's StateSelector.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/check.h"
#include "core/clock.h"
#include "core/random.h"
#include "synth/model/fitting.h"
#include "synth/model/state_selector.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

using motion::MotionState;
using motion::Template;

const LogisticRegression* TemplateModel::logistic_selector() const {
  return selector_ != nullptr ? LogisticSelectorRegression(*selector_) : nullptr;
}

void TemplateModel::BuildConditioners() {
  for (int a = 0; a < kNumAngles; ++a) {
    for (int s = 0; s < kNumStates; ++s) {
      const StateModel& sm = angles_[a].states[s];
      const int du = sm.duration_model.dims();
      const int da = sm.amplitude_model.dims();
      std::vector<int> u_in_d(du - 1), du_in_a(da - 1);
      std::iota(u_in_d.begin(), u_in_d.end(), 1);
      std::iota(du_in_a.begin(), du_in_a.end(), 1);
      conditioners_[a][s].duration = gmm::GmmConditioner(sm.duration_model, u_in_d);
      conditioners_[a][s].amplitude = gmm::GmmConditioner(sm.amplitude_model, du_in_a);
    }
  }
}

std::array<double, kNumStates> TemplateModel::StateLogLikelihoods(int angle,
                                                                  const Eigen::VectorXd& u) const {
  std::array<double, kNumStates> ll{};
  for (int s = 0; s < kNumStates; ++s) ll[s] = angles_[angle].states[s].input_model.LogDensity(u);
  return ll;
}

std::array<double, kNumStates> TemplateModel::StateEvidence(int angle, int prev_state,
                                                            const Eigen::VectorXd& u) const {
  HW_CHECK(prev_state >= -1 && prev_state < kNumStates) << "prev_state " << prev_state;
  auto ll = StateLogLikelihoods(angle, u);
  const AngleModel& am = angles_[angle];
  for (int s = 0; s < kNumStates; ++s) {
    ll[s] += TransitionTerm(am.transition, am.state_prior, prev_state, s, transition_weight());
  }
  return ll;
}

std::array<double, kNumStates> TemplateModel::PooledStatePrior() const {
  if (pooled_prior_.has_value()) return *pooled_prior_;
  std::array<double, kNumStates> p{};
  double n = 0;
  for (int s = 0; s < kNumStates; ++s) n += static_cast<double>(training_state_counts_[s]);
  for (int s = 0; s < kNumStates; ++s) {
    p[s] = (static_cast<double>(training_state_counts_[s]) + 1.0) / (n + kNumStates);
  }
  return p;
}

std::array<double, kNumStates> TemplateModel::DecisionScores(int angle, int prev_state,
                                                             const Eigen::VectorXd& u) const {
  HW_CHECK(selector_ != nullptr) << "the model is neither trained nor loaded";
  return selector_->DecisionScores(*this, angle, prev_state, u);
}

MotionState TemplateModel::MostLikelyState(int angle, int prev_state,
                                           const Eigen::VectorXd& u) const {
  const auto d = DecisionScores(angle, prev_state, u);
  return static_cast<MotionState>(std::max_element(d.begin(), d.end()) - d.begin());
}

std::array<double, kNumStates> TemplateModel::StatePosterior(int angle, int prev_state,
                                                             const Eigen::VectorXd& u) const {
  HW_CHECK(selector_ != nullptr) << "the model is neither trained nor loaded";
  const std::array<double, kNumStates> lp = selector_->LogPosterior(*this, angle, prev_state, u);
  double mx = -std::numeric_limits<double>::infinity();
  for (double v : lp) mx = std::max(mx, v);
  std::array<double, kNumStates> p{};
  double total = 0;
  for (int s = 0; s < kNumStates; ++s) {
    p[s] = std::isfinite(mx) ? std::exp(lp[s] - mx) : angles_[angle].state_prior[s];
    total += p[s];
  }
  for (double& x : p) x /= total;
  return p;
}

Result<RotationCurve> TemplateModel::Synthesize(const features::FeatureTrack& track,
                                                const SynthesisOptions& options,
                                                SynthesisTrace* trace) const {
  if (track.size() == 0) {
    return InvalidInput("", "the feature track is empty", "give audio of at least 25 ms");
  }
  if (!(track.rate_hz > 0)) return InvalidInput("", "feature track rate must be > 0");
  if (!std::isfinite(options.amplitude_scale) || options.amplitude_scale < 0) {
    return InvalidInput("", "amplitude scale must be finite and >= 0");
  }
  if (!options.start_pose_rad.allFinite()) return InvalidInput("", "start pose is not finite");
  const int64_t n = track.size();
  const double rate = track.rate_hz;
  const double end_s = FrameTime(n - 1, rate);
  const FeatureNormalisation norm = ComputeNormalisation(track);
  const double min_amp = min_amplitude_rad();
  Rng rng(options.seed);

  std::array<std::vector<Template>, kNumAngles> tl;
  std::array<std::vector<MotionState>, kNumAngles> states;
  std::array<double, kNumAngles> next_change{};
  std::array<int, kNumAngles> prev_state;
  prev_state.fill(-1);  // the held start has no state
  for (int a = 0; a < kNumAngles; ++a) {
    // A held start: value 0, a typical duration, a random phase, a random first direction,
    // so the three clocks do not tick together.
    Template t0;
    t0.duration_s = std::exp(angles_[a].typical_log_duration);
    t0.start_s = -rng.Uniform() * t0.duration_s;
    t0.amplitude = 0.0;
    t0.direction = rng.Uniform() < 0.5 ? 1 : -1;
    t0.boundary = true;
    tl[a].push_back(t0);
    states[a].push_back(MotionState::kSlow);
    next_change[a] = t0.start_s + t0.duration_s;
  }
  while (true) {
    int a = 0;
    for (int j = 1; j < kNumAngles; ++j) {
      if (next_change[j] < next_change[a]) a = j;
    }
    const double tau = next_change[a];
    if (tau > end_s) break;
    std::array<AngleContext, kNumAngles> ctx;
    for (int j = 0; j < kNumAngles; ++j) {
      ctx[j].current = tl[j].back();
      ctx[j].phase = j == a ? 1.0 : (tau - ctx[j].current.start_s) / ctx[j].current.duration_s;
    }
    const int64_t frame = std::clamp<int64_t>(NearestFrame(tau, rate), 0, n - 1);
    const Eigen::VectorXd u = ComputeInputs(options_.inputs, a, ctx, track, norm, frame, min_amp);
    int s = 0;
    if (options.state_selection == StateSelection::kMostLikely) {
      s = static_cast<int>(MostLikelyState(a, prev_state[a], u));
    } else {
      const auto p = StatePosterior(a, prev_state[a], u);
      s = rng.Categorical(Eigen::Map<const Eigen::VectorXd>(p.data(), kNumStates));
    }
    const StateModel& sm = angles_[a].states[s];
    const Conditioners& cond = conditioners_[a][s];
    // Duration (1 component), redrawn a few times to stay in the state's band.
    double log_d = 0;
    bool in_band = false;
    for (int attempt = 0; attempt < 8 && !in_band; ++attempt) {
      log_d = cond.duration.Sample(u, rng)[0];
      in_band = log_d >= sm.min_log_duration && log_d <= sm.max_log_duration;
    }
    log_d = std::clamp(log_d, sm.min_log_duration, sm.max_log_duration);
    // Amplitude (3 components) conditioned on the sampled duration and the inputs.
    Eigen::VectorXd given(u.size() + 1);
    given[0] = log_d;
    given.tail(u.size()) = u;
    double log_a = cond.amplitude.Sample(given, rng)[0];
    log_a = std::clamp(log_a, sm.min_log_amplitude, sm.max_log_amplitude);
    double amp = std::exp(log_a);
    // Stay inside the natural range of positions.
    const Template& prev = tl[a].back();
    const int dir = prev.direction > 0 ? -1 : 1;
    const double room = dir > 0 ? angles_[a].max_position_rad - prev.end_value
                                : prev.end_value - angles_[a].min_position_rad;
    amp = std::clamp(amp, 0.0, std::max(room, 0.0));
    Template next = motion::NextTemplate(prev, std::exp(log_d), amp);  // Eq. 3-4
    next.start_s = tau;
    next.boundary = false;
    tl[a].push_back(next);
    states[a].push_back(static_cast<MotionState>(s));
    prev_state[a] = s;
    next_change[a] = tau + next.duration_s;
  }

  RotationCurve curve;
  curve.rate_hz = rate;
  curve.r.assign(n, options.start_pose_rad);
  for (int a = 0; a < kNumAngles; ++a) {
    size_t k = 0;
    const auto& t = tl[a];
    for (int64_t i = 0; i < n; ++i) {
      const double time = FrameTime(i, rate);
      while (k + 1 < t.size() && t[k + 1].start_s <= time) ++k;
      const double v = motion::TemplateValue(t[k], shape_, time - t[k].start_s);
      curve.r[i][a] += options.amplitude_scale * v;
    }
  }
  if (trace != nullptr) {
    trace->templates = std::move(tl);
    trace->states = std::move(states);
  }
  return curve;
}

}  // namespace headwarp::model
