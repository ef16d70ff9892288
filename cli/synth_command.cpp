// headwarp synth IN.wav --model M --seed S -o curve.csv|curve.bvh: speech -> features ->
// head rotation curve (100 Hz, radians; CSV time_s,rx,ry,rz as convert-motion writes, or BVH).
// --system template (default) runs the template-warping model (synth/model); the frame-wise
// baseline plugs in as --system framewise. --speed-scale and --amplitude-scale set the
// template model's motion level through its distributions (model::ScaleMotionLevel); the
// curve's record OUT.json names the model (SHA-256), seed, scales and every edit of the model
// (adaptation, scaling).
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/file_util.h"
#include "core/rotation.h"
#include "synth/features/extract.h"
#include "synth/model/adapt.h"
#include "synth/model/template_model.h"
#include "synth/motion/motion_io.h"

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
  if (a.system != "template" && a.system != "framewise") {
    return InvalidInput("", "--system '" + a.system + "' is not available",
                        "use --system template or --system framewise");
  }
  if (a.start_pose_deg.size() != 3) {
    return InvalidInput("", "--start-pose-deg needs three values: pitch,yaw,roll");
  }
  if (a.system == "framewise") {
    const Eigen::Vector3d start(DegToRad(a.start_pose_deg[0]), DegToRad(a.start_pose_deg[1]),
                                DegToRad(a.start_pose_deg[2]));
    return RunSynthFramewise(a.input, a.model, a.output, start);
  }
  HW_ASSIGN_OR_RETURN(const model::TemplateModel loaded, model::TemplateModel::Load(a.model));
  HW_ASSIGN_OR_RETURN(const model::TemplateModel m,
                      model::ScaleMotionLevel(loaded, a.speed_scale, a.amplitude_scale));
  features::FeatureOptions fo;
  HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(m.options().feature_tracker));
  HW_ASSIGN_OR_RETURN(const features::FeatureTrack track, features::ExtractFromFile(a.input, fo));
  if (track.size() == 0) {
    return InvalidInput(a.input, "is too short to synthesise (no 10 ms feature frame)");
  }
  model::SynthesisOptions so;
  so.seed = a.seed;
  for (int i = 0; i < 3; ++i) so.start_pose_rad[i] = DegToRad(a.start_pose_deg[i]);
  so.state_selection =
      a.most_likely ? model::StateSelection::kMostLikely : model::StateSelection::kSample;
  const auto t0 = std::chrono::steady_clock::now();
  HW_ASSIGN_OR_RETURN(const RotationCurve curve, m.Synthesize(track, so));
  const auto t1 = std::chrono::steady_clock::now();
  HW_RETURN_IF_ERROR(motion::WriteMotion(a.output, curve));
  HW_ASSIGN_OR_RETURN(const std::string model_sha256, Sha256File(a.model));
  HW_RETURN_IF_ERROR(
      model::WriteSynthesisRecord(a.output + ".json", m, a.model, model_sha256, a.input, so));
  std::fprintf(stderr, "%s: %lld frames at %g Hz (%.2f s) synthesised in %.3f s -> %s\n",
               a.input.c_str(), static_cast<long long>(curve.size()), curve.rate_hz,
               curve.duration_s(), std::chrono::duration<double>(t1 - t0).count(),
               a.output.c_str());
  return Status::Ok();
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "synth", "Synthesise head motion for speech (CSV time_s,rx,ry,rz radians, or BVH)");
  static SynthArgs args;
  cmd->add_option("IN", args.input, "Speech audio (any format FFmpeg decodes)")->required();
  cmd->add_option("--model", args.model, "Model file (headwarp train; models/default.json)")
      ->required();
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
