#include "synth/model/adapt.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <nlohmann/json.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/version.h"
#include "synth/gmm/map_adapt.h"
#include "synth/model/model_json.h"
#include "synth/model/state_selector.h"

namespace headwarp::model {

// Access to the model's parameters for the edits of this file (declared a friend in
// template_model.h).
class ModelEditor {
 public:
  static std::array<AngleModel, kNumAngles>& Angles(TemplateModel& m) { return m.angles_; }
  static AngleThresholds& Thresholds(TemplateModel& m) { return m.angle_thresholds_; }
  static motion::StateThresholds& PooledThresholds(TemplateModel& m) { return m.thresholds_; }
  static std::shared_ptr<const StateSelector>& Selector(TemplateModel& m) { return m.selector_; }
  static void SetPooledPrior(TemplateModel& m, const std::array<double, kNumStates>& p) {
    m.pooled_prior_ = p;
  }
  static void AddEdit(TemplateModel& m, std::string json) {
    m.edits_json_.push_back(std::move(json));
  }
  static void Rebuild(TemplateModel& m) { m.BuildConditioners(); }
  // log p(log d | u, s) + log p(log a | log d, u, s).
  static double EmissionLogLikelihood(const TemplateModel& m, const ChangeEvent& e) {
    const int s = static_cast<int>(e.state);
    const StateModel& sm = m.angles_[e.angle].states[s];
    const auto& cond = m.conditioners_[e.angle][s];
    const int u_dims = static_cast<int>(e.inputs.size());
    Eigen::VectorXd du(u_dims + 1), adu(u_dims + 2);
    du << e.log_duration, e.inputs;
    adu << e.log_amplitude, du;
    return sm.duration_model.LogDensity(du) - cond.duration.MarginalLogDensity(e.inputs) +
           sm.amplitude_model.LogDensity(adu) - cond.amplitude.MarginalLogDensity(du);
  }
};

namespace {

constexpr double kRadToDeg = 57.295779513082320876798154814105;

nlohmann::json Num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json("inf");
}

struct SampleEvents {
  std::vector<ChangeEvent> events;  // clips in order, each in time order
  std::array<double, kNumAngles> pos_lo, pos_hi;
  double seconds = 0;
};

SampleEvents ExtractSample(const TemplateModel& m, const std::vector<TrainingClip>& sample) {
  SampleEvents out;
  out.pos_lo.fill(std::numeric_limits<double>::infinity());
  out.pos_hi.fill(-std::numeric_limits<double>::infinity());
  for (const TrainingClip& clip : sample) {
    const ClipEvents ce =
        ExtractEvents(clip, m.inputs(), m.shape(), m.options().segmentation, m.angle_thresholds());
    out.events.insert(out.events.end(), ce.events.begin(), ce.events.end());
    for (const Vec3& r : CentreMotion(clip.motion).r) {
      for (int a = 0; a < kNumAngles; ++a) {
        out.pos_lo[a] = std::min(out.pos_lo[a], r[a]);
        out.pos_hi[a] = std::max(out.pos_hi[a], r[a]);
      }
    }
    out.seconds += clip.motion.duration_s();
  }
  return out;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The per-(angle, state) record of one adaptation.
struct StateRecord {
  int64_t events = 0;
  double alpha_min = 0, alpha_max = 0;  // over the amplitude mixture's components
  bool covariances = false;
};

// Stage 3 of the header comment with relevance factor r on `events`; `record` optional.
Result<TemplateModel> Apply(const TemplateModel& base, const std::vector<ChangeEvent>& events,
                            const SampleEvents& sample, double r, const AdaptationOptions& o,
                            std::array<std::array<StateRecord, kNumStates>, kNumAngles>* record) {
  TemplateModel m = base;
  auto& angles = ModelEditor::Angles(m);
  const int u_dims = events.empty() ? 0 : static_cast<int>(events.front().inputs.size());
  const bool infinite = std::isinf(r);
  std::array<double, kNumStates> pooled_counts{};
  for (int a = 0; a < kNumAngles; ++a) {
    AngleModel& am = angles[a];
    std::array<double, kNumStates> n_s{};
    TransitionMatrix pairs{};
    std::vector<double> ld, la;
    for (int s = 0; s < kNumStates; ++s) {
      std::vector<const ChangeEvent*> own;
      for (const ChangeEvent& e : events) {
        if (e.angle == a && static_cast<int>(e.state) == s) own.push_back(&e);
      }
      n_s[s] = static_cast<double>(own.size());
      pooled_counts[s] += n_s[s];
      StateModel& sm = am.states[s];
      Eigen::MatrixXd amp(static_cast<int>(own.size()), u_dims + 2);
      for (int i = 0; i < static_cast<int>(own.size()); ++i) {
        amp(i, 0) = own[i]->log_amplitude;
        amp(i, 1) = own[i]->log_duration;
        amp.row(i).tail(u_dims) = own[i]->inputs.transpose();
        ld.push_back(own[i]->log_duration);
        la.push_back(own[i]->log_amplitude);
      }
      gmm::MapAdaptOptions mo;
      mo.relevance_factor = r;
      mo.adapt_covariances = mo.adapt_weights =
          static_cast<int64_t>(own.size()) >= o.min_events_for_covariances;
      mo.covariance_floor_relative = 1e-3;
      gmm::MapAdaptReport rep;
      HW_ASSIGN_OR_RETURN(sm.amplitude_model, gmm::MapAdapt(sm.amplitude_model, amp, mo, &rep));
      HW_ASSIGN_OR_RETURN(sm.duration_model,
                          gmm::MapAdapt(sm.duration_model, amp.rightCols(u_dims + 1), mo));
      HW_ASSIGN_OR_RETURN(sm.input_model, gmm::MapAdapt(sm.input_model, amp.rightCols(u_dims), mo));
      if (!own.empty() && !infinite) {
        sm.min_log_amplitude = std::min(sm.min_log_amplitude, amp.col(0).minCoeff());
        sm.max_log_amplitude = std::max(sm.max_log_amplitude, amp.col(0).maxCoeff());
        sm.min_log_duration = std::min(sm.min_log_duration, amp.col(1).minCoeff());
        sm.max_log_duration = std::max(sm.max_log_duration, amp.col(1).maxCoeff());
      }
      if (record != nullptr) {
        StateRecord& sr = (*record)[a][s];
        sr.events = static_cast<int64_t>(own.size());
        sr.alpha_min = *std::min_element(rep.alpha.begin(), rep.alpha.end());
        sr.alpha_max = *std::max_element(rep.alpha.begin(), rep.alpha.end());
        sr.covariances = mo.adapt_covariances;
      }
    }
    for (const ChangeEvent& e : events) {
      if (e.angle == a && e.prev_state >= 0) pairs[e.prev_state][static_cast<int>(e.state)] += 1;
    }
    if (infinite) continue;
    const double n_a = n_s[0] + n_s[1] + n_s[2];
    for (int s = 0; s < kNumStates; ++s) {
      am.state_prior[s] = (n_s[s] + r * am.state_prior[s]) / (n_a + r);
    }
    for (int p = 0; p < kNumStates; ++p) {
      const double row = pairs[p][0] + pairs[p][1] + pairs[p][2];
      for (int s = 0; s < kNumStates; ++s) {
        am.transition[p][s] = (pairs[p][s] + r * am.transition[p][s]) / (row + r);
      }
    }
    const double alpha = n_a / (n_a + r);
    am.min_position_rad = (1 - alpha) * am.min_position_rad + alpha * sample.pos_lo[a];
    am.max_position_rad = (1 - alpha) * am.max_position_rad + alpha * sample.pos_hi[a];
    if (!ld.empty()) {
      am.typical_log_duration = (1 - alpha) * am.typical_log_duration + alpha * Median(ld);
      am.typical_log_amplitude = (1 - alpha) * am.typical_log_amplitude + alpha * Median(la);
    }
  }
  if (!infinite) {
    const auto p0 = base.PooledStatePrior();
    const double n = pooled_counts[0] + pooled_counts[1] + pooled_counts[2];
    std::array<double, kNumStates> p{};
    for (int s = 0; s < kNumStates; ++s) p[s] = (pooled_counts[s] + r * p0[s]) / (n + r);
    ModelEditor::SetPooledPrior(m, p);
  }
  ModelEditor::Rebuild(m);
  return m;
}

// Mean held-out score of stage 2 for relevance factor r.
Result<double> HeldoutScore(const TemplateModel& base, const SampleEvents& sample, double r,
                            const AdaptationOptions& o) {
  const int64_t n = static_cast<int64_t>(sample.events.size());
  const int blocks = std::max(2, o.heldout_blocks);
  double total = 0;
  for (int b = 0; b < blocks; ++b) {
    const int64_t lo = n * b / blocks, hi = n * (b + 1) / blocks;
    std::vector<ChangeEvent> train;
    for (int64_t i = 0; i < n; ++i) {
      if (i < lo || i >= hi) train.push_back(sample.events[static_cast<size_t>(i)]);
    }
    HW_ASSIGN_OR_RETURN(const TemplateModel m, Apply(base, train, sample, r, o, nullptr));
    for (int64_t i = lo; i < hi; ++i) {
      const ChangeEvent& e = sample.events[static_cast<size_t>(i)];
      const auto p = m.StatePosterior(e.angle, e.prev_state, e.inputs);
      total += std::log(std::max(p[static_cast<int>(e.state)], 1e-300)) +
               ModelEditor::EmissionLogLikelihood(m, e);
    }
  }
  return total / static_cast<double>(n);
}

}  // namespace

Status ValidateRelevanceCandidates(const std::vector<double>& candidates) {
  if (candidates.empty()) return InvalidInput("", "no relevance factor given");
  for (double r : candidates) {
    if (!(r > 0)) {
      return InvalidInput("", "relevance factor " + FormatDouble(r) + " is not > 0",
                          "give positive pseudo-counts (events), e.g. 1,4,16,64; inf keeps the "
                          "model's parameters");
    }
  }
  return Status::Ok();
}

Result<TemplateModel> AdaptTemplateModel(const TemplateModel& model,
                                         const std::vector<TrainingClip>& sample,
                                         const std::vector<SampleItem>& items,
                                         const AdaptationOptions& options) {
  HW_RETURN_IF_ERROR(ValidateRelevanceCandidates(options.relevance_candidates));
  for (const TrainingClip& c : sample) {
    HW_RETURN_IF_ERROR(ValidateCurve(c.motion, c.id));
  }
  const SampleEvents ev = ExtractSample(model, sample);
  if (ev.seconds < options.min_sample_seconds) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "the adaptation sample has %.1f s of motion, fewer than %.0f s",
                  ev.seconds, options.min_sample_seconds);
    return InvalidInput(sample.empty() ? "" : sample.front().id, msg,
                        "give at least 20 s of the speaker's speech and motion");
  }
  std::array<int64_t, kNumAngles> per_angle{};
  for (const ChangeEvent& e : ev.events) ++per_angle[e.angle];
  for (int a = 0; a < kNumAngles; ++a) {
    if (per_angle[a] < 2 * std::max(2, options.heldout_blocks)) {
      return InvalidInput(sample.front().id,
                          "the adaptation sample has only " + std::to_string(per_angle[a]) +
                              " template changes of angle " + std::to_string(a),
                          "give a longer sample with head motion");
    }
  }
  // Stage 2.
  nlohmann::json scores = nlohmann::json::array();
  double best_r = options.relevance_candidates.front();
  double best = -std::numeric_limits<double>::infinity();
  for (double r : options.relevance_candidates) {
    HW_ASSIGN_OR_RETURN(const double score, HeldoutScore(model, ev, r, options));
    scores.push_back({{"relevance_factor", Num(r)}, {"heldout_mean_log_likelihood", score}});
    if (score > best || (score == best && r > best_r)) {
      best = score;
      best_r = r;
    }
  }
  // Stage 3.
  std::array<std::array<StateRecord, kNumStates>, kNumAngles> rec{};
  HW_ASSIGN_OR_RETURN(TemplateModel out, Apply(model, ev.events, ev, best_r, options, &rec));

  nlohmann::json j;
  j["kind"] = "adaptation";
  j["method"] =
      "MAP (relevance factor) on the duration, amplitude and input mixtures; "
      "Dirichlet MAP on state priors and transitions; alpha-blend of the position range";
  nlohmann::json sj = nlohmann::json::array();
  for (const SampleItem& it : items) {
    sj.push_back({{"id", it.id},
                  {"audio", it.audio},
                  {"audio_sha256", it.audio_sha256},
                  {"motion", it.motion},
                  {"motion_sha256", it.motion_sha256},
                  {"start_s", it.start_s},
                  {"end_s", it.end_s}});
  }
  j["sample"] = sj;
  j["sample_seconds"] = ev.seconds;
  j["sample_events"] = ev.events.size();
  j["heldout_blocks"] = options.heldout_blocks;
  j["relevance_candidates"] = scores;
  j["relevance_factor"] = Num(best_r);
  j["min_events_for_covariances"] = options.min_events_for_covariances;
  nlohmann::json per = nlohmann::json::array();
  const char* state_names[] = {"slow", "medium", "fast"};
  for (int a = 0; a < kNumAngles; ++a) {
    const AngleModel& before = model.angle(a);
    const AngleModel& after = out.angle(a);
    nlohmann::json states = nlohmann::json::object();
    for (int s = 0; s < kNumStates; ++s) {
      states[state_names[s]] = {{"events", rec[a][s].events},
                                {"alpha_min", rec[a][s].alpha_min},
                                {"alpha_max", rec[a][s].alpha_max},
                                {"covariances_and_weights", rec[a][s].covariances},
                                {"state_prior_before", before.state_prior[s]},
                                {"state_prior_after", after.state_prior[s]}};
    }
    per.push_back({{"angle", a},
                   {"states", states},
                   {"position_range_deg_before",
                    {before.min_position_rad * kRadToDeg, before.max_position_rad * kRadToDeg}},
                   {"position_range_deg_after",
                    {after.min_position_rad * kRadToDeg, after.max_position_rad * kRadToDeg}}});
  }
  j["angles"] = per;
  const auto pooled = out.PooledStatePrior();
  j["pooled_state_prior_after"] = {pooled[0], pooled[1], pooled[2]};
  j["state_thresholds"] = "kept (they define the states the mixtures are conditioned on)";
  ModelEditor::AddEdit(out, j.dump());
  return out;
}

Result<TemplateModel> ScaleMotionLevel(const TemplateModel& model, double speed_scale,
                                       double amplitude_scale) {
  for (double v : {speed_scale, amplitude_scale}) {
    if (!(v >= kMinMotionScale && v <= kMaxMotionScale)) {
      return InvalidInput("", "motion scales must be within " + FormatDouble(kMinMotionScale) +
                                  " to " + FormatDouble(kMaxMotionScale) + ", got " +
                                  FormatDouble(v));
    }
  }
  if (speed_scale == 1.0 && amplitude_scale == 1.0) return model;
  const double d_shift = -std::log(speed_scale);  // log duration
  const double a_shift = std::log(amplitude_scale);
  // The affine map of u, per entry: u' = scale u + shift.
  std::vector<double> u_scale, u_shift;
  for (const std::string& name : model.inputs()) {
    const int width =
        (name == "other_log_duration" || name == "other_log_amplitude" || name == "other_phase")
            ? kNumAngles - 1
            : 1;
    for (int w = 0; w < width; ++w) {
      double sc = 1, sh = 0;
      if (name == "prev_log_duration" || name == "other_log_duration") sh = d_shift;
      if (name == "prev_log_amplitude" || name == "other_log_amplitude") sh = a_shift;
      if (name == "signed_position") sc = amplitude_scale;
      u_scale.push_back(sc);
      u_shift.push_back(sh);
    }
  }
  const int u_dims = static_cast<int>(u_scale.size());
  auto transform = [&](const gmm::Gmm& g, const std::vector<double>& lead_shift) {
    const int lead = static_cast<int>(lead_shift.size());
    Eigen::VectorXd sc(lead + u_dims), sh(lead + u_dims);
    for (int i = 0; i < lead; ++i) {
      sc[i] = 1;
      sh[i] = lead_shift[static_cast<size_t>(i)];
    }
    for (int i = 0; i < u_dims; ++i) {
      sc[lead + i] = u_scale[static_cast<size_t>(i)];
      sh[lead + i] = u_shift[static_cast<size_t>(i)];
    }
    std::vector<Eigen::VectorXd> mu = g.means();
    std::vector<Eigen::MatrixXd> cov = g.covariances();
    for (size_t k = 0; k < mu.size(); ++k) {
      mu[k] = sc.cwiseProduct(mu[k]) + sh;
      cov[k] = sc.asDiagonal() * cov[k] * sc.asDiagonal();
    }
    return gmm::Gmm::Create(g.weights(), std::move(mu), std::move(cov), "scaled mixture");
  };
  TemplateModel out = model;
  for (AngleModel& am : ModelEditor::Angles(out)) {
    for (StateModel& sm : am.states) {
      HW_ASSIGN_OR_RETURN(sm.duration_model, transform(sm.duration_model, {d_shift}));
      HW_ASSIGN_OR_RETURN(sm.amplitude_model, transform(sm.amplitude_model, {a_shift, d_shift}));
      HW_ASSIGN_OR_RETURN(sm.input_model, transform(sm.input_model, {}));
      sm.min_log_duration += d_shift;
      sm.max_log_duration += d_shift;
      sm.min_log_amplitude += a_shift;
      sm.max_log_amplitude += a_shift;
    }
    am.typical_log_duration += d_shift;
    am.typical_log_amplitude += a_shift;
  }
  for (motion::StateThresholds& t : ModelEditor::Thresholds(out)) {
    t.slow_medium_hz *= speed_scale;
    t.medium_fast_hz *= speed_scale;
  }
  ModelEditor::PooledThresholds(out).slow_medium_hz *= speed_scale;
  ModelEditor::PooledThresholds(out).medium_fast_hz *= speed_scale;
  if (const LogisticRegression* lr = out.logistic_selector(); lr != nullptr) {
    // The regression standardises its features: moving its mean and sd with the inputs keeps
    // every decision the same for the scaled motion.
    Eigen::VectorXd mean = lr->feature_mean(), sd = lr->feature_sd();
    for (int i = 0; i < u_dims; ++i) {
      mean[i] = u_scale[static_cast<size_t>(i)] * mean[i] + u_shift[static_cast<size_t>(i)];
      sd[i] *= u_scale[static_cast<size_t>(i)];
    }
    nlohmann::json params = ModelEditor::Selector(out)->ParametersJson();
    params["feature_mean"] = VecJson(mean);
    params["feature_sd"] = VecJson(sd);
    std::unique_ptr<StateSelector> scaled = MakeLogisticSelector();
    ModelJsonReader reader("scaled logistic selector");
    HW_RETURN_IF_ERROR(scaled->LoadParameters(params, reader, "state_selector.logistic", u_dims));
    ModelEditor::Selector(out) = std::move(scaled);
  }
  ModelEditor::Rebuild(out);
  nlohmann::json j;
  j["kind"] = "motion_scale";
  j["speed_scale"] = speed_scale;
  j["amplitude_scale"] = amplitude_scale;
  j["method"] =
      "template durations / speed_scale and amplitudes x amplitude_scale in the duration and "
      "amplitude mixtures, their bands, the inputs of ended templates, the start values and the "
      "state thresholds; the position range is kept";
  ModelEditor::AddEdit(out, j.dump());
  return out;
}

Status WriteSynthesisRecord(const std::filesystem::path& path, const TemplateModel& model,
                            const std::string& model_file, const std::string& model_sha256,
                            const std::string& audio, const SynthesisOptions& options) {
  nlohmann::json j;
  j["format"] = "headwarp-synthesis-record";
  j["version"] = 1;
  j["software_version"] = std::string(kVersion);
  j["audio"] = audio;
  j["model"] = model_file;
  j["model_sha256"] = model_sha256;
  j["seed"] = options.seed;
  j["start_pose_rad"] = {options.start_pose_rad[0], options.start_pose_rad[1],
                         options.start_pose_rad[2]};
  j["state_selection"] =
      options.state_selection == StateSelection::kMostLikely ? "most_likely" : "sample";
  nlohmann::json edits = nlohmann::json::array();
  for (const std::string& e : model.edits()) edits.push_back(nlohmann::json::parse(e));
  j["model_edits"] = edits;
  return WriteFileAtomic(path, j.dump(1) + "\n");
}

}  // namespace headwarp::model
