// FramewiseModel <-> versioned JSON. The only file of headwarp::baseline that includes
// nlohmann-json. Doubles are written with 17 significant digits by nlohmann (round trip),
// so a saved and loaded model synthesises exactly the same curve.
#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

#include "core/file_util.h"
#include "core/json_reader.h"
#include "synth/baseline/framewise.h"
#include "synth/gmm/gmm_json.h"

namespace headwarp::baseline {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "headwarp-framewise-model";

json TermToJson(const FramewiseTerm& t, bool voiced) {
  json j;
  j["name"] = t.name;
  j["motion_dims"] = t.motion_dims;
  j["acoustic_dims"] = voiced ? std::vector<std::string>{"log_f0_z", "loudness_z"}
                              : std::vector<std::string>{"loudness_z"};
  j["weight"] = t.weight;
  j["num_components"] = t.gmm.num_components();
  j["selection"] = {{"method", "held-out mean log-likelihood (nats/frame), last part of each clip"},
                    {"candidates", t.candidates},
                    {"heldout_mean_loglik", t.heldout_mean_loglik},
                    {"train_frames", t.train_frames},
                    {"heldout_frames", t.heldout_frames}};
  j["gmm"] = gmm::GmmToJson(t.gmm);
  return j;
}

// The one JSON field reader (core/json_reader.h) with the frame-wise model's advice.
class Reader : public JsonReader<json> {
 public:
  explicit Reader(std::string what)
      : JsonReader(std::move(what),
                   "regenerate the model with `headwarp train-framewise` (docs/baseline.md)") {}
};

json ItemsJson(const std::vector<ProvenanceItem>& items) {
  json out = json::array();
  for (const ProvenanceItem& it : items) {
    out.push_back({{"name", it.name},
                   {"audio", it.audio},
                   {"audio_sha256", it.audio_sha256},
                   {"motion", it.motion},
                   {"motion_sha256", it.motion_sha256},
                   {"frames", it.frames}});
  }
  return out;
}

Result<std::vector<ProvenanceItem>> ReadItems(Reader& rd, const json& items,
                                              const std::string& where) {
  if (!items.is_array()) return rd.Bad(where, "is not an array");
  std::vector<ProvenanceItem> out;
  for (size_t i = 0; i < items.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    HW_RETURN_IF_ERROR(rd.Keys(
        items[i], w, {"name", "audio", "audio_sha256", "motion", "motion_sha256", "frames"}));
    ProvenanceItem it;
    HW_ASSIGN_OR_RETURN(it.name, rd.String(items[i], "name", w));
    HW_ASSIGN_OR_RETURN(it.audio, rd.String(items[i], "audio", w));
    HW_ASSIGN_OR_RETURN(it.audio_sha256, rd.String(items[i], "audio_sha256", w));
    HW_ASSIGN_OR_RETURN(it.motion, rd.String(items[i], "motion", w));
    HW_ASSIGN_OR_RETURN(it.motion_sha256, rd.String(items[i], "motion_sha256", w));
    HW_ASSIGN_OR_RETURN(double frames, rd.Number(items[i], "frames", w));
    it.frames = static_cast<int64_t>(frames);
    out.push_back(std::move(it));
  }
  return out;
}

Result<FramewiseTerm> TermFromJson(Reader& rd, const json& j, const std::string& where,
                                   bool voiced) {
  HW_RETURN_IF_ERROR(rd.Keys(
      j, where,
      {"name", "motion_dims", "acoustic_dims", "weight", "num_components", "selection", "gmm"}));
  FramewiseTerm t;
  HW_ASSIGN_OR_RETURN(t.name, rd.String(j, "name", where));
  HW_ASSIGN_OR_RETURN(const json* md, rd.Field(j, "motion_dims", where));
  HW_ASSIGN_OR_RETURN(std::vector<double> dims, rd.Numbers(*md, where + ".motion_dims"));
  if (dims.empty() || dims.size() > 5)
    return rd.Bad(where + ".motion_dims", "needs 1 to 5 entries");
  std::set<int> seen;
  for (double d : dims) {
    const int di = static_cast<int>(d);
    if (di != d || di < 0 || di > 4 || !seen.insert(di).second) {
      return rd.Bad(where + ".motion_dims", "must be distinct integers in 0..4");
    }
    t.motion_dims.push_back(di);
  }
  HW_ASSIGN_OR_RETURN(const json* ad, rd.Field(j, "acoustic_dims", where));
  const size_t want_acoustic = voiced ? 2 : 1;
  if (!ad->is_array() || ad->size() != want_acoustic) {
    return rd.Bad(where + ".acoustic_dims", voiced ? "must list 2 dims (log_f0_z, loudness_z)"
                                                   : "must list 1 dim (loudness_z)");
  }
  HW_ASSIGN_OR_RETURN(t.weight, rd.Number(j, "weight", where));
  if (!(t.weight > 0.0)) return rd.Bad(where + ".weight", "must be positive");
  HW_ASSIGN_OR_RETURN(const json* sel, rd.Field(j, "selection", where));
  HW_RETURN_IF_ERROR(
      rd.Keys(*sel, where + ".selection",
              {"method", "candidates", "heldout_mean_loglik", "train_frames", "heldout_frames"}));
  if (sel->contains("candidates")) {
    HW_ASSIGN_OR_RETURN(std::vector<double> c,
                        rd.Numbers(sel->at("candidates"), where + ".selection.candidates"));
    for (double v : c) t.candidates.push_back(static_cast<int>(v));
  }
  if (sel->contains("heldout_mean_loglik")) {
    HW_ASSIGN_OR_RETURN(
        t.heldout_mean_loglik,
        rd.Numbers(sel->at("heldout_mean_loglik"), where + ".selection.heldout_mean_loglik"));
  }
  if (sel->contains("train_frames")) {
    HW_ASSIGN_OR_RETURN(double v, rd.Number(*sel, "train_frames", where + ".selection"));
    t.train_frames = static_cast<int>(v);
  }
  if (sel->contains("heldout_frames")) {
    HW_ASSIGN_OR_RETURN(double v, rd.Number(*sel, "heldout_frames", where + ".selection"));
    t.heldout_frames = static_cast<int>(v);
  }
  const int total = static_cast<int>(t.motion_dims.size() + want_acoustic);
  HW_ASSIGN_OR_RETURN(t.gmm, gmm::GmmFromJson(rd, j, "gmm", where, total));
  HW_ASSIGN_OR_RETURN(double nc, rd.Number(j, "num_components", where));
  if (static_cast<int>(nc) != t.gmm.num_components()) {
    return rd.Bad(where + ".num_components", "disagrees with the GMM's component count");
  }
  return t;
}

}  // namespace

std::string FramewiseModel::ToJson() const {
  json j;
  j["format"] = kFormat;
  j["version"] = kFramewiseModelVersion;
  j["description"] =
      "Frame-wise GMM head-motion baseline (Braude et al. Eq. 19, after Le, Ma & Deng 2012). "
      "Motion dims: 0 alpha, 1 beta, 2 gamma (rotation-vector components, rad, per-clip "
      "centred), 3 speed |r_t - r_t-1| (rad/frame), 4 acceleration |r_t - 2r_t-1 + r_t-2| "
      "(rad/frame^2), at rate_hz.";
  j["variant"] = std::string(VariantName(variant));
  j["unvoiced_policy"] = std::string(UnvoicedPolicyName(unvoiced_policy));
  j["rate_hz"] = rate_hz;
  j["speed_epsilon_rad"] = speed_epsilon_rad;
  j["features"] = {{"normalise_per_file", features.normalise_per_file},
                   {"smoothed_loudness", features.smoothed_loudness}};
  j["limits"] = {{"lower_rad", std::vector<double>{lower_rad[0], lower_rad[1], lower_rad[2]}},
                 {"upper_rad", std::vector<double>{upper_rad[0], upper_rad[1], upper_rad[2]}}};
  json vt = json::array(), ut = json::array();
  for (const FramewiseTerm& t : voiced_terms) vt.push_back(TermToJson(t, true));
  for (const FramewiseTerm& t : unvoiced_terms) ut.push_back(TermToJson(t, false));
  j["voiced_terms"] = vt;
  j["unvoiced_terms"] = ut;
  if (global_variance.enabled) {
    const Vec3& a = global_variance.target_amplitude_rad;
    const Vec3& d = global_variance.target_abs_delta_rad;
    j["global_variance"] = {
        {"method",
         "a. per angle, the utterance smoothed until, scaled to the target median |delta|, its "
         "median template amplitude is the target's, then scaled to the target median |delta|; "
         "b. every velocity multiplied by (s/s50)^(q-1), s the frame speed over the three "
         "angles, q making the speed's p95/p50 the target's (median kept), summed again, the "
         "drift low-passed at a 2 s time constant removed; a'. a and b again with each angle's "
         "amplitude target divided by what b did to it; c. one scale about the mean, the "
         "geometric mean of the factors that would bring the median frame speed and the "
         "pooled median template amplitude to the targets (after Toda, Black & Tokuda 2007, "
         "with medians and a quantile ratio for variances)"},
        {"target_amplitude_p50_rad", std::vector<double>{a[0], a[1], a[2]}},
        {"target_abs_delta_p50_rad", std::vector<double>{d[0], d[1], d[2]}},
        {"target_speed_p95_over_p50", global_variance.target_speed_p95_over_p50},
        {"target_speed_p50_rad", global_variance.target_speed_p50_rad},
        {"target_amplitude_pooled_p50_rad", global_variance.target_amplitude_pooled_p50_rad},
        {"clips", global_variance.clips}};
    if (!global_variance.adapted_sample.empty()) {
      const Vec3& ta = global_variance.trained_amplitude_rad;
      const Vec3& td = global_variance.trained_abs_delta_rad;
      j["global_variance"]["adaptation"] = {
          {"method",
           "targets set to the speaker sample's (median template amplitude and median |delta| "
           "per angle, p50 and p95/p50 of the frame speed, the pooled median template "
           "amplitude, pooled over the sample's clips); GMMs kept"},
          {"sample", ItemsJson(global_variance.adapted_sample)},
          {"sample_seconds", global_variance.adapted_seconds},
          {"trained_target_amplitude_p50_rad", std::vector<double>{ta[0], ta[1], ta[2]}},
          {"trained_target_abs_delta_p50_rad", std::vector<double>{td[0], td[1], td[2]}},
          {"trained_target_speed_p95_over_p50", global_variance.trained_speed_p95_over_p50},
          {"trained_target_speed_p50_rad", global_variance.trained_speed_p50_rad},
          {"trained_target_amplitude_pooled_p50_rad",
           global_variance.trained_amplitude_pooled_p50_rad}};
    }
  }
  const json items = ItemsJson(provenance.items);
  j["provenance"] = {{"software_version", provenance.software_version},
                     {"git_revision", provenance.git_revision},
                     {"corpus", provenance.corpus},
                     {"corpus_sha256", provenance.corpus_sha256},
                     {"training_command", provenance.training_command},
                     {"licence_note", provenance.licence_note},
                     {"items", items}};
  return j.dump(1) + "\n";
}

Status FramewiseModel::Save(const std::filesystem::path& path) const {
  return WriteFileAtomic(path, ToJson());
}

Result<FramewiseModel> FramewiseModel::Load(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return FromJson(text, path.string());
}

Result<FramewiseModel> FramewiseModel::FromJson(std::string_view text, std::string_view what) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  Reader rd{std::string(what)};
  if (j.is_discarded()) {
    return InvalidInput(what, "is not valid JSON", "check that it is a frame-wise model file");
  }
  HW_RETURN_IF_ERROR(rd.Keys(j, "model",
                             {"format", "version", "description", "variant", "unvoiced_policy",
                              "rate_hz", "speed_epsilon_rad", "features", "limits", "voiced_terms",
                              "unvoiced_terms", "global_variance", "provenance"}));
  HW_ASSIGN_OR_RETURN(std::string format, rd.String(j, "format", "model"));
  if (format != kFormat) {
    return InvalidInput(what, "format is '" + format + "', not '" + kFormat + "'",
                        "pass a frame-wise model (the template model goes with --system template)");
  }
  HW_ASSIGN_OR_RETURN(double version, rd.Number(j, "version", "model"));
  if (version != kFramewiseModelVersion) {
    return Unsupported(what,
                       "model version " + std::to_string(static_cast<int>(version)) +
                           " is not supported (this software reads version " +
                           std::to_string(kFramewiseModelVersion) + ")",
                       "retrain the model with this version of headwarp");
  }
  FramewiseModel m;
  HW_ASSIGN_OR_RETURN(std::string variant, rd.String(j, "variant", "model"));
  {
    auto v = ParseVariant(variant);
    if (!v.ok()) return rd.Bad("model.variant", "is '" + variant + "' (use joint or le2012)");
    m.variant = *v;
  }
  HW_ASSIGN_OR_RETURN(std::string policy, rd.String(j, "unvoiced_policy", "model"));
  {
    auto p = ParseUnvoicedPolicy(policy);
    if (!p.ok())
      return rd.Bad("model.unvoiced_policy", "is '" + policy + "' (use separate_model or hold)");
    m.unvoiced_policy = *p;
  }
  HW_ASSIGN_OR_RETURN(m.rate_hz, rd.Number(j, "rate_hz", "model"));
  if (!(m.rate_hz > 0)) return rd.Bad("model.rate_hz", "must be positive");
  HW_ASSIGN_OR_RETURN(m.speed_epsilon_rad, rd.Number(j, "speed_epsilon_rad", "model"));
  if (!(m.speed_epsilon_rad > 0)) return rd.Bad("model.speed_epsilon_rad", "must be positive");
  HW_ASSIGN_OR_RETURN(const json* feats, rd.Field(j, "features", "model"));
  HW_RETURN_IF_ERROR(
      rd.Keys(*feats, "model.features", {"normalise_per_file", "smoothed_loudness"}));
  HW_ASSIGN_OR_RETURN(m.features.normalise_per_file,
                      rd.Bool(*feats, "normalise_per_file", "model.features"));
  HW_ASSIGN_OR_RETURN(m.features.smoothed_loudness,
                      rd.Bool(*feats, "smoothed_loudness", "model.features"));
  HW_ASSIGN_OR_RETURN(const json* lim, rd.Field(j, "limits", "model"));
  HW_RETURN_IF_ERROR(rd.Keys(*lim, "model.limits", {"lower_rad", "upper_rad"}));
  HW_ASSIGN_OR_RETURN(const json* lo, rd.Field(*lim, "lower_rad", "model.limits"));
  HW_ASSIGN_OR_RETURN(const json* hi, rd.Field(*lim, "upper_rad", "model.limits"));
  HW_ASSIGN_OR_RETURN(std::vector<double> lov, rd.Numbers(*lo, "model.limits.lower_rad"));
  HW_ASSIGN_OR_RETURN(std::vector<double> hiv, rd.Numbers(*hi, "model.limits.upper_rad"));
  if (lov.size() != 3 || hiv.size() != 3)
    return rd.Bad("model.limits", "needs 3 lower and 3 upper values");
  for (int i = 0; i < 3; ++i) {
    m.lower_rad[i] = lov[static_cast<size_t>(i)];
    m.upper_rad[i] = hiv[static_cast<size_t>(i)];
    if (!(m.lower_rad[i] < m.upper_rad[i]))
      return rd.Bad("model.limits", "lower must be below upper");
  }
  for (const bool voiced : {true, false}) {
    const std::string key = voiced ? "voiced_terms" : "unvoiced_terms";
    HW_ASSIGN_OR_RETURN(const json* terms, rd.Field(j, key, "model"));
    if (!terms->is_array()) return rd.Bad("model." + key, "is not an array");
    for (size_t i = 0; i < terms->size(); ++i) {
      HW_ASSIGN_OR_RETURN(
          FramewiseTerm t,
          TermFromJson(rd, (*terms)[i], "model." + key + "[" + std::to_string(i) + "]", voiced));
      (voiced ? m.voiced_terms : m.unvoiced_terms).push_back(std::move(t));
    }
  }
  if (m.voiced_terms.empty()) return rd.Bad("model.voiced_terms", "is empty");
  if (m.unvoiced_policy == UnvoicedPolicy::kSeparateModel && m.unvoiced_terms.empty()) {
    return rd.Bad("model.unvoiced_terms", "is empty although unvoiced_policy is separate_model");
  }
  if (j.contains("global_variance")) {
    const json& gv = j["global_variance"];
    HW_RETURN_IF_ERROR(rd.Keys(gv, "model.global_variance",
                               {"method", "target_amplitude_p50_rad", "target_abs_delta_p50_rad",
                                "target_speed_p95_over_p50", "target_speed_p50_rad",
                                "target_amplitude_pooled_p50_rad", "clips", "adaptation"}));
    for (auto [key, target] :
         {std::pair{"target_amplitude_p50_rad", &m.global_variance.target_amplitude_rad},
          std::pair{"target_abs_delta_p50_rad", &m.global_variance.target_abs_delta_rad}}) {
      const std::string where = std::string("model.global_variance.") + key;
      HW_ASSIGN_OR_RETURN(const json* tv, rd.Field(gv, key, "model.global_variance"));
      HW_ASSIGN_OR_RETURN(std::vector<double> t, rd.Numbers(*tv, where));
      if (t.size() != 3) return rd.Bad(where, "needs 3 values");
      for (int i = 0; i < 3; ++i) {
        if (!(t[static_cast<size_t>(i)] > 0)) return rd.Bad(where, "values must be > 0");
        (*target)[i] = t[static_cast<size_t>(i)];
      }
    }
    for (auto [key, target] :
         {std::pair{"target_speed_p95_over_p50", &m.global_variance.target_speed_p95_over_p50},
          std::pair{"target_speed_p50_rad", &m.global_variance.target_speed_p50_rad},
          std::pair{"target_amplitude_pooled_p50_rad",
                    &m.global_variance.target_amplitude_pooled_p50_rad}}) {
      HW_ASSIGN_OR_RETURN(*target, rd.Number(gv, key, "model.global_variance"));
      if (!(*target > 0)) return rd.Bad(std::string("model.global_variance.") + key, "must be > 0");
    }
    HW_ASSIGN_OR_RETURN(double clips, rd.Number(gv, "clips", "model.global_variance"));
    m.global_variance.clips = static_cast<int64_t>(clips);
    m.global_variance.enabled = true;
    if (gv.contains("adaptation")) {
      const json& ad = gv["adaptation"];
      const std::string w = "model.global_variance.adaptation";
      HW_RETURN_IF_ERROR(
          rd.Keys(ad, w,
                  {"method", "sample", "sample_seconds", "trained_target_amplitude_p50_rad",
                   "trained_target_abs_delta_p50_rad", "trained_target_speed_p95_over_p50",
                   "trained_target_speed_p50_rad", "trained_target_amplitude_pooled_p50_rad"}));
      HW_ASSIGN_OR_RETURN(const json* sample, rd.Field(ad, "sample", w));
      HW_ASSIGN_OR_RETURN(m.global_variance.adapted_sample, ReadItems(rd, *sample, w + ".sample"));
      if (m.global_variance.adapted_sample.empty()) return rd.Bad(w + ".sample", "is empty");
      HW_ASSIGN_OR_RETURN(m.global_variance.adapted_seconds, rd.Number(ad, "sample_seconds", w));
      for (auto [key, target] :
           {std::pair{"trained_target_amplitude_p50_rad", &m.global_variance.trained_amplitude_rad},
            std::pair{"trained_target_abs_delta_p50_rad",
                      &m.global_variance.trained_abs_delta_rad}}) {
        HW_ASSIGN_OR_RETURN(const json* tv, rd.Field(ad, key, w));
        HW_ASSIGN_OR_RETURN(std::vector<double> t, rd.Numbers(*tv, w + "." + key));
        if (t.size() != 3) return rd.Bad(w + "." + key, "needs 3 values");
        for (int i = 0; i < 3; ++i) (*target)[i] = t[static_cast<size_t>(i)];
      }
      for (auto [key, target] :
           {std::pair{"trained_target_speed_p95_over_p50",
                      &m.global_variance.trained_speed_p95_over_p50},
            std::pair{"trained_target_speed_p50_rad", &m.global_variance.trained_speed_p50_rad},
            std::pair{"trained_target_amplitude_pooled_p50_rad",
                      &m.global_variance.trained_amplitude_pooled_p50_rad}}) {
        HW_ASSIGN_OR_RETURN(*target, rd.Number(ad, key, w));
      }
    }
  }
  HW_ASSIGN_OR_RETURN(const json* prov, rd.Field(j, "provenance", "model"));
  HW_RETURN_IF_ERROR(rd.Keys(*prov, "model.provenance",
                             {"software_version", "git_revision", "corpus", "corpus_sha256",
                              "training_command", "licence_note", "items"}));
  auto str = [&](const char* key, std::string* out) -> Status {
    if (!prov->contains(key)) return Status::Ok();
    HW_ASSIGN_OR_RETURN(*out, rd.String(*prov, key, "model.provenance"));
    return Status::Ok();
  };
  HW_RETURN_IF_ERROR(str("software_version", &m.provenance.software_version));
  HW_RETURN_IF_ERROR(str("git_revision", &m.provenance.git_revision));
  HW_RETURN_IF_ERROR(str("corpus", &m.provenance.corpus));
  HW_RETURN_IF_ERROR(str("corpus_sha256", &m.provenance.corpus_sha256));
  HW_RETURN_IF_ERROR(str("training_command", &m.provenance.training_command));
  HW_RETURN_IF_ERROR(str("licence_note", &m.provenance.licence_note));
  if (prov->contains("items")) {
    HW_ASSIGN_OR_RETURN(m.provenance.items,
                        ReadItems(rd, prov->at("items"), "model.provenance.items"));
  }
  // The synthesis code relies on these shapes; check them so a hand-edited file cannot crash it.
  for (const bool voiced : {true, false}) {
    for (const FramewiseTerm& t : voiced ? m.voiced_terms : m.unvoiced_terms) {
      const int g = voiced ? 2 : 1;
      if (t.gmm.dims() != static_cast<int>(t.motion_dims.size()) + g) {
        return rd.Bad("model terms", "term '" + t.name + "' has GMM dims that do not match");
      }
      if (t.gmm.num_components() > 256)
        return rd.Bad("model terms", "has more than 256 components");
    }
  }
  return m;
}

}  // namespace headwarp::baseline
