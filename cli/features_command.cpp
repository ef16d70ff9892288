// headwarp features IN -o feats.csv: the 100 Hz speech features (F0, voicing, log-energy and
// its delta, loudness, the smoothed and modelling channels) of any audio file FFmpeg reads,
// as CSV (synth/features/extract.h; docs/features.md). A summary goes to stderr.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/log.h"
#include "synth/features/extract.h"

namespace headwarp::cli {
namespace {

struct FeaturesArgs {
  std::string input;
  std::string output;
  std::string tracker = "default";
  double f0_min_hz = 50.0;
  double f0_max_hz = 500.0;
  int smoothing_frames = 13;
};

Status RunFeatures(const FeaturesArgs& args) {
  features::FeatureOptions options;
  HW_ASSIGN_OR_RETURN(options.tracker, features::ParsePitchTracker(args.tracker));
  options.f0_min_hz = args.f0_min_hz;
  options.f0_max_hz = args.f0_max_hz;
  options.smoothing_frames = args.smoothing_frames;
  HW_ASSIGN_OR_RETURN(const features::FeatureTrack track,
                      features::ExtractFromFile(args.input, options));
  HW_RETURN_IF_ERROR(features::WriteFeatureCsv(args.output, track));
  std::vector<double> voiced_f0;
  for (double f : track.f0_hz) {
    if (f > 0.0) voiced_f0.push_back(f);
  }
  char summary[256];
  std::snprintf(summary, sizeof(summary), "%s: %lld frames (%.2f s), %zu voiced",
                args.output.c_str(), static_cast<long long>(track.size()), track.duration_s(),
                voiced_f0.size());
  std::string text = summary;
  if (!voiced_f0.empty()) {
    std::nth_element(voiced_f0.begin(), voiced_f0.begin() + voiced_f0.size() / 2, voiced_f0.end());
    std::snprintf(summary, sizeof(summary), ", median F0 %.1f Hz", voiced_f0[voiced_f0.size() / 2]);
    text += summary;
  }
  LogInfo(text + " (tracker " + std::string(features::PitchTrackerName(options.tracker)) + ")");
  return Status::Ok();
}

}  // namespace

void AddFeaturesCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "features",
      "Speech features at 100 Hz (F0, voicing, log-energy + delta, loudness, smoothed and "
      "modelling channels) as CSV");
  static FeaturesArgs args;
  cmd->add_option("IN", args.input, "Audio file (any format FFmpeg decodes)")->required();
  cmd->add_option("-o,--output", args.output, "Output CSV (written atomically)")->required();
  CheckFlag(cmd->add_option("--tracker", args.tracker,
                            "F0 tracker: default (NCCF + Viterbi, accurate) or acf (openSMILE "
                            "cPitchACF, the paper's)"),
            [] { return features::ParsePitchTracker(args.tracker).status(); })
      ->capture_default_str();
  // Each flag is checked with the others at their defaults, so the message names the one given.
  const auto f0_range = [] {
    features::FeatureOptions o;
    o.f0_min_hz = args.f0_min_hz;
    o.f0_max_hz = args.f0_max_hz;
    return features::ValidateFeatureOptions(o);
  };
  CheckFlag(cmd->add_option("--f0-min-hz", args.f0_min_hz, "Lowest F0 searched, Hz"), f0_range)
      ->capture_default_str();
  CheckFlag(cmd->add_option("--f0-max-hz", args.f0_max_hz, "Highest F0 searched, Hz"), f0_range)
      ->capture_default_str();
  CheckFlag(cmd->add_option("--smoothing-frames", args.smoothing_frames,
                            "Moving average of the *_smooth channels, frames (odd)"),
            [] {
              features::FeatureOptions o;
              o.smoothing_frames = args.smoothing_frames;
              return features::ValidateFeatureOptions(o);
            })
      ->capture_default_str();
  cmd->callback([] { SetAction([] { return RunFeatures(args); }); });
}

}  // namespace headwarp::cli
