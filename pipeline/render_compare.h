// render-compare: the study's stimuli from one story (paper §3.3). Everything joins here:
//
//   story audio --AudioReader (original rate) -> Resampler (16 kHz)--> features::Extract
//     (100 Hz track; Extract consumes the 16 kHz story, so it is freed before rendering)
//     -> one RotationCurve per system over the whole story, each computed once: template
//        model and frame-wise baseline through pipeline::Synthesizer (synthesis.h), natural
//        motion from --mocap, `files` systems from their motion files (--motion NAME=FILE)
//     -> segments: the first `segment_s` from `start_s` and every later FULL one, cut at the
//        same sample-exact boundaries for every system
//     -> per segment and video frame j (t = start + j / fps, poses by slerp): each needed
//        system rendered ONCE (render::Renderer) and fed to every file that shows it: one
//        single-head MP4 per system and side-by-side MP4s for every pairing in both left/right
//        orders (media::Mp4Writer encodes on its own thread while the next frame renders)
//     -> curves/<system>.csv (100 Hz, the segment re-timed to 0) and manifest.json.
// Each segment's original audio is read from a second AudioReader as its turn comes
// (segments are consecutive), so the story's waveform is never held whole.
//
// Memory is flat in the story length (frames stream from curve to encoder) apart from the
// features' pass over the 16 kHz story and the 100 Hz tracks and curves. Outputs are
// atomic (`.part`, rename when complete): existing files are kept unless `force`, so a
// re-run after an interruption completes what is missing; a manifest made with other
// settings is an error rather than a silent mix. Everything that can be checked before
// rendering (audio, scene, models, mocap length, output folder) is checked first.
//
//   RenderCompareOptions o;  o.story = "story.wav";
//   HW_ASSIGN_OR_RETURN(RenderCompareReport r, RenderCompare(o));
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "core/system.h"
#include "synth/motion/motion_io.h"

namespace headwarp::pipeline {

// Built-in systems by name: "template,framewise" -> systems, in order, no duplicates.
Result<std::vector<System>> ParseSystemList(std::string_view comma_separated);
// "NAME=FILE" (render-compare --motion): a `files` system named NAME, its curve read from FILE.
Result<System> ParseMotionSystem(std::string_view name_equals_file);

struct RenderCompareOptions {
  std::filesystem::path story;  // audio, any format FFmpeg decodes
  std::filesystem::path mocap;  // natural motion aligned with the audio; empty: none
  // Built-in systems and `files` systems (whose `motion` is read like --mocap), in order;
  // names unique. Template / framewise systems without a model use `model` / `baseline_model`.
  std::vector<System> systems{BuiltinSystem(SystemSource::kTemplate),
                              BuiltinSystem(SystemSource::kFramewise)};
  // How --mocap and the files systems' motion files are read (format, joints, axes, ...,
  // as convert-motion); the rate is always the 100 Hz clock.
  motion::MotionReadOptions motion_read;
  double segment_s = 60.0;
  double start_s = 0.0;
  std::filesystem::path out_dir;  // empty: out/<story file stem>
  uint64_t seed = 1;
  // Empty: the shipped defaults under ResourceRoot() (core/resources.h).
  std::filesystem::path scene;           // empty: scenes/default.json
  std::filesystem::path model;           // empty: models/default.json
  std::filesystem::path baseline_model;  // empty: models/framewise.json
  double fps = 25.0;
  int width_px = 640;  // one head; side-by-side files are twice as wide
  int height_px = 720;
  bool labels = false;  // burn the system name into each head (the test is blind by default)
  bool force = false;   // re-make files that exist
  // Hold the last pose when the mocap or a files system's motion ends before a segment;
  // without it, motion that does not cover the segments is an error before anything is written.
  bool pad = false;
  int threads = 0;  // renderer threads; 0 = all cores
  int crf = 18;     // H.264 quality of the stimuli
  // libx264 preset. superfast: a quarter less encoder CPU than veryfast at the same CRF, at
  // about three times the bitrate (a one-minute pair ~5 MB) and no lower fidelity (SSIM to
  // the rendered frames 0.9992 vs 0.9988; docs/render_compare.md).
  std::string x264_preset = "superfast";
  // libx264 threads of each video. Fixed (never "auto") so that the encoded bytes are the
  // same on every machine; the files are encoded in parallel already, and one thread each
  // costs the least CPU (measured in docs/render_compare.md).
  int x264_threads = 1;
  // Single-system MP4s and side-by-side MP4s to make (a study plan may want only pairs).
  bool make_single = true;
  bool make_pairs = true;
};

struct SegmentPlan {
  int index = 0;
  double start_s = 0;
  double duration_s = 0;     // num_samples / sample rate
  int64_t first_sample = 0;  // in the story's original audio
  int64_t num_samples = 0;
  int64_t num_frames = 0;  // ceil(duration_s * fps)
  std::string name;        // "segment_000"
};

// The first segment from start_s (shortened when the story ends sooner) and every later
// full one, on sample-exact boundaries round((start_s + k * segment_s) * rate).
std::vector<SegmentPlan> PlanSegments(int64_t total_samples, double sample_rate_hz, double start_s,
                                      double segment_s, double fps);

struct OutputFile {
  std::string path;                  // relative to out_dir
  std::string kind;                  // "single", "side_by_side", "curve", "manifest"
  std::vector<std::string> systems;  // left first for side_by_side
  bool made = false;                 // false: it existed and was kept
};

struct RenderCompareReport {
  std::filesystem::path out_dir;
  std::vector<SegmentPlan> segments;
  std::vector<OutputFile> files;
  double audio_duration_s = 0;
  int64_t frames_rendered = 0;  // per system
  // Wall seconds by stage.
  // render: every system's frame rendered and converted to yuv420p.
  double decode_s = 0, features_s = 0, synthesis_s = 0, render_s = 0, encode_wait_s = 0,
         total_s = 0;
};

// Ask a running RenderCompare to stop at the next frame (signal-safe: sets a flag). The
// files being written are removed; finished files stay.
void RequestCancel();
bool CancelRequested();

Result<RenderCompareReport> RenderCompare(const RenderCompareOptions& options);

// One video of a study plan: the segment [start_s, start_s + duration_s) of `story`, either
// a single system or two side by side (left first), written to `output`. Everything is given
// explicitly (a plan resolves the models and the scene when it is made).
struct StimulusRequest {
  std::filesystem::path story;
  std::filesystem::path mocap;  // the story's motion capture, for a natural system
  double start_s = 0;
  double duration_s = 60;
  std::vector<System> systems;  // 1 or 2; template / framewise with their model (empty: default)
  std::filesystem::path scene;  // empty: scenes/default.json
  std::string overlay_text;     // burnt in (attention checks); empty: none
  std::filesystem::path output;
  uint64_t seed = 1;
  double fps = 25;
  int width_px = 640;  // one head
  int height_px = 720;
  bool pad = false;  // hold the last pose of motion that ends before the segment does
  motion::MotionReadOptions motion_read;  // how the mocap and files systems' motion is read
  int threads = 0;
  // Motion-level matching (docs/study.md): when `level_reference` is set, the curve of every
  // systems[i] with match_level[i] is cut to the segment and scaled to the level of the
  // reference's curve on the segment (computed as the reference's own video computes it:
  // same seed, same story) before rendering (motion::MatchMotionLevel). `level_record`, when
  // set, is a folder that receives level.json (both levels, the factor and the outcome per
  // scaled system) and curves/<system>.csv (each curve of the segment as rendered, 100 Hz,
  // re-timed to 0; the reference as curves/reference.csv).
  std::optional<System> level_reference;
  std::vector<bool> match_level;
  std::filesystem::path level_record;
};
// What RenderStimulus's files depend on besides the request: the encoder settings, as one
// line for a job fingerprint ("headwarp-renderer|crf=18|preset=superfast|x264_threads=1").
std::string StimulusRendererId();
Status RenderStimulus(const StimulusRequest& request);

}  // namespace headwarp::pipeline
