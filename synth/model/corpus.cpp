#include "synth/model/corpus.h"

#include <algorithm>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/file_util.h"
#include "core/limits.h"
#include "core/parallel.h"

namespace headwarp::model {
namespace {

using nlohmann::json;

Status ParseMotionOptions(const json& j, const std::string& file, const std::string& where,
                          motion::MotionReadOptions* o) {
  if (!j.is_object()) return InvalidInput(file, where + " is not an object");
  // The options that are plain strings.
  const std::pair<const char*, std::string*> string_options[] = {
      {"euler_order", &o->euler_order},     {"angle_unit", &o->angle_unit},
      {"column_prefix", &o->column_prefix}, {"head_joint", &o->head_joint},
      {"ref_joint", &o->ref_joint},         {"source_forward", &o->source_forward}};
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const json& v = it.value();
    auto want_string = [&](std::string* out) -> Status {
      if (!v.is_string()) return InvalidInput(file, where + "." + k + " must be a string");
      *out = v.get<std::string>();
      return Status::Ok();
    };
    std::string* string_option = nullptr;
    for (const auto& [name, field] : string_options) {
      if (k == name) string_option = field;
    }
    if (string_option != nullptr) {
      HW_RETURN_IF_ERROR(want_string(string_option));
    } else if (k == "format") {
      std::string f;
      HW_RETURN_IF_ERROR(want_string(&f));
      if (f == "auto") {
        o->format = motion::MotionFormat::kAuto;
      } else if (f == "csv") {
        o->format = motion::MotionFormat::kRotationCsv;
      } else if (f == "marker_csv") {
        o->format = motion::MotionFormat::kMarkerCsv;
      } else if (f == "bvh") {
        o->format = motion::MotionFormat::kBvh;
      } else if (f == "npz") {
        o->format = motion::MotionFormat::kNpz;
      } else {
        return InvalidInput(file, where + ".format '" + f + "' is unknown",
                            "use auto, csv, marker_csv, bvh or npz");
      }
    } else if (k == "declared_rate_hz" || k == "lowpass_cutoff_hz") {
      if (!v.is_number()) return InvalidInput(file, where + "." + k + " must be a number");
      (k == "declared_rate_hz" ? o->declared_rate_hz : o->lowpass_cutoff_hz) = v.get<double>();
    } else if (k == "lowpass") {
      if (!v.is_boolean()) return InvalidInput(file, where + ".lowpass must be true or false");
      o->lowpass = v.get<bool>();
    } else {
      return InvalidInput(file, where + " has unknown key '" + k + "'",
                          "see docs/model.md for the motion_options keys");
    }
  }
  return Status::Ok();
}

}  // namespace

Result<Corpus> LoadCorpus(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseCorpus(text, path);
}

Result<Corpus> ParseCorpus(std::string_view text, const std::filesystem::path& path) {
  const std::string file = path.string();
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidInput(file, "is not valid JSON");
  if (!j.is_object()) return InvalidInput(file, "must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "format" && it.key() != "version" && it.key() != "name" &&
        it.key() != "items" && it.key() != "description") {
      return InvalidInput(file, "unknown key '" + it.key() + "'",
                          "allowed: format, version, name, description, items");
    }
  }
  if (!j.contains("format") || j["format"] != "headwarp-corpus") {
    return InvalidInput(file, "\"format\" must be \"headwarp-corpus\"");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1) {
    return Unsupported(file, "corpus version must be 1");
  }
  Corpus c;
  c.path = path;
  if (j.contains("name")) {
    if (!j["name"].is_string()) return InvalidInput(file, "\"name\" must be a string");
    c.name = j["name"].get<std::string>();
  }
  if (!j.contains("items") || !j["items"].is_array() || j["items"].empty()) {
    return InvalidInput(file, "\"items\" must be a non-empty array");
  }
  const std::filesystem::path base = path.has_parent_path() ? path.parent_path() : ".";
  std::set<std::string> ids;
  for (size_t i = 0; i < j["items"].size(); ++i) {
    const json& it = j["items"][i];
    const std::string where = "items[" + std::to_string(i) + "]";
    if (!it.is_object()) return InvalidInput(file, where + " is not an object");
    CorpusItem item;
    for (auto f = it.begin(); f != it.end(); ++f) {
      const std::string& k = f.key();
      if (k == "motion_options") {
        HW_RETURN_IF_ERROR(
            ParseMotionOptions(f.value(), file, where + ".motion_options", &item.motion_options));
        continue;
      }
      if (k != "id" && k != "audio" && k != "motion" && k != "speaker" && k != "split") {
        return InvalidInput(file, where + " has unknown key '" + k + "'",
                            "allowed: id, audio, motion, speaker, split, motion_options");
      }
      if (!f.value().is_string()) return InvalidInput(file, where + "." + k + " must be a string");
      const std::string v = f.value().get<std::string>();
      if (k == "id") item.id = v;
      if (k == "audio") item.audio_as_written = v;
      if (k == "motion") item.motion_as_written = v;
      if (k == "speaker") item.speaker = v;
      if (k == "split") item.split = v;
    }
    if (item.id.empty() || item.audio_as_written.empty() || item.motion_as_written.empty()) {
      return InvalidInput(file, where + " needs \"id\", \"audio\" and \"motion\"");
    }
    if (!ids.insert(item.id).second) {
      return InvalidInput(file, where + ": id '" + item.id + "' is used twice");
    }
    auto resolve = [&](const std::string& p) {
      const std::filesystem::path q(p);
      return (q.is_absolute() ? q : base / q).lexically_normal();
    };
    item.audio = resolve(item.audio_as_written);
    item.motion = resolve(item.motion_as_written);
    HW_RETURN_IF_ERROR(CheckReadableFile(item.audio).WithContext(file + " " + where));
    HW_RETURN_IF_ERROR(CheckReadableFile(item.motion).WithContext(file + " " + where));
    c.items.push_back(std::move(item));
  }
  return c;
}

Result<std::vector<LoadedClip>> LoadClips(const Corpus& corpus,
                                          const features::FeatureOptions& feature_options,
                                          int threads) {
  const int64_t n = static_cast<int64_t>(corpus.items.size());
  std::vector<LoadedClip> out(n);
  auto load = [&](int64_t i) -> Status {
    const CorpusItem& item = corpus.items[i];
    auto fail = [&](const Status& s) { return s.WithContext("corpus item " + item.id); };
    auto track = features::ExtractFromFile(item.audio, feature_options);
    if (!track.ok()) return fail(track.status());
    if (track->size() < 2) {
      return fail(InvalidInput(item.audio.string(),
                               "the audio gives " + std::to_string(track->size()) +
                                   " feature frame(s); an item needs at least 20 ms of speech",
                               "remove the item or give the whole recording"));
    }
    auto curve = motion::ReadMotion(item.motion, item.motion_options);
    if (!curve.ok()) return fail(curve.status());
    if (std::abs(curve->rate_hz - track->rate_hz) > 1e-9) {
      return fail(Internal("motion rate " + std::to_string(curve->rate_hz) +
                           " Hz differs from the feature rate"));
    }
    auto audio_hash = Sha256File(item.audio);
    if (!audio_hash.ok()) return fail(audio_hash.status());
    auto motion_hash = Sha256File(item.motion);
    if (!motion_hash.ok()) return fail(motion_hash.status());
    LoadedClip& lc = out[i];
    lc.clip.id = item.id;
    lc.clip.features = std::move(*track);
    lc.clip.motion = std::move(*curve);
    if (lc.clip.motion.size() > lc.clip.features.size()) {
      lc.clip.motion.r.resize(lc.clip.features.size());
    }
    lc.provenance = {item.id, item.audio_as_written, *audio_hash, item.motion_as_written,
                     *motion_hash};
    lc.speaker = item.speaker;
    lc.split = item.split;
    return Status::Ok();
  };
  // The parser boundary for the whole item: any exception names its files.
  HW_RETURN_IF_ERROR(ParallelFor(n, threads, corpus.path.string(), [&](int64_t i) -> Status {
    const CorpusItem& item = corpus.items[i];
    return GuardParser(item.audio.string() + " / " + item.motion.string(), [&] { return load(i); });
  }));
  return out;
}

}  // namespace headwarp::model
