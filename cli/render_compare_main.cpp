// render-compare: the user's main job as its own executable (same as `headwarp
// render-compare`). main() only parses, runs and maps the Status to the exit code.
#include "cli/commands.h"
#include "cli/run_app.h"
#include "core/version.h"

int main(int argc, char** argv) {
  using namespace headwarp::cli;
  CLI::App app{
      "render-compare: one-minute comparison MP4s of a story for an A/B perception test "
      "(one video per system, side-by-side pairs in both orders, curves and a manifest)"};
  app.set_version_flag("--version", std::string("render-compare (headwarp ") + headwarp::kVersion +
                                        ", " + headwarp::kGitRevision + ")");
  AddRenderCompareOptions(app);
  return RunApp(app, argc, argv, "render-compare");
}
