// JSON model files for TemplateModel (docs/model.md describes the schema).
#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "core/file_util.h"
#include "core/version.h"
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

json VecJson(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

json GmmJson(const gmm::Gmm& g) {
  json j;
  j["dims"] = g.dims();
  json comps = json::array();
  for (int k = 0; k < g.num_components(); ++k) {
    json c;
    c["weight"] = g.weights()[k];
    c["mean"] = VecJson(g.means()[k]);
    json cov = json::array();
    for (int r = 0; r < g.dims(); ++r) cov.push_back(VecJson(g.covariances()[k].row(r)));
    c["covariance"] = cov;
    comps.push_back(c);
  }
  j["components"] = comps;
  return j;
}

// A reader that names the path of every missing or malformed field.
class Reader {
 public:
  explicit Reader(std::string what) : what_(std::move(what)) {}

  Result<const json*> Field(const json& obj, const std::string& key, const std::string& path) {
    if (!obj.is_object()) return Bad(path, "is not an object");
    auto it = obj.find(key);
    if (it == obj.end()) return Bad(path + "." + key, "is missing");
    return &*it;
  }
  Result<double> Number(const json& obj, const std::string& key, const std::string& path) {
    HW_ASSIGN_OR_RETURN(const json* v, Field(obj, key, path));
    return ToNumber(*v, path + "." + key);
  }
  Result<double> ToNumber(const json& v, const std::string& path) {
    if (!v.is_number()) return Bad(path, "is not a number (non-finite numbers are invalid)");
    const double d = v.get<double>();
    if (!std::isfinite(d)) return Bad(path, "is not finite");
    return d;
  }
  Result<std::string> String(const json& obj, const std::string& key, const std::string& path) {
    HW_ASSIGN_OR_RETURN(const json* v, Field(obj, key, path));
    if (!v->is_string()) return Bad(path + "." + key, "is not a string");
    return v->get<std::string>();
  }
  Result<Eigen::VectorXd> Vector(const json& v, const std::string& path, int size) {
    if (!v.is_array()) return Bad(path, "is not an array");
    if (size >= 0 && static_cast<int>(v.size()) != size) {
      return Bad(path,
                 "has " + std::to_string(v.size()) + " values, expected " + std::to_string(size));
    }
    Eigen::VectorXd out(static_cast<int>(v.size()));
    for (size_t i = 0; i < v.size(); ++i) {
      HW_ASSIGN_OR_RETURN(out[static_cast<int>(i)],
                          ToNumber(v[i], path + "[" + std::to_string(i) + "]"));
    }
    return out;
  }
  Result<gmm::Gmm> Gmm(const json& obj, const std::string& key, const std::string& path,
                       int expected_dims) {
    HW_ASSIGN_OR_RETURN(const json* g, Field(obj, key, path));
    const std::string p = path + "." + key;
    HW_ASSIGN_OR_RETURN(double dims_d, Number(*g, "dims", p));
    const int dims = static_cast<int>(dims_d);
    if (dims != expected_dims) {
      return Bad(p + ".dims",
                 "is " + std::to_string(dims) + ", expected " + std::to_string(expected_dims));
    }
    HW_ASSIGN_OR_RETURN(const json* comps, Field(*g, "components", p));
    if (!comps->is_array() || comps->empty()) return Bad(p + ".components", "is empty");
    std::vector<double> w;
    std::vector<Eigen::VectorXd> mu;
    std::vector<Eigen::MatrixXd> cov;
    for (size_t k = 0; k < comps->size(); ++k) {
      const std::string cp = p + ".components[" + std::to_string(k) + "]";
      const json& c = (*comps)[k];
      HW_ASSIGN_OR_RETURN(double wk, Number(c, "weight", cp));
      HW_ASSIGN_OR_RETURN(const json* m, Field(c, "mean", cp));
      HW_ASSIGN_OR_RETURN(Eigen::VectorXd mk, Vector(*m, cp + ".mean", dims));
      HW_ASSIGN_OR_RETURN(const json* s, Field(c, "covariance", cp));
      if (!s->is_array() || static_cast<int>(s->size()) != dims) {
        return Bad(cp + ".covariance",
                   "is not a " + std::to_string(dims) + "x" + std::to_string(dims) + " matrix");
      }
      Eigen::MatrixXd sk(dims, dims);
      for (int r = 0; r < dims; ++r) {
        HW_ASSIGN_OR_RETURN(Eigen::VectorXd row,
                            Vector((*s)[r], cp + ".covariance[" + std::to_string(r) + "]", dims));
        sk.row(r) = row.transpose();
      }
      w.push_back(wk);
      mu.push_back(mk);
      cov.push_back(sk);
    }
    auto gm = gmm::Gmm::Create(std::move(w), std::move(mu), std::move(cov), what_ + ": " + p);
    if (!gm.ok()) {
      return InvalidInput(what_, gm.status().message(), "retrain the model (headwarp train)");
    }
    return gm;
  }
  Status Bad(const std::string& path, const std::string& problem) {
    return InvalidInput(what_, path + " " + problem,
                        "the model file is damaged or not a headwarp model; retrain it");
  }

 private:
  std::string what_;
};

}  // namespace

std::string TemplateModel::ToJson() const {
  json j;
  j["format"] = kFormatName;
  j["version"] = kModelFormatVersion;
  j["template_shape"] = std::string(motion::TemplateShapeName(shape_));
  j["template_frequency"] = shape_ == motion::TemplateShape::kQuarterCosine ? "1/(4d)" : "1/(2d)";
  j["thresholds"] = {{"method", options_.thresholds},
                     {"scope", options_.threshold_scope},
                     {"selected_scope", selected_threshold_scope_},
                     {"scope_heldout_balanced_accuracy",
                      [&] {
                        json o = json::object();
                        for (const auto& [scope, ba] : threshold_scope_scores_) o[scope] = ba;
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
                  {"input_model", options_.input_model},
                  {"input_components", options_.input_components},
                  {"transition", options_.transition},
                  {"state_selector", options_.state_selector},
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
         {"pooling", sel.pooling},
         {"components", sel.components},
         {"heldout_mean_log_likelihood", scores}});
  }
  j["input_selection"] = selection;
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
      scores[candidate] = score;
    }
    json logistic = nullptr;
    if (logistic_.has_value()) {
      json coefficients = json::array();
      for (int k = 0; k < logistic_->num_classes(); ++k) {
        coefficients.push_back(VecJson(logistic_->coefficients().row(k)));
      }
      logistic = {{"features",
                   "inputs, angle one-hot (pitch, yaw, roll), previous-state "
                   "one-hot (slow, medium, fast; all 0 when unknown)"},
                  {"feature_mean", VecJson(logistic_->feature_mean())},
                  {"feature_sd", VecJson(logistic_->feature_sd())},
                  {"coefficients", coefficients}};  // [state][intercept, slopes...]
    }
    j["state_selector"] = {{"selected", selector_selection_.selected},
                           {"heldout_balanced_accuracy", scores},
                           {"logistic", logistic}};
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
      sj["input_model"] = GmmJson(sm.input_model);
      sj["duration_model"] = GmmJson(sm.duration_model);
      sj["amplitude_model"] = GmmJson(sm.amplitude_model);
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
  Reader r(what);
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
  TemplateModel m;
  HW_ASSIGN_OR_RETURN(std::string shape_name, r.String(j, "template_shape", "model"));
  auto shape = motion::ParseTemplateShape(shape_name);
  if (!shape.ok()) return InvalidInput(what, "unknown template_shape '" + shape_name + "'");
  m.shape_ = *shape;
  m.options_.shape = m.shape_;
  HW_ASSIGN_OR_RETURN(const json* th, r.Field(j, "thresholds", "model"));
  HW_ASSIGN_OR_RETURN(m.options_.thresholds, r.String(*th, "method", "model.thresholds"));
  HW_ASSIGN_OR_RETURN(m.thresholds_.slow_medium_hz,
                      r.Number(*th, "slow_medium_hz", "model.thresholds"));
  HW_ASSIGN_OR_RETURN(m.thresholds_.medium_fast_hz,
                      r.Number(*th, "medium_fast_hz", "model.thresholds"));
  if (!(m.thresholds_.slow_medium_hz > 0 &&
        m.thresholds_.medium_fast_hz > m.thresholds_.slow_medium_hz)) {
    return r.Bad("model.thresholds", "are not 0 < slow_medium_hz < medium_fast_hz");
  }
  m.options_.threshold_scope = "pooled";
  if (has_transitions) {
    HW_ASSIGN_OR_RETURN(m.options_.threshold_scope, r.String(*th, "scope", "model.thresholds"));
    HW_ASSIGN_OR_RETURN(m.selected_threshold_scope_,
                        r.String(*th, "selected_scope", "model.thresholds"));
    if (m.selected_threshold_scope_ != "pooled" && m.selected_threshold_scope_ != "angle") {
      return r.Bad("model.thresholds.selected_scope", "is neither 'pooled' nor 'angle'");
    }
    HW_ASSIGN_OR_RETURN(const json* ss,
                        r.Field(*th, "scope_heldout_balanced_accuracy", "model.thresholds"));
    if (!ss->is_object())
      return r.Bad("model.thresholds.scope_heldout_balanced_accuracy", "is not an object");
    for (const auto& [scope, ba] : ss->items()) {
      if (!ba.is_number()) return r.Bad("model.thresholds." + scope, "is not a number");
      m.threshold_scope_scores_.emplace_back(scope, ba.get<double>());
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
  HW_ASSIGN_OR_RETURN(double dc, r.Number(*opt, "duration_components", op));
  HW_ASSIGN_OR_RETURN(double ac, r.Number(*opt, "amplitude_components", op));
  HW_ASSIGN_OR_RETURN(m.options_.input_model, r.String(*opt, "input_model", op));
  HW_ASSIGN_OR_RETURN(double ic, r.Number(*opt, "input_components", op));
  if (has_transitions) {
    HW_ASSIGN_OR_RETURN(m.options_.transition, r.String(*opt, "transition", op));
  } else {
    m.options_.transition = "none";
  }
  m.options_.state_selector = "gmm";
  if (has_selector) {
    HW_ASSIGN_OR_RETURN(m.options_.state_selector, r.String(*opt, "state_selector", op));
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
  int u_dims = 0;
  for (const auto& name : m.options_.inputs) {
    u_dims +=
        (name == "other_log_duration" || name == "other_log_amplitude" || name == "other_phase")
            ? kNumAngles - 1
            : 1;
  }
  HW_ASSIGN_OR_RETURN(const json* prov, r.Field(j, "provenance", "model"));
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
    HW_ASSIGN_OR_RETURN(it.id, r.String((*items)[i], "id", ip));
    HW_ASSIGN_OR_RETURN(it.audio, r.String((*items)[i], "audio", ip));
    HW_ASSIGN_OR_RETURN(it.audio_sha256, r.String((*items)[i], "audio_sha256", ip));
    HW_ASSIGN_OR_RETURN(it.motion, r.String((*items)[i], "motion", ip));
    HW_ASSIGN_OR_RETURN(it.motion_sha256, r.String((*items)[i], "motion_sha256", ip));
    m.provenance_.items.push_back(std::move(it));
  }
  HW_ASSIGN_OR_RETURN(const json* counts, r.Field(j, "state_counts", "model"));
  for (int s = 0; s < kNumStates; ++s) {
    HW_ASSIGN_OR_RETURN(
        double c,
        r.Number(*counts, std::string(motion::MotionStateName(static_cast<motion::MotionState>(s))),
                 "model.state_counts"));
    m.training_state_counts_[s] = static_cast<int64_t>(c);
  }
  HW_ASSIGN_OR_RETURN(const json* selection, r.Field(j, "input_selection", "model"));
  if (!selection->is_array() || selection->size() != kNumStates) {
    return r.Bad("model.input_selection", "must list exactly 3 states (slow, medium, fast)");
  }
  for (int s = 0; s < kNumStates; ++s) {
    const std::string sp = "model.input_selection[" + std::to_string(s) + "]";
    InputModelSelection& sel = m.input_selection_[s];
    HW_ASSIGN_OR_RETURN(sel.pooling, r.String((*selection)[s], "pooling", sp));
    if (sel.pooling != "angle" && sel.pooling != "pooled") {
      return r.Bad(sp + ".pooling", "is neither 'angle' nor 'pooled'");
    }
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
  if (has_selector) {
    const std::string sp = "model.state_selector";
    HW_ASSIGN_OR_RETURN(const json* ss, r.Field(j, "state_selector", "model"));
    HW_ASSIGN_OR_RETURN(m.selector_selection_.selected, r.String(*ss, "selected", sp));
    if (m.selector_selection_.selected != "gmm" && m.selector_selection_.selected != "logistic") {
      return r.Bad(sp + ".selected", "is neither 'gmm' nor 'logistic'");
    }
    HW_ASSIGN_OR_RETURN(const json* scores, r.Field(*ss, "heldout_balanced_accuracy", sp));
    if (!scores->is_object()) return r.Bad(sp + ".heldout_balanced_accuracy", "is not an object");
    for (const auto& [candidate, score] : scores->items()) {
      HW_ASSIGN_OR_RETURN(double v,
                          r.ToNumber(score, sp + ".heldout_balanced_accuracy." + candidate));
      m.selector_selection_.heldout_balanced_accuracy.emplace_back(candidate, v);
    }
    HW_ASSIGN_OR_RETURN(const json* lj, r.Field(*ss, "logistic", sp));
    const bool want = m.selector_selection_.selected == "logistic";
    if (want != !lj->is_null()) {
      return r.Bad(sp + ".logistic", want ? "is missing for the selected logistic selector"
                                          : "is given although the selector is 'gmm'");
    }
    if (want) {
      const std::string lp = sp + ".logistic";
      const int dims = u_dims + 2 * kNumAngles;
      HW_ASSIGN_OR_RETURN(const json* mj, r.Field(*lj, "feature_mean", lp));
      HW_ASSIGN_OR_RETURN(Eigen::VectorXd mean, r.Vector(*mj, lp + ".feature_mean", dims));
      HW_ASSIGN_OR_RETURN(const json* sdj, r.Field(*lj, "feature_sd", lp));
      HW_ASSIGN_OR_RETURN(Eigen::VectorXd sd, r.Vector(*sdj, lp + ".feature_sd", dims));
      HW_ASSIGN_OR_RETURN(const json* cj, r.Field(*lj, "coefficients", lp));
      if (!cj->is_array() || cj->size() != kNumStates) {
        return r.Bad(lp + ".coefficients", "must have one row per state (3)");
      }
      Eigen::MatrixXd coefficients(kNumStates, dims + 1);
      for (int k = 0; k < kNumStates; ++k) {
        HW_ASSIGN_OR_RETURN(
            Eigen::VectorXd row,
            r.Vector((*cj)[k], lp + ".coefficients[" + std::to_string(k) + "]", dims + 1));
        coefficients.row(k) = row.transpose();
      }
      auto lr = LogisticRegression::Create(std::move(mean), std::move(sd), std::move(coefficients));
      if (!lr.ok()) return r.Bad(lp, lr.status().message());
      m.logistic_ = std::move(*lr);
    }
  }
  HW_ASSIGN_OR_RETURN(const json* angles, r.Field(j, "angles", "model"));
  if (!angles->is_array() || angles->size() != kNumAngles) {
    return r.Bad("model.angles", "must list exactly 3 angles (pitch, yaw, roll)");
  }
  for (int a = 0; a < kNumAngles; ++a) {
    const json& aj = (*angles)[a];
    const std::string ap = std::string("model.angles[") + kAngleNames[a] + "]";
    AngleModel& am = m.angles_[a];
    HW_ASSIGN_OR_RETURN(const json* prior, r.Field(aj, "state_prior", ap));
    HW_ASSIGN_OR_RETURN(Eigen::VectorXd pv, r.Vector(*prior, ap + ".state_prior", kNumStates));
    for (int s = 0; s < kNumStates; ++s) {
      if (!(pv[s] > 0)) return r.Bad(ap + ".state_prior", "has a non-positive entry");
      am.state_prior[s] = pv[s];
    }
    if (has_transitions) {
      HW_ASSIGN_OR_RETURN(const json* atj, r.Field(aj, "thresholds", ap));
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
      HW_ASSIGN_OR_RETURN(sm.input_model, r.Gmm(sj, "input_model", sp, u_dims));
      HW_ASSIGN_OR_RETURN(sm.duration_model, r.Gmm(sj, "duration_model", sp, u_dims + 1));
      HW_ASSIGN_OR_RETURN(sm.amplitude_model, r.Gmm(sj, "amplitude_model", sp, u_dims + 2));
    }
  }
  m.BuildConditioners();
  return m;
}

}  // namespace headwarp::model
