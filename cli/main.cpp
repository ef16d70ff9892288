// headwarp: speech -> head motion -> video, and the tools around it. main() only parses the
// command line, runs the chosen subcommand and maps its Status to the exit code.
#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "cli/exit_codes.h"
#include "core/log.h"
#include "core/version.h"

namespace headwarp::cli {
namespace {
CommandAction g_action;
}  // namespace
void SetAction(CommandAction action) { g_action = std::move(action); }
}  // namespace headwarp::cli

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
  AddConvertMotionCommand(app);
  AddAnalyzeMotionCommand(app);
  AddRenderCommand(app);
  AddRenderCompareCommand(app);
  AddStimuliCommand(app);
  AddAnalyzeCommand(app);
  AddTrainFramewiseCommand(app);
  AddEvaluateMotionCommand(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (quiet) headwarp::SetLogLevel(headwarp::LogLevel::kWarning);
  if (!g_action) return kExitUsage;
  headwarp::Status status;
  try {
    status = g_action();
  } catch (const std::exception& e) {
    status = headwarp::Internal(std::string("unexpected exception: ") + e.what());
  }
  if (!status.ok()) {
    std::fprintf(stderr, "headwarp: error: %s\n", status.ToString().c_str());
  }
  return ExitCodeFor(status);
}
