// render-compare: the user's main job as its own executable (same as `headwarp
// render-compare`). main() only parses, runs and maps the Status to the exit code.
#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "cli/exit_codes.h"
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
      "render-compare: one-minute comparison MP4s of a story for an A/B perception test "
      "(one video per system, side-by-side pairs in both orders, curves and a manifest)"};
  app.set_version_flag("--version", std::string("render-compare (headwarp ") + headwarp::kVersion +
                                        ", " + headwarp::kGitRevision + ")");
  AddRenderCompareOptions(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  headwarp::Status status;
  try {
    status = g_action ? g_action() : headwarp::Internal("no action");
  } catch (const std::exception& e) {
    status = headwarp::Internal(std::string("unexpected exception: ") + e.what());
  }
  if (!status.ok()) std::fprintf(stderr, "render-compare: error: %s\n", status.ToString().c_str());
  return ExitCodeFor(status);
}
