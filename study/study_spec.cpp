#include "study/study_spec.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/limits.h"

namespace headwarp::study {

namespace fs = std::filesystem;
using nlohmann::json;

bool ScalesMotionLevel(const MotionLevelMatching& m, const SystemSpec& sys) {
  if (!m.enabled || sys.id == m.reference) return false;
  if (SynthesisesFromModel(sys.source)) return true;
  return sys.source == SystemSource::kFiles && m.scale_files;
}

std::string_view DesignName(Design d) { return d == Design::kPaper ? "paper" : "all_pairs"; }
std::string_view LayoutName(Layout l) {
  return l == Layout::kSeparate ? "separate" : "side_by_side";
}

namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// Unknown keys are errors: a misspelled "participant" silently ignored would plan the wrong
// study (pbrt's paramdict does the same for scene files).
Status CheckKeys(const json& obj, const std::vector<std::string>& known, const std::string& path,
                 const std::string& where) {
  if (!obj.is_object()) return InvalidInput(path, where + " must be a JSON object");
  for (const auto& [key, value] : obj.items()) {
    (void)value;
    bool found = false;
    for (const auto& k : known) found = found || k == key;
    if (!found) {
      return InvalidInput(path, "unknown key '" + key + "' in " + where,
                          "known keys are: " + Join(known));
    }
  }
  return Status::Ok();
}

Result<std::string> GetString(const json& obj, const char* key, const std::string& path,
                              const std::string& where) {
  const auto& v = obj.at(key);
  if (!v.is_string()) {
    return InvalidInput(path, where + "." + key + " must be a string, not " + v.dump());
  }
  return v.get<std::string>();
}

Result<double> GetNumber(const json& obj, const char* key, const std::string& path,
                         const std::string& where) {
  const auto& v = obj.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    return InvalidInput(path, where + "." + key + " must be a finite number, not " + v.dump());
  }
  return v.get<double>();
}

Result<int> GetInt(const json& obj, const char* key, const std::string& path,
                   const std::string& where) {
  const auto& v = obj.at(key);
  if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > 1000000) {
    return InvalidInput(
        path,
        where + "." + key + " must be a non-negative integer (at most 1000000), not " + v.dump());
  }
  return static_cast<int>(v.get<int64_t>());
}

Result<bool> GetBool(const json& obj, const char* key, const std::string& path,
                     const std::string& where) {
  const auto& v = obj.at(key);
  if (!v.is_boolean()) {
    return InvalidInput(path, where + "." + key + " must be true or false, not " + v.dump());
  }
  return v.get<bool>();
}

// "motion_read": {"head_joint": "Kopf", "head_markers": ["a", "b", "c"], "lowpass": true}
// -> name -> text (numbers as their shortest text, booleans "true"/"false", name lists
// comma-separated). The names and values are checked where motion is read.
Result<std::map<std::string, std::string>> GetMotionRead(const json& v, const std::string& path) {
  if (!v.is_object()) {
    return InvalidInput(path, "motion_read must be an object, e.g. {\"head_joint\": \"Head\"}");
  }
  std::map<std::string, std::string> out;
  for (const auto& [key, value] : v.items()) {
    if (value.is_string()) {
      out[key] = value.get<std::string>();
    } else if (value.is_boolean()) {
      out[key] = value.get<bool>() ? "true" : "false";
    } else if (value.is_number()) {
      out[key] = FormatDouble(value.get<double>());
    } else if (value.is_array() && std::all_of(value.begin(), value.end(), [](const json& e) {
                 return e.is_string() && e.get<std::string>().find(',') == std::string::npos;
               })) {
      std::string names;
      for (const auto& e : value) names += (names.empty() ? "" : ",") + e.get<std::string>();
      out[key] = names;
    } else {
      return InvalidInput(path, "motion_read." + key +
                                    " must be a string, a number, true/false "
                                    "or a list of names, not " +
                                    value.dump());
    }
  }
  return out;
}

// "match_motion_level": true | false | {"reference": "<system id>", "scale_files": bool}.
Result<MotionLevelMatching> GetMotionLevelMatching(const json& v, const std::string& path) {
  MotionLevelMatching m;
  if (v.is_boolean()) {
    m.enabled = v.get<bool>();
    return m;
  }
  const std::string usage =
      "use true, false or {\"reference\": \"natural\", \"scale_files\": false}";
  if (!v.is_object()) {
    return InvalidInput(
        path, "match_motion_level must be true, false or an object, not " + v.dump(), usage);
  }
  HW_RETURN_IF_ERROR(CheckKeys(v, {"reference", "scale_files"}, path, "match_motion_level"));
  m.enabled = true;
  if (v.contains("reference")) {
    HW_ASSIGN_OR_RETURN(m.reference, GetString(v, "reference", path, "match_motion_level"));
    if (m.reference.empty()) {
      return InvalidInput(path, "match_motion_level.reference must name a system", usage);
    }
  }
  if (v.contains("scale_files")) {
    HW_ASSIGN_OR_RETURN(m.scale_files, GetBool(v, "scale_files", path, "match_motion_level"));
  }
  return m;
}

fs::path Resolve(const fs::path& base, const std::string& p) {
  const fs::path path(p);
  return path.is_absolute() ? path : (base / path).lexically_normal();
}

Result<SystemSpec> ParseSystem(const json& j, const std::string& path, const std::string& where) {
  HW_RETURN_IF_ERROR(CheckKeys(j, {"id", "label", "source", "model"}, path, where));
  if (!j.contains("id")) return InvalidInput(path, where + " has no \"id\"");
  SystemSpec s;
  HW_ASSIGN_OR_RETURN(s.id, GetString(j, "id", path, where));
  s.label = s.id;
  if (j.contains("label")) {
    HW_ASSIGN_OR_RETURN(s.label, GetString(j, "label", path, where));
  }
  // Without "source", a system named like a source (natural, mocap, template, framewise)
  // has that source.
  const std::string source =
      j.contains("source") ? j.at("source").is_string() ? j.at("source").get<std::string>() : ""
                           : s.id;
  if (j.contains("source") && !j.at("source").is_string()) {
    return InvalidInput(path, where + ".source must be a string, not " + j.at("source").dump());
  }
  const Result<SystemSource> parsed = ParseSource(source);
  if (!parsed.ok()) {
    return InvalidInput(path, "system '" + s.id + "' has unknown source '" + source + "'",
                        "use \"source\": \"natural\" (or \"mocap\"), \"template\", "
                        "\"framewise\" or \"files\"");
  }
  s.source = *parsed;
  if (j.contains("model")) {
    HW_ASSIGN_OR_RETURN(const std::string m, GetString(j, "model", path, where));
    s.model = m;
  }
  return s;
}

Result<StorySpec> ParseStory(const json& j, const std::string& path, const fs::path& base,
                             const std::string& where, double segment_duration_s) {
  HW_RETURN_IF_ERROR(
      CheckKeys(j, {"id", "audio", "mocap", "motion", "segments_s", "duration_s"}, path, where));
  if (!j.contains("id")) return InvalidInput(path, where + " has no \"id\"");
  if (!j.contains("audio")) return InvalidInput(path, where + " has no \"audio\" file");
  StorySpec s;
  HW_ASSIGN_OR_RETURN(s.id, GetString(j, "id", path, where));
  HW_ASSIGN_OR_RETURN(const std::string audio, GetString(j, "audio", path, where));
  s.audio = Resolve(base, audio);
  if (j.contains("mocap")) {
    HW_ASSIGN_OR_RETURN(const std::string mocap, GetString(j, "mocap", path, where));
    s.mocap = Resolve(base, mocap);
  }
  if (j.contains("motion")) {
    const json& motion = j.at("motion");
    if (!motion.is_object()) {
      return InvalidInput(path, where + ".motion must be an object: system id -> motion file",
                          "e.g. \"motion\": {\"mysys\": \"stories/s01_mysys.bvh\"}");
    }
    for (const auto& [id, file] : motion.items()) {
      HW_ASSIGN_OR_RETURN(const std::string f,
                          GetString(motion, id.c_str(), path, where + ".motion"));
      s.motion[id] = Resolve(base, f);
    }
  }
  if (j.contains("segments_s") && j.contains("duration_s")) {
    return InvalidInput(path, where + " has both \"segments_s\" and \"duration_s\"",
                        "give the segment start times or the story duration, not both");
  }
  if (j.contains("segments_s")) {
    const auto& seg = j.at("segments_s");
    if (!seg.is_array()) return InvalidInput(path, where + ".segments_s must be an array");
    for (const auto& v : seg) {
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0) {
        return InvalidInput(path, where + ".segments_s holds " + v.dump(),
                            "segment starts are non-negative seconds");
      }
      s.segment_starts_s.push_back(v.get<double>());
    }
  } else if (j.contains("duration_s")) {
    HW_ASSIGN_OR_RETURN(const double d, GetNumber(j, "duration_s", path, where));
    // Before the segments are made: a story is at most a day of audio, and has no more
    // segments than a plan has trials (docs/reliability.md).
    if (!(d >= 0)) {
      return InvalidInput(path, where + ".duration_s is " + FormatDouble(d),
                          "a story's duration is non-negative seconds");
    }
    HW_RETURN_IF_ERROR(CheckCap(path, where + ".duration_s (s)", d, limits::kMaxAudioDurationS,
                                "a story is at most a day of audio"));
    const double segments = std::floor(d / segment_duration_s + 1e-9);
    HW_RETURN_IF_ERROR(CheckCap(path, where + "'s segments (duration_s / segment_duration_s)",
                                segments, static_cast<double>(limits::kMaxPlanTrials),
                                "use a longer segment_duration_s"));
    const int n = static_cast<int>(segments);
    for (int i = 0; i < n; ++i) s.segment_starts_s.push_back(i * segment_duration_s);
    if (n == 0) {
      return InvalidInput(path,
                          where + " lasts " + std::to_string(d) + " s, shorter than one segment (" +
                              std::to_string(segment_duration_s) + " s)",
                          "use a longer story or a shorter segment_duration_s");
    }
  } else {
    s.segment_starts_s.push_back(0.0);
  }
  return s;
}

// A system's model file, checked before anything is planned or rendered: it exists, is
// JSON, and its "format" is the kind of model the source synthesises with. (The renderer
// loads it fully; this catches a wrong or missing path at plan time.)
Status CheckModelFile(const SystemSpec& s, const std::string& path) {
  const std::string what = "system '" + s.id + "': model file " + s.model.string();
  if (!SynthesisesFromModel(s.source)) {
    return InvalidInput(path,
                        "system '" + s.id + "' has source \"" + std::string(SourceName(s.source)) +
                            "\" and a \"model\"",
                        s.source == SystemSource::kNatural
                            ? "natural motion comes from each story's \"mocap\" file; remove "
                              "\"model\""
                            : "a files system's motion comes from each story's \"motion\"; "
                              "remove \"model\"");
  }
  const Status readable = CheckReadableFile(s.model);
  if (!readable.ok()) {
    return NotFound(path, what + " is missing or unreadable (" + readable.message() + ")",
                    "fix the system's \"model\" path (relative paths start at the study "
                    "file's folder), or remove it to use the default model");
  }
  HW_ASSIGN_OR_RETURN(const std::string text, ReadFile(s.model));
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  const bool is_template = s.source == SystemSource::kTemplate;
  const std::string want = is_template ? "headwarp-template-model" : "headwarp-framewise-model";
  const std::string got = j.is_object() && j.contains("format") && j["format"].is_string()
                              ? j["format"].get<std::string>()
                              : "";
  if (got != want) {
    return InvalidInput(
        path,
        what + (j.is_discarded() ? " is not JSON"
                                 : " is not a " + std::string(SourceName(s.source)) +
                                       " model (format '" + got + "', expected '" + want + "')"),
        is_template ? "give a file written by `headwarp train`"
                    : "give a file written by `headwarp train-framewise`");
  }
  return Status::Ok();
}

}  // namespace

Status ValidateStudySpec(const StudySpec& spec, const std::string& path) {
  if (!IsValidId(spec.name)) {
    return InvalidInput(path, "study name '" + spec.name + "' is not a valid id",
                        "use letters, digits, '_' and '-' only");
  }
  if (spec.systems.size() < 2) {
    return InvalidInput(
        path, "a study needs at least two systems, found " + std::to_string(spec.systems.size()));
  }
  std::set<std::string> ids;
  bool needs_mocap = false;
  std::set<std::string> files_systems;
  for (const auto& s : spec.systems) {
    if (!IsValidId(s.id)) {
      return InvalidInput(path, "system id '" + s.id + "' is not a valid id",
                          "use letters, digits, '_' and '-' only (at most 64)");
    }
    if (!ids.insert(s.id).second)
      return InvalidInput(path, "system '" + s.id + "' is listed twice");
    if (!s.model.empty()) HW_RETURN_IF_ERROR(CheckModelFile(s, path));
    needs_mocap = needs_mocap || s.source == SystemSource::kNatural;
    if (s.source == SystemSource::kFiles) {
      HW_RETURN_IF_ERROR(CheckFilesSystemName(s.id).WithContext(path + ": system '" + s.id + "'"));
      files_systems.insert(s.id);
    }
  }
  if (spec.match_motion_level.enabled && !ids.count(spec.match_motion_level.reference)) {
    return InvalidInput(path,
                        "match_motion_level.reference '" + spec.match_motion_level.reference +
                            "' names no system of the study",
                        "use one of the ids in \"systems\" (e.g. \"natural\")");
  }
  if (spec.stories.empty()) return InvalidInput(path, "the study lists no stories");
  std::set<std::string> story_ids;
  size_t items = 0;
  for (const auto& st : spec.stories) {
    if (!IsValidId(st.id)) return InvalidInput(path, "story id '" + st.id + "' is not a valid id");
    if (!story_ids.insert(st.id).second) {
      return InvalidInput(path, "story '" + st.id + "' is listed twice");
    }
    Status audio = CheckReadableFile(st.audio);
    if (!audio.ok()) {
      return NotFound(path,
                      "story '" + st.id + "': audio file " + st.audio.string() +
                          " is missing or unreadable (" + audio.message() + ")",
                      "fix the \"audio\" path (relative paths start at the study file's folder)");
    }
    if (!st.mocap.empty()) {
      Status m = CheckReadableFile(st.mocap);
      if (!m.ok()) {
        return NotFound(
            path,
            "story '" + st.id + "': motion file " + st.mocap.string() + " is missing or unreadable",
            "fix the \"mocap\" path");
      }
    } else if (needs_mocap) {
      return InvalidInput(path, "story '" + st.id + "' has no \"mocap\" file",
                          "a system with source \"mocap\" (natural motion) needs one per story");
    }
    for (const std::string& id : files_systems) {
      const auto it = st.motion.find(id);
      if (it == st.motion.end()) {
        return InvalidInput(path,
                            "story '" + st.id + "' has no motion file for system '" + id + "'",
                            "a system with source \"files\" needs one per story: \"motion\": "
                            "{\"" +
                                id + "\": \"stories/" + st.id + "_" + id + ".bvh\"}");
      }
      if (Status m = CheckReadableFile(it->second); !m.ok()) {
        return NotFound(path,
                        "story '" + st.id + "': motion file " + it->second.string() +
                            " of system '" + id + "' is missing or unreadable (" + m.message() +
                            ")",
                        "fix the path in the story's \"motion\" (relative paths start at the "
                        "study file's folder)");
      }
    }
    for (const auto& [id, file] : st.motion) {
      if (!files_systems.count(id)) {
        return InvalidInput(path,
                            "story '" + st.id + "' has a motion file for '" + id +
                                "', which is no system with source \"files\"",
                            "add {\"id\": \"" + id +
                                "\", \"source\": \"files\"} to \"systems\" "
                                "or remove the entry");
      }
    }
    if (st.segment_starts_s.empty()) {
      return InvalidInput(path, "story '" + st.id + "' has no segments");
    }
    std::set<double> starts(st.segment_starts_s.begin(), st.segment_starts_s.end());
    if (starts.size() != st.segment_starts_s.size()) {
      return InvalidInput(path, "story '" + st.id + "' lists a segment start twice");
    }
    items += st.segment_starts_s.size();
  }
  if (!(spec.segment_duration_s > 0)) {
    return InvalidInput(path, "segment_duration_s must be positive");
  }
  if (!(spec.fps > 0)) return InvalidInput(path, "fps must be positive");
  if (spec.width_px < 2 || spec.height_px < 2 || spec.width_px % 2 != 0 ||
      spec.height_px % 2 != 0 || spec.width_px > 8192 || spec.height_px > 8192) {
    return InvalidInput(path,
                        "width_px and height_px must be even numbers of pixels (2..8192), not " +
                            std::to_string(spec.width_px) + "x" + std::to_string(spec.height_px),
                        "H.264 in yuv420p needs even sizes; e.g. 640 x 720");
  }
  if (!spec.scene.empty()) {
    if (Status sc = CheckReadableFile(spec.scene); !sc.ok()) {
      return NotFound(path, "scene file " + spec.scene.string() + " is missing or unreadable",
                      "fix \"scene\" (relative paths start at the study file's folder) or "
                      "remove it for the shipped scene");
    }
  }
  if (spec.participants < 1) {
    return InvalidInput(path, "\"participants\" must be at least 1",
                        "give the number of participants to plan for");
  }
  const int n = spec.comparisons_per_participant;
  if (n < 1) return InvalidInput(path, "comparisons_per_participant must be at least 1");
  // Before a plan is made: its size (docs/reliability.md lists the caps).
  HW_RETURN_IF_ERROR(CheckCap(path, "\"participants\"", spec.participants, limits::kMaxParticipants,
                              "split the study into several plans"));
  HW_RETURN_IF_ERROR(
      CheckCap(path, "\"comparisons_per_participant\"", n, limits::kMaxComparisonsPerParticipant));
  HW_RETURN_IF_ERROR(
      CheckCap(path, "the plan's trials (participants x (comparisons + attention checks))",
               int64_t{spec.participants} * (int64_t{n} + std::max(0, spec.attention_checks)),
               limits::kMaxPlanTrials, "split the study into several plans"));
  const size_t m = spec.systems.size();
  const size_t conditions = m * (m - 1);
  if (static_cast<size_t>(n) > items * conditions) {
    return InvalidInput(path,
                        "impossible balance: " + std::to_string(n) +
                            " comparisons per participant but only " +
                            std::to_string(items * conditions) +
                            " distinct (segment, ordered pairing) stimuli exist",
                        "add stories or segments, or lower comparisons_per_participant");
  }
  if (!spec.allow_repeat_segments && static_cast<size_t>(n) > items) {
    return InvalidInput(path,
                        "impossible balance: " + std::to_string(n) +
                            " comparisons per participant but only " + std::to_string(items) +
                            " distinct segments, so someone would see a segment twice",
                        "add stories or segments, lower comparisons_per_participant, or set "
                        "\"allow_repeat_segments\": true");
  }
  if (spec.attention_checks < 0 || spec.attention_checks > n) {
    return InvalidInput(path, "attention_checks must be between 0 and the number of comparisons");
  }
  if (spec.design == Design::kPaper) {
    if (m != 3) {
      return InvalidInput(
          path, "design \"paper\" compares exactly three systems, found " + std::to_string(m),
          "use \"design\": \"all_pairs\" for other numbers of systems");
    }
    if (n % 3 != 1) {
      return InvalidInput(path,
                          "impossible balance: design \"paper\" needs 3k+1 comparisons per "
                          "participant (one pairing k+1 times, the other two k times), got " +
                              std::to_string(n),
                          "use 4, 7, 10 (the paper's), 13, ... comparisons");
    }
    if (spec.paper_extra_pair.size() != 2 || spec.paper_extra_pair[0] == spec.paper_extra_pair[1] ||
        !ids.count(spec.paper_extra_pair[0]) || !ids.count(spec.paper_extra_pair[1])) {
      return InvalidInput(path, "paper_extra_pair must name two different systems of the study",
                          "e.g. \"paper_extra_pair\": [\"natural\", \"template\"]");
    }
    if (spec.participants % 2 != 0) {
      if (spec.strict_balance) {
        return InvalidInput(path,
                            "impossible balance: design \"paper\" balances sides over pairs of "
                            "participants, but " +
                                std::to_string(spec.participants) + " is odd",
                            "use an even number of participants or set \"strict_balance\": false");
      }
    }
  } else {
    const size_t total = static_cast<size_t>(spec.participants) * static_cast<size_t>(n);
    if (total % conditions != 0 && spec.strict_balance) {
      const size_t step = conditions / std::gcd(conditions, static_cast<size_t>(n));
      return InvalidInput(path,
                          "impossible balance: " + std::to_string(total) +
                              " comparisons in all cannot show each of the " +
                              std::to_string(conditions) + " ordered pairings equally often",
                          "use a multiple of " + std::to_string(step) +
                              " participants or set \"strict_balance\": false");
    }
  }
  return Status::Ok();
}

Result<StudySpec> ParseStudySpec(std::string_view json_text, const std::string& path,
                                 const fs::path& base_dir) {
  json j;
  try {
    j = json::parse(json_text.begin(), json_text.end());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for 1e999
    return InvalidInput(path, std::string("not valid JSON: ") + e.what());
  }
  HW_RETURN_IF_ERROR(CheckKeys(j,
                               {"name",
                                "seed",
                                "design",
                                "layout",
                                "systems",
                                "stories",
                                "segment_duration_s",
                                "participants",
                                "comparisons_per_participant",
                                "attention_checks",
                                "allow_equal",
                                "allow_repeat_segments",
                                "strict_balance",
                                "paper_extra_pair",
                                "max_failed_attention_checks",
                                "question",
                                "fps",
                                "width_px",
                                "height_px",
                                "scene",
                                "pad",
                                "motion_read",
                                "match_motion_level",
                                "comment"},
                               path, "the study"));
  StudySpec s;
  const std::string w = "study";
  if (j.contains("name")) {
    HW_ASSIGN_OR_RETURN(s.name, GetString(j, "name", path, w));
  }
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) {
      return InvalidInput(path, "seed must be a non-negative integer, not " + j["seed"].dump());
    }
    s.seed = j["seed"].get<uint64_t>();
  }
  if (j.contains("design")) {
    HW_ASSIGN_OR_RETURN(const std::string d, GetString(j, "design", path, w));
    if (d == "paper") {
      s.design = Design::kPaper;
    } else if (d == "all_pairs") {
      s.design = Design::kAllPairs;
    } else {
      return InvalidInput(path, "unknown design '" + d + "'", "use \"paper\" or \"all_pairs\"");
    }
  }
  if (j.contains("layout")) {
    HW_ASSIGN_OR_RETURN(const std::string l, GetString(j, "layout", path, w));
    if (l == "separate") {
      s.layout = Layout::kSeparate;
    } else if (l == "side_by_side") {
      s.layout = Layout::kSideBySide;
    } else {
      return InvalidInput(path, "unknown layout '" + l + "'",
                          "use \"separate\" or \"side_by_side\"");
    }
  }
  if (j.contains("segment_duration_s")) {
    HW_ASSIGN_OR_RETURN(s.segment_duration_s, GetNumber(j, "segment_duration_s", path, w));
    if (!(s.segment_duration_s > 0)) return InvalidInput(path, "segment_duration_s must be > 0");
  }
  if (j.contains("fps")) {
    HW_ASSIGN_OR_RETURN(s.fps, GetNumber(j, "fps", path, w));
  }
  if (j.contains("width_px")) {
    HW_ASSIGN_OR_RETURN(s.width_px, GetInt(j, "width_px", path, w));
  }
  if (j.contains("height_px")) {
    HW_ASSIGN_OR_RETURN(s.height_px, GetInt(j, "height_px", path, w));
  }
  if (j.contains("scene")) {
    HW_ASSIGN_OR_RETURN(const std::string scene, GetString(j, "scene", path, w));
    s.scene = Resolve(base_dir, scene);
  }
  if (j.contains("pad")) {
    HW_ASSIGN_OR_RETURN(s.pad, GetBool(j, "pad", path, w));
  }
  if (j.contains("motion_read")) {
    HW_ASSIGN_OR_RETURN(s.motion_read, GetMotionRead(j["motion_read"], path));
  }
  if (j.contains("match_motion_level")) {
    HW_ASSIGN_OR_RETURN(s.match_motion_level,
                        GetMotionLevelMatching(j["match_motion_level"], path));
  }
  if (!j.contains("participants")) {
    return InvalidInput(path, "the study has no \"participants\"",
                        "give the number of participants to plan for");
  }
  HW_ASSIGN_OR_RETURN(s.participants, GetInt(j, "participants", path, w));
  if (j.contains("comparisons_per_participant")) {
    HW_ASSIGN_OR_RETURN(s.comparisons_per_participant,
                        GetInt(j, "comparisons_per_participant", path, w));
  }
  if (j.contains("attention_checks")) {
    HW_ASSIGN_OR_RETURN(s.attention_checks, GetInt(j, "attention_checks", path, w));
  }
  if (j.contains("max_failed_attention_checks")) {
    HW_ASSIGN_OR_RETURN(s.max_failed_attention_checks,
                        GetInt(j, "max_failed_attention_checks", path, w));
  }
  if (j.contains("allow_equal")) {
    HW_ASSIGN_OR_RETURN(s.allow_equal, GetBool(j, "allow_equal", path, w));
  }
  if (j.contains("allow_repeat_segments")) {
    HW_ASSIGN_OR_RETURN(s.allow_repeat_segments, GetBool(j, "allow_repeat_segments", path, w));
  }
  if (j.contains("strict_balance")) {
    HW_ASSIGN_OR_RETURN(s.strict_balance, GetBool(j, "strict_balance", path, w));
  }
  if (j.contains("question")) {
    HW_ASSIGN_OR_RETURN(s.question, GetString(j, "question", path, w));
  }
  if (!j.contains("systems") || !j["systems"].is_array()) {
    return InvalidInput(path, "the study needs a \"systems\" array");
  }
  for (size_t i = 0; i < j["systems"].size(); ++i) {
    HW_ASSIGN_OR_RETURN(SystemSpec sys,
                        ParseSystem(j["systems"][i], path, "systems[" + std::to_string(i) + "]"));
    if (!sys.model.empty()) sys.model = Resolve(base_dir, sys.model.string());
    s.systems.push_back(std::move(sys));
  }
  if (!j.contains("stories") || !j["stories"].is_array()) {
    return InvalidInput(path, "the study needs a \"stories\" array");
  }
  for (size_t i = 0; i < j["stories"].size(); ++i) {
    HW_ASSIGN_OR_RETURN(StorySpec st,
                        ParseStory(j["stories"][i], path, base_dir,
                                   "stories[" + std::to_string(i) + "]", s.segment_duration_s));
    s.stories.push_back(std::move(st));
  }
  if (j.contains("paper_extra_pair")) {
    const auto& p = j["paper_extra_pair"];
    if (!p.is_array()) return InvalidInput(path, "paper_extra_pair must be an array of two ids");
    for (const auto& v : p) {
      if (!v.is_string()) return InvalidInput(path, "paper_extra_pair must hold system ids");
      s.paper_extra_pair.push_back(v.get<std::string>());
    }
  } else if (s.systems.size() >= 2) {
    s.paper_extra_pair = {s.systems[0].id, s.systems[1].id};
  }
  if (s.match_motion_level.enabled && s.match_motion_level.reference.empty()) {
    for (const SystemSpec& sys : s.systems) {
      if (sys.source == SystemSource::kNatural) {
        s.match_motion_level.reference = sys.id;
        break;
      }
    }
    if (s.match_motion_level.reference.empty()) {
      return InvalidInput(path,
                          "match_motion_level: true scales to the natural motion, but the study "
                          "has no natural system",
                          "add {\"id\": \"natural\", \"source\": \"mocap\"} or name a reference: "
                          "\"match_motion_level\": {\"reference\": \"<system id>\"}");
    }
  }
  HW_RETURN_IF_ERROR(ValidateStudySpec(s, path));
  return s;
}

Result<StudySpec> LoadStudySpec(const fs::path& path) {
  HW_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  fs::path base = path.parent_path();
  if (base.empty()) base = ".";
  return ParseStudySpec(text, path.string(), fs::absolute(base).lexically_normal());
}

}  // namespace headwarp::study
