// headwarp synth IN.wav [--system template|framewise] [--model M] --seed S -o curve.csv|.bvh:
// speech -> features -> head rotation curve (100 Hz, radians; CSV time_s,rx,ry,rz as
// convert-motion writes, or BVH), through pipeline::SynthesizeFile. Without --model the
// system's shipped model is used (models/default.json or models/framewise.json under the
// resource root, core/resources.h). --speed-scale and --amplitude-scale set the template
// model's motion level through its distributions (model::ScaleMotionLevel); the curve's
// record OUT.json names the model (SHA-256), seed, scales and every edit of the model.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "core/csv.h"
#include "core/rotation.h"
#include "pipeline/synthesis.h"
#include "synth/model/adapt.h"

namespace headwarp::cli {
namespace {

struct SynthArgs {
  std::string input;
  std::string model;
  std::string output;
  std::string system = "template";
  uint64_t seed = 1;
  double amplitude_scale = 1.0;
  double speed_scale = 1.0;
  std::vector<double> start_pose_deg = {0, 0, 0};
  bool most_likely = false;
};

Status RunSynth(const SynthArgs& a) {
  pipeline::SynthesizeFileRequest r;
  const auto source = ParseSource(a.system);
  if (!source.ok() || !SynthesisesFromModel(*source)) {
    return InvalidInput("", "--system '" + a.system + "' is not available",
                        "use --system template or --system framewise");
  }
  for (const auto& [flag, v] : {std::pair{"--speed-scale", a.speed_scale},
                                std::pair{"--amplitude-scale", a.amplitude_scale}}) {
    if (!(v >= model::kMinMotionScale && v <= model::kMaxMotionScale)) {
      return InvalidInput("", std::string(flag) + " is " + FormatDouble(v) +
                                  "; it must be within " + FormatDouble(model::kMinMotionScale) +
                                  " to " + FormatDouble(model::kMaxMotionScale));
    }
  }
  if (a.start_pose_deg.size() != 3) {
    return InvalidInput("", "--start-pose-deg needs three values: pitch,yaw,roll");
  }
  r.source = *source;
  r.audio = a.input;
  r.model = a.model;
  r.output = a.output;
  r.settings.seed = a.seed;
  r.settings.amplitude_scale = a.amplitude_scale;
  r.settings.speed_scale = a.speed_scale;
  r.settings.start_pose_rad = Vec3(DegToRad(a.start_pose_deg[0]), DegToRad(a.start_pose_deg[1]),
                                   DegToRad(a.start_pose_deg[2]));
  r.settings.most_likely_state = a.most_likely;
  HW_ASSIGN_OR_RETURN(const pipeline::SynthesizeFileReport report, pipeline::SynthesizeFile(r));
  std::fprintf(stderr, "%s: %lld frames at %g Hz (%.2f s) synthesised by %s (%s) in %.3f s -> %s\n",
               a.input.c_str(), static_cast<long long>(report.frames), report.rate_hz,
               report.duration_s, a.system.c_str(), report.model_path.c_str(), report.synthesis_s,
               a.output.c_str());
  return Status::Ok();
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "synth", "Synthesise head motion for speech (CSV time_s,rx,ry,rz radians, or BVH)");
  static SynthArgs args;
  cmd->add_option("IN", args.input, "Speech audio (any format FFmpeg decodes)")->required();
  cmd->add_option("--model", args.model,
                  "Model file (headwarp train / train-framewise; default: the system's shipped "
                  "model, models/default.json or models/framewise.json)");
  cmd->add_option("-o,--output", args.output, "Output curve, .csv or .bvh (atomic)")->required();
  cmd->add_option("--seed", args.seed, "Random seed (same seed, same curve)")
      ->capture_default_str();
  cmd->add_option("--system", args.system, "template (the paper's model) or framewise")
      ->capture_default_str();
  cmd->add_option("--amplitude-scale", args.amplitude_scale,
                  "Template amplitudes x SCALE in the model's amplitude distributions (the curve "
                  "stays inside the natural position range; 1 = as trained)")
      ->capture_default_str();
  cmd->add_option("--speed-scale", args.speed_scale,
                  "Template durations / SCALE in the model's duration distributions (faster, "
                  "shorter movements; 1 = as trained)")
      ->capture_default_str();
  cmd->add_option("--start-pose-deg", args.start_pose_deg,
                  "Pose the head starts at and moves around: pitch,yaw,roll in degrees")
      ->delimiter(',')
      ->expected(3);
  cmd->add_flag("--most-likely-state", args.most_likely,
                "Pick the most likely state instead of sampling it (analysis only)");
  cmd->callback([] { SetAction([] { return RunSynth(args); }); });
}

}  // namespace headwarp::cli
