// JSON model files for TemplateModel (docs/model.md describes the schema).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "core/file_util.h"
#include "core/version.h"
#include "synth/model/model_json.h"
#include "synth/model/state_selector.h"
#include "synth/model/template_model.h"

namespace headwarp::model {
namespace {

using nlohmann::json;

constexpr const char* kFormatName = "headwarp-template-model";
const char* const kAngleNames[kNumAngles] = {"pitch", "yaw", "roll"};

// "0", "0.5", "1", "2": the keys of transition_selection.heldout_balanced_accuracy.
std::string FormatTransitionWeight(double w) {
  std::string t = std::to_string(w);
  t.erase(t.find_last_not_of('0') + 1);
  if (!t.empty() && t.back() == '.') t.pop_back();
  return t;
}

// An enum field by name; the error names the field and the allowed names.
template <typename E>
Result<E> ReadEnum(ModelJsonReader& r, const json& obj, const std::string& key,
                   const std::string& path) {
  HW_ASSIGN_OR_RETURN(const std::string text, r.String(obj, key, path));
  auto value = ParseEnum<E>(text);
  if (!value.ok()) {
    return r.Bad(path + "." + key, "is '" + text + "', not a known " +
                                       std::string(NamesOf(E{}).what) + " (" + UseOneOf<E>() + ")");
  }
  return *value;
}

template <typename E>
Result<Choice<E>> ReadChoice(ModelJsonReader& r, const json& obj, const std::string& key,
                             const std::string& path) {
  HW_ASSIGN_OR_RETURN(const std::string text, r.String(obj, key, path));
  auto value = ParseChoice<E>(text);
  if (!value.ok()) {
    return r.Bad(path + "." + key, "is '" + text + "', not a known " +
                                       std::string(NamesOf(E{}).what) + " (" +
                                       UseOneOf<E>(kSelectName) + ")");
  }
  return *value;
}

}  // namespace

std::string TemplateModel::ToJson() const {
  json j;
  j["format"] = kFormatName;
  j["version"] = kModelFormatVersion;
  j["template_shape"] = std::string(motion::TemplateShapeName(shape_));
  j["template_frequency"] = shape_ == motion::TemplateShape::kQuarterCosine ? "1/(4d)" : "1/(2d)";
  j["thresholds"] = {{"method", std::string(Name(options_.thresholds))},
                     {"scope", std::string(ChoiceName(options_.threshold_scope))},
                     {"selected_scope", std::string(Name(selected_threshold_scope_))},
                     {"scope_heldout_balanced_accuracy",
                      [&] {
                        json o = json::object();
                        for (const auto& [scope, ba] : threshold_scope_scores_) {
                          o[std::string(Name(scope))] = ba;
                        }
                        return o;
                      }()},
                     {"slow_medium_hz", thresholds_.slow_medium_hz},
                     {"medium_fast_hz", thresholds_.medium_fast_hz}};
  j["inputs"] = options_.inputs;
  j["feature_normalisation"] =
      "per-utterance z-score of the 13-frame smoothed channels; log F0 over voiced frames";
  j["motion_normalisation"] = "per-clip mean pose removed (component-wise)";
  j["options"] = {{"duration_components", options_.duration_components},
                  {"amplitude_components", options_.amplitude_components},
                  {"input_model", std::string(ChoiceName(options_.input_model))},
                  {"input_components", options_.input_components},
                  {"transition", std::string(ChoiceName(options_.transition))},
                  {"state_selector", std::string(ChoiceName(options_.state_selector))},
                  {"logistic_l2", options_.logistic_l2},
                  {"shrinkage_samples", options_.shrinkage_samples},
                  {"min_samples_per_component", options_.min_samples_per_component},
                  {"covariance_floor_relative", options_.covariance_floor_relative},
                  {"seed", options_.seed},
                  {"feature_tracker", options_.feature_tracker},
                  {"min_excursion_rad", options_.segmentation.min_excursion_rad},
                  {"min_duration_s", options_.segmentation.min_duration_s}};
  json prov;
  prov["corpus"] = provenance_.corpus;
  prov["software_version"] =
      provenance_.software_version.empty() ? std::string(kVersion) : provenance_.software_version;
  prov["git_revision"] =
      provenance_.git_revision.empty() ? std::string(kGitRevision) : provenance_.git_revision;
  prov["created_by"] = provenance_.created_by;
  json items = json::array();
  for (const ProvenanceItem& it : provenance_.items) {
    items.push_back({{"id", it.id},
                     {"audio", it.audio},
                     {"audio_sha256", it.audio_sha256},
                     {"motion", it.motion},
                     {"motion_sha256", it.motion_sha256}});
  }
  prov["items"] = items;
  j["provenance"] = prov;
  j["state_counts"] = {{"slow", training_state_counts_[0]},
                       {"medium", training_state_counts_[1]},
                       {"fast", training_state_counts_[2]}};
  json selection = json::array();
  for (int s = 0; s < kNumStates; ++s) {
    const InputModelSelection& sel = input_selection_[s];
    json scores = json::object();
    for (const auto& [candidate, score] : sel.heldout_log_likelihood) {
      scores[candidate] = std::isfinite(score) ? json(score) : json(nullptr);
    }
    selection.push_back(
        {{"state", std::string(motion::MotionStateName(static_cast<motion::MotionState>(s)))},
         {"pooling", std::string(Name(sel.pooling))},
         {"components", sel.components},
         {"heldout_mean_log_likelihood", scores}});
  }
  j["input_selection"] = selection;
  if (pooled_prior_.has_value()) j["pooled_state_prior"] = *pooled_prior_;
  if (!edits_json_.empty()) {
    json edits = json::array();
    for (const std::string& e : edits_json_) edits.push_back(json::parse(e));
    j["edits"] = edits;
  }
  {
    json scores = json::object();
    for (const auto& [w, score] : transition_selection_.heldout_balanced_accuracy) {
      scores[FormatTransitionWeight(w)] = score;
    }
    j["transition_selection"] = {{"weight", transition_selection_.weight},
                                 {"heldout_balanced_accuracy", scores}};
  }
  {
    json scores = json::object();
    for (const auto& [candidate, score] : selector_selection_.heldout_balanced_accuracy) {
      scores[std::string(Name(candidate))] = score;
    }
    json sj = {{"selected", std::string(Name(selector_selection_.selected))},
               {"heldout_balanced_accuracy", scores}};
    // Each selector with parameters of its own has its key: the parameters for the selector
    // in use, null for the others.
    for (StateSelectorKind kind : AllValues<StateSelectorKind>()) {
      if (!MakeStateSelector(kind)->has_own_parameters()) continue;
      sj[std::string(Name(kind))] =
          kind == selector_selection_.selected ? selector_->ParametersJson() : json(nullptr);
    }
    j["state_selector"] = sj;
  }
  json angles = json::array();
  for (int a = 0; a < kNumAngles; ++a) {
    const AngleModel& am = angles_[a];
    json aj;
    aj["name"] = kAngleNames[a];
    aj["state_prior"] = am.state_prior;
    aj["transition"] = am.transition;  // [s_prev][s_new]
    aj["thresholds"] = {{"slow_medium_hz", angle_thresholds_[a].slow_medium_hz},
                        {"medium_fast_hz", angle_thresholds_[a].medium_fast_hz}};
    aj["min_position_rad"] = am.min_position_rad;
    aj["max_position_rad"] = am.max_position_rad;
    aj["typical_log_duration"] = am.typical_log_duration;
    aj["typical_log_amplitude"] = am.typical_log_amplitude;
    json states = json::array();
    for (int s = 0; s < kNumStates; ++s) {
      const StateModel& sm = am.states[s];
      json sj;
      sj["state"] = std::string(motion::MotionStateName(static_cast<motion::MotionState>(s)));
      sj["samples"] = sm.samples;
      sj["shrinkage_weight"] = sm.shrinkage_weight;
      sj["min_log_duration"] = sm.min_log_duration;
      sj["max_log_duration"] = sm.max_log_duration;
      sj["min_log_amplitude"] = sm.min_log_amplitude;
      sj["max_log_amplitude"] = sm.max_log_amplitude;
      sj["input_model"] = gmm::GmmToJson(sm.input_model);
      sj["duration_model"] = gmm::GmmToJson(sm.duration_model);
      sj["amplitude_model"] = gmm::GmmToJson(sm.amplitude_model);
      states.push_back(sj);
    }
    aj["states"] = states;
    angles.push_back(aj);
  }
  j["angles"] = angles;
  return j.dump(1) + "\n";
}

Status TemplateModel::Save(const std::filesystem::path& path) const {
  return WriteFileAtomic(path, ToJson());
}

Result<TemplateModel> TemplateModel::Load(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return FromJson(text, path.string());
}

Result<TemplateModel> TemplateModel::FromJson(std::string_view text, const std::string& what) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return InvalidInput(what, "is not valid JSON", "give a model file written by headwarp train");
  }
  ModelJsonReader r(what);
  HW_ASSIGN_OR_RETURN(std::string format, r.String(j, "format", "model"));
  if (format != kFormatName) {
    return InvalidInput(what, "format is '" + format + "', not '" + kFormatName + "'");
  }
  HW_ASSIGN_OR_RETURN(double version, r.Number(j, "version", "model"));
  // Version 2 has no transition term: it loads as transition "none" (weight 0), which is
  // exactly the model it was. Versions 2 and 3 have no state selector option: they load as
  // the "gmm" selector, the only one they had.
  if (version != kModelFormatVersion && version != 2 && version != 3) {
    return Unsupported(what,
                       "model format version " + std::to_string(static_cast<int>(version)) +
                           " is not supported (this headwarp reads versions 2 to " +
                           std::to_string(kModelFormatVersion) + ")",
                       "retrain the model with this headwarp version");
  }
  const bool has_transitions = version >= 3;
  const bool has_selector = version >= 4;
  // Every object is checked for unknown keys (the fields of all versions are known).
  HW_RETURN_IF_ERROR(
      r.Keys(j, "model",
             {"format", "version", "template_shape", "template_frequency", "thresholds", "inputs",
              "feature_normalisation", "motion_normalisation", "options", "provenance",
              "state_counts", "input_selection", "pooled_state_prior", "edits",
              "transition_selection", "state_selector", "angles"}));
  TemplateModel m;
  HW_ASSIGN_OR_RETURN(std::string shape_name, r.String(j, "template_shape", "model"));
  auto shape = motion::ParseTemplateShape(shape_name);
  if (!shape.ok()) return InvalidInput(what, "unknown template_shape '" + shape_name + "'");
  m.shape_ = *shape;
  m.options_.shape = m.shape_;
  HW_ASSIGN_OR_RETURN(const json* th, r.Field(j, "thresholds", "model"));
  HW_RETURN_IF_ERROR(r.Keys(*th, "model.thresholds",
                            {"method", "scope", "selected_scope", "scope_heldout_balanced_accuracy",
                             "slow_medium_hz", "medium_fast_hz"}));
  HW_ASSIGN_OR_RETURN(m.options_.thresholds,
                      ReadEnum<ThresholdMethod>(r, *th, "method", "model.thresholds"));
  HW_ASSIGN_OR_RETURN(m.thresholds_.slow_medium_hz,
                      r.Number(*th, "slow_medium_hz", "model.thresholds"));
  HW_ASSIGN_OR_RETURN(m.thresholds_.medium_fast_hz,
                      r.Number(*th, "medium_fast_hz", "model.thresholds"));
  if (!(m.thresholds_.slow_medium_hz > 0 &&
        m.thresholds_.medium_fast_hz > m.thresholds_.slow_medium_hz)) {
    return r.Bad("model.thresholds", "are not 0 < slow_medium_hz < medium_fast_hz");
  }
  m.options_.threshold_scope = ThresholdScope::kPooled;
  if (has_transitions) {
    HW_ASSIGN_OR_RETURN(m.options_.threshold_scope,
                        ReadChoice<ThresholdScope>(r, *th, "scope", "model.thresholds"));
    HW_ASSIGN_OR_RETURN(m.selected_threshold_scope_,
                        ReadEnum<ThresholdScope>(r, *th, "selected_scope", "model.thresholds"));
    HW_ASSIGN_OR_RETURN(const json* ss,
                        r.Field(*th, "scope_heldout_balanced_accuracy", "model.thresholds"));
    if (!ss->is_object())
      return r.Bad("model.thresholds.scope_heldout_balanced_accuracy", "is not an object");
    for (const auto& [scope, ba] : ss->items()) {
      if (!ba.is_number()) return r.Bad("model.thresholds." + scope, "is not a number");
      const auto sc = ParseEnum<ThresholdScope>(scope);
      if (!sc.ok()) return r.Bad("model.thresholds." + scope, "is not a threshold scope");
      m.threshold_scope_scores_.emplace_back(*sc, ba.get<double>());
    }
  }
  m.angle_thresholds_.fill(m.thresholds_);
  HW_ASSIGN_OR_RETURN(const json* inputs, r.Field(j, "inputs", "model"));
  if (!inputs->is_array()) return r.Bad("model.inputs", "is not an array");
  m.options_.inputs.clear();
  for (const json& in : *inputs) {
    if (!in.is_string()) return r.Bad("model.inputs", "has a non-string entry");
    m.options_.inputs.push_back(in.get<std::string>());
  }
  HW_ASSIGN_OR_RETURN(const json* opt, r.Field(j, "options", "model"));
  const std::string op = "model.options";
  HW_RETURN_IF_ERROR(
      r.Keys(*opt, op,
             {"duration_components", "amplitude_components", "input_model", "input_components",
              "transition", "state_selector", "logistic_l2", "shrinkage_samples",
              "min_samples_per_component", "covariance_floor_relative", "seed", "feature_tracker",
              "min_excursion_rad", "min_duration_s"}));
  HW_ASSIGN_OR_RETURN(double dc, r.Number(*opt, "duration_components", op));
  HW_ASSIGN_OR_RETURN(double ac, r.Number(*opt, "amplitude_components", op));
  HW_ASSIGN_OR_RETURN(m.options_.input_model, ReadChoice<InputPooling>(r, *opt, "input_model", op));
  HW_ASSIGN_OR_RETURN(double ic, r.Number(*opt, "input_components", op));
  if (has_transitions) {
    HW_ASSIGN_OR_RETURN(m.options_.transition, ReadChoice<Transition>(r, *opt, "transition", op));
  } else {
    m.options_.transition = Transition::kNone;
  }
  m.options_.state_selector = StateSelectorKind::kGmm;
  if (has_selector) {
    HW_ASSIGN_OR_RETURN(m.options_.state_selector,
                        ReadChoice<StateSelectorKind>(r, *opt, "state_selector", op));
    HW_ASSIGN_OR_RETURN(m.options_.logistic_l2, r.Number(*opt, "logistic_l2", op));
  }
  HW_ASSIGN_OR_RETURN(m.options_.shrinkage_samples, r.Number(*opt, "shrinkage_samples", op));
  HW_ASSIGN_OR_RETURN(double mspc, r.Number(*opt, "min_samples_per_component", op));
  HW_ASSIGN_OR_RETURN(m.options_.covariance_floor_relative,
                      r.Number(*opt, "covariance_floor_relative", op));
  HW_ASSIGN_OR_RETURN(const json* seed_json, r.Field(*opt, "seed", op));
  if (!seed_json->is_number_unsigned()) return r.Bad(op + ".seed", "is not an unsigned integer");
  const uint64_t seed = seed_json->get<uint64_t>();
  HW_ASSIGN_OR_RETURN(m.options_.feature_tracker, r.String(*opt, "feature_tracker", op));
  HW_ASSIGN_OR_RETURN(m.options_.segmentation.min_excursion_rad,
                      r.Number(*opt, "min_excursion_rad", op));
  HW_ASSIGN_OR_RETURN(m.options_.segmentation.min_duration_s, r.Number(*opt, "min_duration_s", op));
  m.options_.duration_components = static_cast<int>(dc);
  m.options_.amplitude_components = static_cast<int>(ac);
  m.options_.input_components = static_cast<int>(ic);
  m.options_.min_samples_per_component = static_cast<int>(mspc);
  m.options_.seed = seed;
  {
    Status s = ValidateTrainingOptions(m.options_);
    if (!s.ok()) return InvalidInput(what, s.message());
  }
  const int u_dims = InputDims(m.options_.inputs);
  HW_ASSIGN_OR_RETURN(const json* prov, r.Field(j, "provenance", "model"));
  HW_RETURN_IF_ERROR(r.Keys(*prov, "model.provenance",
                            {"corpus", "software_version", "git_revision", "created_by", "items"}));
  HW_ASSIGN_OR_RETURN(m.provenance_.corpus, r.String(*prov, "corpus", "model.provenance"));
  HW_ASSIGN_OR_RETURN(m.provenance_.software_version,
                      r.String(*prov, "software_version", "model.provenance"));
  HW_ASSIGN_OR_RETURN(m.provenance_.git_revision,
                      r.String(*prov, "git_revision", "model.provenance"));
  HW_ASSIGN_OR_RETURN(m.provenance_.created_by, r.String(*prov, "created_by", "model.provenance"));
  HW_ASSIGN_OR_RETURN(const json* items, r.Field(*prov, "items", "model.provenance"));
  if (!items->is_array()) return r.Bad("model.provenance.items", "is not an array");
  for (size_t i = 0; i < items->size(); ++i) {
    const std::string ip = "model.provenance.items[" + std::to_string(i) + "]";
    ProvenanceItem it;
    HW_RETURN_IF_ERROR(
        r.Keys((*items)[i], ip, {"id", "audio", "audio_sha256", "motion", "motion_sha256"}));
    HW_ASSIGN_OR_RETURN(it.id, r.String((*items)[i], "id", ip));
    HW_ASSIGN_OR_RETURN(it.audio, r.String((*items)[i], "audio", ip));
    HW_ASSIGN_OR_RETURN(it.audio_sha256, r.String((*items)[i], "audio_sha256", ip));
    HW_ASSIGN_OR_RETURN(it.motion, r.String((*items)[i], "motion", ip));
    HW_ASSIGN_OR_RETURN(it.motion_sha256, r.String((*items)[i], "motion_sha256", ip));
    m.provenance_.items.push_back(std::move(it));
  }
  HW_ASSIGN_OR_RETURN(const json* counts, r.Field(j, "state_counts", "model"));
  HW_RETURN_IF_ERROR(r.Keys(*counts, "model.state_counts", {"slow", "medium", "fast"}));
  for (int s = 0; s < kNumStates; ++s) {
    HW_ASSIGN_OR_RETURN(
        double c,
        r.Number(*counts, std::string(motion::MotionStateName(static_cast<motion::MotionState>(s))),
                 "model.state_counts"));
    m.training_state_counts_[s] = static_cast<int64_t>(c);
  }
  if (j.contains("pooled_state_prior")) {
    const json& p = j["pooled_state_prior"];
    if (!p.is_array() || p.size() != kNumStates) {
      return r.Bad("model.pooled_state_prior", "must list 3 probabilities");
    }
    std::array<double, kNumStates> prior{};
    double sum = 0;
    for (int s = 0; s < kNumStates; ++s) {
      if (!p[s].is_number() || !(p[s].get<double>() > 0)) {
        return r.Bad("model.pooled_state_prior", "entries must be numbers > 0");
      }
      prior[s] = p[s].get<double>();
      sum += prior[s];
    }
    if (std::abs(sum - 1.0) > 1e-9) return r.Bad("model.pooled_state_prior", "does not sum to 1");
    m.pooled_prior_ = prior;
  }
  if (j.contains("edits")) {
    if (!j["edits"].is_array()) return r.Bad("model.edits", "is not an array");
    for (const json& e : j["edits"]) {
      if (!e.is_object() || !e.contains("kind")) {
        return r.Bad("model.edits", "entries must be objects with a \"kind\"");
      }
      m.edits_json_.push_back(e.dump());
    }
  }
  HW_ASSIGN_OR_RETURN(const json* selection, r.Field(j, "input_selection", "model"));
  if (!selection->is_array() || selection->size() != kNumStates) {
    return r.Bad("model.input_selection", "must list exactly 3 states (slow, medium, fast)");
  }
  for (int s = 0; s < kNumStates; ++s) {
    const std::string sp = "model.input_selection[" + std::to_string(s) + "]";
    InputModelSelection& sel = m.input_selection_[s];
    HW_RETURN_IF_ERROR(r.Keys((*selection)[s], sp,
                              {"state", "pooling", "components", "heldout_mean_log_likelihood"}));
    HW_ASSIGN_OR_RETURN(sel.pooling, ReadEnum<InputPooling>(r, (*selection)[s], "pooling", sp));
    HW_ASSIGN_OR_RETURN(double comps, r.Number((*selection)[s], "components", sp));
    sel.components = static_cast<int>(comps);
    HW_ASSIGN_OR_RETURN(const json* scores,
                        r.Field((*selection)[s], "heldout_mean_log_likelihood", sp));
    if (!scores->is_object()) return r.Bad(sp + ".heldout_mean_log_likelihood", "is not an object");
    for (const auto& [candidate, score] : scores->items()) {
      // A candidate without held-out events has no score (null).
      sel.heldout_log_likelihood.emplace_back(
          candidate,
          score.is_number() ? score.get<double>() : -std::numeric_limits<double>::infinity());
    }
  }
  m.transition_selection_ = TransitionSelection{};
  m.transition_selection_.weight = 0.0;
  if (has_transitions) {
    const std::string tp = "model.transition_selection";
    HW_ASSIGN_OR_RETURN(const json* ts, r.Field(j, "transition_selection", "model"));
    HW_RETURN_IF_ERROR(r.Keys(*ts, tp, {"weight", "heldout_balanced_accuracy"}));
    HW_ASSIGN_OR_RETURN(m.transition_selection_.weight, r.Number(*ts, "weight", tp));
    if (!(m.transition_selection_.weight >= 0)) return r.Bad(tp + ".weight", "is negative");
    HW_ASSIGN_OR_RETURN(const json* scores, r.Field(*ts, "heldout_balanced_accuracy", tp));
    if (!scores->is_object()) return r.Bad(tp + ".heldout_balanced_accuracy", "is not an object");
    for (const auto& [candidate, score] : scores->items()) {
      char* end = nullptr;
      const double w = std::strtod(candidate.c_str(), &end);
      if (end == candidate.c_str() || *end != '\0' || !score.is_number()) {
        return r.Bad(tp + ".heldout_balanced_accuracy." + candidate, "is not weight: number");
      }
      m.transition_selection_.heldout_balanced_accuracy.emplace_back(w, score.get<double>());
    }
  }
  m.selector_selection_ = StateSelectorSelection{};
  const json* ss = nullptr;
  if (has_selector) {
    const std::string sp = "model.state_selector";
    HW_ASSIGN_OR_RETURN(ss, r.Field(j, "state_selector", "model"));
    std::vector<std::string> keys = {"selected", "heldout_balanced_accuracy"};
    for (StateSelectorKind kind : AllValues<StateSelectorKind>()) {
      if (MakeStateSelector(kind)->has_own_parameters()) keys.emplace_back(Name(kind));
    }
    for (const auto& [key, value] : ss->items()) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        return r.Bad(sp + "." + key, "is not a known field (misspelt?)");
      }
    }
    HW_ASSIGN_OR_RETURN(m.selector_selection_.selected,
                        ReadEnum<StateSelectorKind>(r, *ss, "selected", sp));
    HW_ASSIGN_OR_RETURN(const json* scores, r.Field(*ss, "heldout_balanced_accuracy", sp));
    if (!scores->is_object()) return r.Bad(sp + ".heldout_balanced_accuracy", "is not an object");
    for (const auto& [candidate, score] : scores->items()) {
      const std::string cp = sp + ".heldout_balanced_accuracy." + candidate;
      auto kind = ParseEnum<StateSelectorKind>(candidate);
      if (!kind.ok()) return r.Bad(cp, "is not a state selector");
      HW_ASSIGN_OR_RETURN(double v, r.ToNumber(score, cp));
      m.selector_selection_.heldout_balanced_accuracy.emplace_back(*kind, v);
    }
  }
  {
    const StateSelectorKind selected = m.selector_selection_.selected;
    std::unique_ptr<StateSelector> selector = MakeStateSelector(selected);
    for (StateSelectorKind kind : AllValues<StateSelectorKind>()) {
      if (!has_selector || !MakeStateSelector(kind)->has_own_parameters()) continue;
      const std::string name(Name(kind));
      const std::string kp = "model.state_selector." + name;
      HW_ASSIGN_OR_RETURN(const json* pj, r.Field(*ss, name, "model.state_selector"));
      const bool want = kind == selected;
      if (want == pj->is_null()) {
        return r.Bad(
            kp, want ? "is missing for the selected " + name + " selector"
                     : "is given although the selector is '" + std::string(Name(selected)) + "'");
      }
      if (want) HW_RETURN_IF_ERROR(selector->LoadParameters(*pj, r, kp, u_dims));
    }
    m.selector_ = std::move(selector);
  }
  HW_ASSIGN_OR_RETURN(const json* angles, r.Field(j, "angles", "model"));
  if (!angles->is_array() || angles->size() != kNumAngles) {
    return r.Bad("model.angles", "must list exactly 3 angles (pitch, yaw, roll)");
  }
  for (int a = 0; a < kNumAngles; ++a) {
    const json& aj = (*angles)[a];
    const std::string ap = std::string("model.angles[") + kAngleNames[a] + "]";
    AngleModel& am = m.angles_[a];
    HW_RETURN_IF_ERROR(
        r.Keys(aj, ap,
               {"name", "state_prior", "transition", "thresholds", "min_position_rad",
                "max_position_rad", "typical_log_duration", "typical_log_amplitude", "states"}));
    HW_ASSIGN_OR_RETURN(const json* prior, r.Field(aj, "state_prior", ap));
    HW_ASSIGN_OR_RETURN(Eigen::VectorXd pv, r.Vector(*prior, ap + ".state_prior", kNumStates));
    for (int s = 0; s < kNumStates; ++s) {
      if (!(pv[s] > 0)) return r.Bad(ap + ".state_prior", "has a non-positive entry");
      am.state_prior[s] = pv[s];
    }
    if (has_transitions) {
      HW_ASSIGN_OR_RETURN(const json* atj, r.Field(aj, "thresholds", ap));
      HW_RETURN_IF_ERROR(r.Keys(*atj, ap + ".thresholds", {"slow_medium_hz", "medium_fast_hz"}));
      motion::StateThresholds& at = m.angle_thresholds_[a];
      HW_ASSIGN_OR_RETURN(at.slow_medium_hz, r.Number(*atj, "slow_medium_hz", ap + ".thresholds"));
      HW_ASSIGN_OR_RETURN(at.medium_fast_hz, r.Number(*atj, "medium_fast_hz", ap + ".thresholds"));
      if (!(at.slow_medium_hz > 0 && at.medium_fast_hz > at.slow_medium_hz)) {
        return r.Bad(ap + ".thresholds", "are not 0 < slow_medium_hz < medium_fast_hz");
      }
      HW_ASSIGN_OR_RETURN(const json* tj, r.Field(aj, "transition", ap));
      if (!tj->is_array() || tj->size() != kNumStates) {
        return r.Bad(ap + ".transition", "is not a 3x3 matrix");
      }
      for (int p = 0; p < kNumStates; ++p) {
        const std::string rp = ap + ".transition[" + std::to_string(p) + "]";
        HW_ASSIGN_OR_RETURN(Eigen::VectorXd row, r.Vector((*tj)[p], rp, kNumStates));
        if (!(row.minCoeff() > 0) || std::abs(row.sum() - 1.0) > 1e-9) {
          return r.Bad(rp, "is not a probability row (positive entries summing to 1)");
        }
        for (int s = 0; s < kNumStates; ++s) am.transition[p][s] = row[s];
      }
    } else {
      for (auto& row : am.transition) row = am.state_prior;  // no transition information
    }
    HW_ASSIGN_OR_RETURN(am.min_position_rad, r.Number(aj, "min_position_rad", ap));
    HW_ASSIGN_OR_RETURN(am.max_position_rad, r.Number(aj, "max_position_rad", ap));
    HW_ASSIGN_OR_RETURN(am.typical_log_duration, r.Number(aj, "typical_log_duration", ap));
    HW_ASSIGN_OR_RETURN(am.typical_log_amplitude, r.Number(aj, "typical_log_amplitude", ap));
    if (!(am.min_position_rad <= am.max_position_rad)) {
      return r.Bad(ap, "has min_position_rad > max_position_rad");
    }
    HW_ASSIGN_OR_RETURN(const json* states, r.Field(aj, "states", ap));
    if (!states->is_array() || states->size() != kNumStates) {
      return r.Bad(ap + ".states", "must list exactly 3 states (slow, medium, fast)");
    }
    for (int s = 0; s < kNumStates; ++s) {
      const json& sj = (*states)[s];
      const std::string sp = ap + ".states[" + std::to_string(s) + "]";
      StateModel& sm = am.states[s];
      HW_RETURN_IF_ERROR(r.Keys(sj, sp,
                                {"state", "samples", "shrinkage_weight", "min_log_duration",
                                 "max_log_duration", "min_log_amplitude", "max_log_amplitude",
                                 "input_model", "duration_model", "amplitude_model"}));
      HW_ASSIGN_OR_RETURN(double samples, r.Number(sj, "samples", sp));
      sm.samples = static_cast<int64_t>(samples);
      HW_ASSIGN_OR_RETURN(sm.shrinkage_weight, r.Number(sj, "shrinkage_weight", sp));
      HW_ASSIGN_OR_RETURN(sm.min_log_duration, r.Number(sj, "min_log_duration", sp));
      HW_ASSIGN_OR_RETURN(sm.max_log_duration, r.Number(sj, "max_log_duration", sp));
      HW_ASSIGN_OR_RETURN(sm.min_log_amplitude, r.Number(sj, "min_log_amplitude", sp));
      HW_ASSIGN_OR_RETURN(sm.max_log_amplitude, r.Number(sj, "max_log_amplitude", sp));
      if (!(sm.min_log_duration <= sm.max_log_duration) ||
          !(sm.min_log_amplitude <= sm.max_log_amplitude)) {
        return r.Bad(sp, "has a minimum above its maximum");
      }
      HW_ASSIGN_OR_RETURN(sm.input_model, gmm::GmmFromJson(r, sj, "input_model", sp, u_dims));
      HW_ASSIGN_OR_RETURN(sm.duration_model,
                          gmm::GmmFromJson(r, sj, "duration_model", sp, u_dims + 1));
      HW_ASSIGN_OR_RETURN(sm.amplitude_model,
                          gmm::GmmFromJson(r, sj, "amplitude_model", sp, u_dims + 2));
    }
  }
  m.BuildConditioners();
  return m;
}

}  // namespace headwarp::model
