// render-compare STORY: the comparison MP4s of a story (pipeline/render_compare.h). Both
// `headwarp render-compare` and the standalone `render-compare` executable use this.
#include <cstdio>
#include <memory>

#include "cli/commands.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "pipeline/render_compare.h"
#include "synth/motion/motion_io.h"

namespace headwarp::cli {
namespace {

struct RenderCompareArgs {
  std::string story, mocap, systems = "template,framewise", out, scene, model, baseline_model;
  std::string size = "640x720";
  double segment_s = 60, start_s = 0, fps = 25;
  uint64_t seed = 1;
  int threads = 0;
  int crf = pipeline::RenderCompareOptions{}.crf;
  std::string x264_preset = pipeline::RenderCompareOptions{}.x264_preset;
  int x264_threads = pipeline::RenderCompareOptions{}.x264_threads;
  std::vector<std::string> motions;  // NAME=FILE
  motion::MotionReadOptions motion_read;
  bool labels = false, force = false, pad = false;
};

Result<std::pair<int, int>> ParseSize(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
    return InvalidInput({}, "--size '" + text + "' is not WIDTHxHEIGHT", "e.g. --size 640x720");
  }
  return std::pair{w, h};
}

Status Run(const RenderCompareArgs& a) {
  pipeline::RenderCompareOptions o;
  o.story = a.story;
  o.mocap = a.mocap;
  HW_ASSIGN_OR_RETURN(o.systems, pipeline::ParseSystemList(a.systems));
  for (const std::string& m : a.motions) {
    HW_ASSIGN_OR_RETURN(System s, pipeline::ParseMotionSystem(m));
    o.systems.push_back(std::move(s));
  }
  o.motion_read = a.motion_read;
  o.segment_s = a.segment_s;
  o.start_s = a.start_s;
  o.out_dir = a.out;
  o.seed = a.seed;
  o.scene = a.scene;
  o.model = a.model;
  o.baseline_model = a.baseline_model;
  o.fps = a.fps;
  HW_ASSIGN_OR_RETURN(auto size, ParseSize(a.size));
  o.width_px = size.first;
  o.height_px = size.second;
  o.labels = a.labels;
  o.force = a.force;
  o.pad = a.pad;
  o.threads = a.threads;
  o.crf = a.crf;
  o.x264_preset = a.x264_preset;
  o.x264_threads = a.x264_threads;

  // SIGINT / SIGTERM stop at the next frame; finished files stay (core/interrupt.h).
  SetInterruptCooperative(true);
  HW_ASSIGN_OR_RETURN(pipeline::RenderCompareReport r, pipeline::RenderCompare(o));
  int made = 0, kept = 0;
  for (const auto& f : r.files) (f.made ? made : kept) += 1;
  char line[512];
  std::snprintf(line, sizeof line,
                "render-compare: %zu segment(s) of %s in %s: %d files written, %d kept; "
                "%.1f s for %.1f s of audio (decode %.1f, features %.1f, synthesis %.1f, "
                "render %.1f, encode wait %.1f)",
                r.segments.size(), o.story.c_str(), r.out_dir.c_str(), made, kept, r.total_s,
                r.audio_duration_s, r.decode_s, r.features_s, r.synthesis_s, r.render_s,
                r.encode_wait_s);
  LogInfo(line);
  return Status::Ok();
}

}  // namespace

void AddRenderCompareOptions(CLI::App& cmd) {
  auto args = std::make_shared<RenderCompareArgs>();
  cmd.add_option("STORY", args->story, "The story's audio (any format FFmpeg reads)")->required();
  cmd.add_option("--mocap", args->mocap,
                 "Natural head motion aligned with the audio (CSV, BVH, SMPL-X npz, markers)");
  cmd.add_option("--systems", args->systems,
                 "Comma-separated built-in systems: template, framewise, natural")
      ->capture_default_str();
  cmd.add_option("--motion", args->motions,
                 "NAME=FILE: one more system whose head motion is read from FILE (any format "
                 "convert-motion reads, with the same options; resampled to 100 Hz); repeatable")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  cmd.add_option("--segment-s", args->segment_s, "Segment length in seconds")
      ->capture_default_str();
  cmd.add_option("--start-s", args->start_s, "Start of the first segment in seconds")
      ->capture_default_str();
  cmd.add_option("--out", args->out, "Output directory (default out/<story name>)");
  cmd.add_option("--seed", args->seed, "Seed of the template model's sampling")
      ->capture_default_str();
  cmd.add_option("--scene", args->scene, "Scene config (default scenes/default.json)");
  cmd.add_option("--model", args->model, "Template model (default models/default.json)");
  cmd.add_option("--baseline-model", args->baseline_model,
                 "Frame-wise model (default models/framewise.json)");
  cmd.add_option("--fps", args->fps, "Video frame rate")->capture_default_str();
  cmd.add_option("--size", args->size, "Size of one head's video, WIDTHxHEIGHT (even)")
      ->capture_default_str();
  cmd.add_option("--crf", args->crf, "H.264 quality (lower is better)")->capture_default_str();
  cmd.add_option("--x264-preset", args->x264_preset,
                 "libx264 preset: faster ones encode sooner but make bigger files")
      ->capture_default_str();
  cmd.add_option("--x264-threads", args->x264_threads,
                 "libx264 threads per video (fixed, so the bytes are the same on every machine)")
      ->check(CLI::Range(1, 16))
      ->capture_default_str();
  cmd.add_option("--threads", args->threads, "Renderer threads (0: all cores)");
  cmd.add_flag("--labels", args->labels, "Burn the system names into the videos (not blind)");
  cmd.add_flag("--force", args->force, "Re-make files that already exist");
  cmd.add_flag("--pad", args->pad,
               "Hold the last pose when --mocap or a --motion file ends before the audio");
  AddMotionReadOptions(cmd, args->motion_read, /*with_rate=*/false);
  cmd.callback([args] { SetAction([args] { return Run(*args); }); });
}

void AddRenderCompareCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "render-compare",
      "Comparison MP4s of a story: one per system and side-by-side pairs in both orders");
  AddRenderCompareOptions(*cmd);
}

}  // namespace headwarp::cli
