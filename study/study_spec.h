// The study file: what a researcher writes to describe a subjective A/B test.
//
// A study file (JSON) lists the systems to compare, the stories (audio, optional motion
// capture, which segments to use), the design and its size. LoadStudySpec reads and checks it
// completely before anything is planned or rendered: unknown or misspelled keys, missing story
// files, duplicate ids and designs that cannot be balanced are errors naming the file, the key
// and the fix. Relative paths are resolved against the study file's folder.
//
//   {
//     "name": "braude2013", "seed": 7, "design": "paper",
//     "participants": 14, "comparisons_per_participant": 10, "segment_duration_s": 60,
//     "systems": [{"id": "natural", "source": "natural"}, {"id": "template"}, {"id": "framewise"},
//                 {"id": "mysys", "source": "files"}],
//     "paper_extra_pair": ["natural", "template"],
//     "stories": [{"id": "s01", "audio": "s01.wav", "mocap": "s01.bvh", "duration_s": 600,
//                  "motion": {"mysys": "s01_mysys.bvh"}}]
//   }
//
// Designs (docs/study.md has the reasoning):
//  - "paper" (§3.3 of the paper): three systems; each participant makes 3k+1 comparisons, the
//    `paper_extra_pair` once more than each of the other two pairings (k = 3: 4 + 3 + 3 = 10);
//    both orders of every pairing and every system's sides balanced over pairs of participants.
// (That example has four systems, so it would need "all_pairs".)
//  - "all_pairs": every pairing of two systems in both orders, assigned to segments by a
//    cyclic Latin square so that each participant sees each story once where possible.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/system.h"

namespace headwarp::study {

enum class Design { kPaper, kAllPairs };
std::string_view DesignName(Design d);

// How the videos are cut: `kSeparate` renders one video per (segment, system) and the page
// plays two of them side by side (HEMVIP does the same); `kSideBySide` renders one composite
// video per trial (left and right halves), e.g. for labs that show a single file.
enum class Layout { kSeparate, kSideBySide };
std::string_view LayoutName(Layout l);

struct SystemSpec {
  std::string id;     // [A-Za-z0-9_-]+, unique; never shown to participants
  std::string label;  // for figures and tables (default: id)
  // natural (the study file may say "mocap"), template, framewise or files (core/system.h).
  SystemSource source = SystemSource::kTemplate;
  // Model file of a synthesising system (absolute after loading; empty in the study file: the
  // shipped default for the source, resolved by MakePlan). Checked when the study is loaded:
  // readable, JSON, and a model of the source's kind.
  std::filesystem::path model;
  std::string model_sha256;  // of `model`, filled by MakePlan
};

// "match_motion_level" (docs/study.md, "Matching the motion level"): every synthetic system's
// curve is scaled, per segment, to the motion level of a reference system's curve on that
// segment (synth/motion/motion_level.h), so a study asks how the head moves, not how much.
struct MotionLevelMatching {
  bool enabled = false;
  // The reference system's id; the file's `true` names the study's first natural system.
  std::string reference;
  // Scale `files` systems too (false: other labs' motion is shown as submitted).
  bool scale_files = false;
};

struct StorySpec {
  std::string id;
  std::filesystem::path audio;  // absolute after loading
  std::filesystem::path mocap;  // absolute after loading; empty when none
  // The motion file of every `files` system for this story: system id -> file (absolute).
  std::map<std::string, std::filesystem::path> motion;
  // Start times of the segments to use, seconds. From "segments_s", or cut from "duration_s"
  // into floor(duration_s / segment_duration_s) consecutive segments.
  std::vector<double> segment_starts_s;
};

struct StudySpec {
  std::string name = "study";
  uint64_t seed = 1;
  Design design = Design::kPaper;
  Layout layout = Layout::kSeparate;
  std::vector<SystemSpec> systems;
  std::vector<StorySpec> stories;
  double segment_duration_s = 60.0;
  int participants = 0;
  int comparisons_per_participant = 10;
  int attention_checks = 0;            // per participant, named attn_check_<n> in the key
  bool allow_equal = false;            // offer "they are equal" on the page
  bool allow_repeat_segments = false;  // may a participant see one segment twice?
  // When true (default), a design whose counts cannot balance exactly is an error; when
  // false it is planned as evenly as possible with a warning.
  bool strict_balance = true;
  std::vector<std::string> paper_extra_pair;  // design "paper": the pairing shown once more
  int max_failed_attention_checks = 0;        // analysis: more failures exclude a participant
  std::string question = "In which video does the head motion look more natural?";
  double fps = 25.0;   // passed to the renderer
  int width_px = 640;  // one head's video (even); side-by-side videos are twice as wide
  int height_px = 720;
  // Scene of every video (absolute after loading; empty in the file: the shipped default,
  // resolved by MakePlan).
  std::filesystem::path scene;
  std::string scene_sha256;  // filled by MakePlan
  // Hold the last pose of motion (mocap or files) that ends before a segment does; without
  // it such motion is an error when the plan is made.
  bool pad = false;
  // How motion files (mocap and files systems) are imported: motion-import option names ->
  // values as text (synth/motion/read_options.h); empty: the importer's defaults.
  std::map<std::string, std::string> motion_read;
  MotionLevelMatching match_motion_level;
};

// Is system `sys` scaled to the reference under `m`? Template and framewise systems always,
// files systems when `scale_files`, natural systems never; the reference itself never.
bool ScalesMotionLevel(const MotionLevelMatching& m, const SystemSpec& sys);

// Parses and validates a study file's text. `path` is used in messages; relative paths in the
// file are resolved against `base_dir`. Story files must exist.
Result<StudySpec> ParseStudySpec(std::string_view json_text, const std::string& path,
                                 const std::filesystem::path& base_dir);
Result<StudySpec> LoadStudySpec(const std::filesystem::path& path);

// The checks ParseStudySpec runs after parsing, for specs built in code.
Status ValidateStudySpec(const StudySpec& spec, const std::string& path);

}  // namespace headwarp::study
