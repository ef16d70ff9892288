// headwarp: speech -> head motion -> video, and the tools around it. main() only parses the
// command line, runs the chosen subcommand and maps its Status to the exit code.
#include "cli/commands.h"
#include "cli/run_app.h"
#include "core/log.h"
#include "core/version.h"

int main(int argc, char** argv) {
  using namespace headwarp::cli;
  CLI::App app{
      "headwarp: template-warping speech-driven head motion synthesis, rendering and "
      "perception-study tools"};
  app.set_version_flag("--version", std::string("headwarp ") + headwarp::kVersion + " (" +
                                        headwarp::kGitRevision + ")");
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "Print warnings and errors only");

  AddAudioInfoCommand(app);
  AddFeaturesCommand(app);
  AddTrainCommand(app);
  AddSynthCommand(app);
  AddEvaluateCommand(app);
  AddAdaptCommand(app);
  AddConvertMotionCommand(app);
  AddAnalyzeMotionCommand(app);
  AddRenderCommand(app);
  AddRenderCompareCommand(app);
  AddStimuliCommand(app);
  AddAnalyzeCommand(app);
  AddTrainFramewiseCommand(app);
  AddEvaluateMotionCommand(app);

  // --quiet takes effect before the command runs (CLI11 parses all options first).
  app.parse_complete_callback([&quiet] {
    if (quiet) headwarp::SetLogLevel(headwarp::LogLevel::kWarning);
  });
  return RunApp(app, argc, argv, "headwarp");
}
