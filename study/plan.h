// Stimulus plans: from a checked StudySpec to the videos to render, each participant's pages
// and the hidden key.
//
//   StudySpec --MakePlan--> StudyPlan{jobs, participants[trials]} --WritePlan--> PLAN_DIR/
//
// Stages of MakePlan, in order:
//  1. Items: every (story, segment), interleaved by story (s1a s2a s3a s1b ...), so a run of
//     consecutive items visits different stories.
//  2. Conditions per participant: the ordered (left, right) pairings the design asks for
//     (design "paper": the 3k+1 pairings with sides balanced over each pair of participants;
//     "all_pairs": a window of a cyclic sequence of all ordered pairings).
//  3. Items for conditions: participant p's trial j takes global index g = p*N + j; item
//     g mod I (distinct within a participant when N <= I) — a cyclic Latin square.
//  4. Attention checks (attn_check_<n>, HEMVIP's naming) inserted, then the page order
//     shuffled per participant from DeriveSeed(study seed, "order/<participant>").
//  5. Jobs: one per distinct video (layout "separate": per segment × system; "side_by_side":
//     per segment × ordered pairing), named by opaque ids (a keyed hash of the content, so the
//     system cannot be read from a file name or URL). Each job carries everything that renders
//     it, resolved when the plan is made: each side's source, model file (the shipped default
//     when the study names none) and motion file (natural: the story's mocap; files: the
//     story's file of that system) with their SHA-256, the scene with its SHA-256, the size.
//
// PLAN_DIR after WritePlan:
//   plan.json                 the study, the systems and every render job
//   key.json, key.csv         HIDDEN: trial id -> participant, page, story, segment, systems
//   participants/<P>.csv      participant-facing page order (opaque ids only)
//   page/index.html ...       the test page (works from file://; docs/study.md)
//   hemvip/<P>.json           the same pages as a HEMVIP config
//   render_array.sbatch       a Slurm job array running `headwarp stimuli render --job K` with
//                             the absolute path of the headwarp that made the plan
//   videos/                   where `stimuli render` writes <job id>.mp4
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/status.h"
#include "study/study_spec.h"

namespace headwarp::study {

// Motion-level matching of one video (StudySpec::match_motion_level): the reference system's
// curve on the segment is computed as its own video computes it (same seed), and each
// scaled side's curve is scaled to its level. Empty `reference`: nothing is scaled (matching
// off, or no side of this video is scaled), and the job is exactly the job without matching.
struct JobLevelMatch {
  std::string reference;  // system id
  std::string source;     // the reference's source (SourceName)
  std::filesystem::path model, motion;
  std::string model_sha256, motion_sha256;
  bool left = false, right = false;  // which sides are scaled
};

// One video to render. Independent of every other job and idempotent: rendering it twice
// gives the same file (the seed fixes the synthesis), so a re-run may skip a finished output.
struct StimulusJob {
  std::string id;                    // opaque, also the file stem: "v3f9c0a1b2d"
  std::string story_id;              // researcher-side only (plan.json), never on the page
  std::filesystem::path audio_path;  // the story's audio
  std::filesystem::path mocap_path;  // the story's motion capture; empty when none
  double start_s = 0;                // segment start in the story
  double duration_s = 60;            // segment length
  std::string left_system;           // system id (StudyPlan::spec.systems)
  std::string right_system;          // empty: a single-system video (layout "separate")
  // How each side renders (from the system): its source (SourceName: "natural", "template",
  // "framewise", "files"), its model file (synthesising sources) and its motion file (natural:
  // the story's mocap; files: the story's file of that system), absolute, with their SHA-256
  // at plan time. The right_* fields are empty for single-system videos.
  std::string left_source, right_source;
  std::filesystem::path left_model, right_model;
  std::string left_model_sha256, right_model_sha256;
  std::filesystem::path left_motion, right_motion;
  std::string left_motion_sha256, right_motion_sha256;
  std::filesystem::path scene;  // absolute
  std::string scene_sha256;
  int width_px = 640;  // one head
  int height_px = 720;
  bool pad = false;                                // hold the last pose of motion that ends early
  std::map<std::string, std::string> motion_read;  // StudySpec::motion_read
  JobLevelMatch level_match;
  std::string overlay_text;           // attention checks: text to burn into the video
  std::filesystem::path output_path;  // PLAN_DIR/videos/<id>.mp4 once loaded
  uint64_t seed = 0;                  // synthesis seed: same for every video of one segment
  double fps = 25;
  int threads = 1;  // threads this job may use; set by the worker pool (RunStimulusJobs)
};

struct Trial {
  std::string trial_id;  // opaque "t..." id, the only id the page and answers carry
  std::string participant;
  int position = 0;  // page number, 0-based, in the participant's (shuffled) order
  std::string story_id;
  int segment_index = 0;  // index into the story's segments
  double start_s = 0;
  double duration_s = 0;
  std::string left_system;
  std::string right_system;
  std::string left_video;  // file names under videos/ ("separate")
  std::string right_video;
  std::string video;            // the composite ("side_by_side")
  std::string attention_check;  // "attn_check_<n>" or empty
  std::string expected_answer;  // "left" / "right" for attention checks
};

struct ParticipantPlan {
  std::string id;             // "P01" ...
  std::vector<Trial> trials;  // in page order
};

struct StudyPlan {
  StudySpec spec;
  std::vector<StimulusJob> jobs;  // sorted by id; job K is jobs[K]
  std::vector<ParticipantPlan> participants;
};

// Builds the plan. The spec must have passed ValidateStudySpec (LoadStudySpec does it);
// with strict_balance false, imperfect balance gives a warning.
Result<StudyPlan> MakePlan(const StudySpec& spec);

// Writes every output listed above into `dir` (created), each file atomically. Refuses a
// folder holding a different plan.json unless `overwrite`.
Status WritePlan(const StudyPlan& plan, const std::filesystem::path& dir, bool overwrite = false);

// The jobs of a written plan, output paths resolved under `plan_dir`, in job order.
Result<std::vector<StimulusJob>> LoadJobs(const std::filesystem::path& plan_dir);

// The hidden key of a plan: what analysis needs to decode answers.
struct StudyKey {
  std::string study;
  std::vector<SystemSpec> systems;  // in study order (key.csv: order of first appearance)
  std::vector<Trial> trials;        // all trials of all participants
  bool allow_equal = true;          // key.csv does not record it: "equal" is then accepted
  int max_failed_attention_checks = 0;
};
// Reads key.json or key.csv (by extension).
Result<StudyKey> ReadKey(const std::filesystem::path& path);

// Texts WritePlan writes, for tests and for tools that want one piece.
std::string KeyCsv(const StudyPlan& plan);
std::string KeyJson(const StudyPlan& plan);
std::string PlanJson(const StudyPlan& plan);
std::string PageDataJs(const StudyPlan& plan);
std::string HemvipConfigJson(const StudyPlan& plan, const ParticipantPlan& participant);

// The Slurm array script. `headwarp` is the absolute path of the executable that renders
// (the one making the plan; $HEADWARP overrides it when the script runs). At most
// `max_array_size` array tasks (Slurm's MaxArraySize caps the task index at
// max_array_size - 1): with more jobs, task T renders jobs T, T + n, T + 2n, ... for n tasks.
struct SlurmScriptOptions {
  std::filesystem::path headwarp;
  int max_array_size = 1001;  // Slurm's default
  int cpus_per_task = 2;      // each task's renderer threads
};
// PLAN_DIR stands for the plan folder, filled in by WritePlan.
std::string SlurmArrayScript(const StudyPlan& plan, const SlurmScriptOptions& options);
std::string SlurmArrayScript(const StudyPlan& plan);
Status WritePlan(const StudyPlan& plan, const std::filesystem::path& dir,
                 const SlurmScriptOptions& slurm, bool overwrite);

}  // namespace headwarp::study
