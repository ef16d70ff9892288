#include "cli/run_app.h"

#include <cstdio>
#include <exception>

#include "cli/commands.h"
#include "cli/exit_codes.h"

namespace headwarp::cli {
namespace {
CommandAction g_action;
}  // namespace

void SetAction(CommandAction action) { g_action = std::move(action); }

int RunApp(CLI::App& app, int argc, char** argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (!g_action) return kExitUsage;
  Status status;
  try {
    status = g_action();
  } catch (const std::exception& e) {
    status = Internal(std::string("unexpected exception: ") + e.what());
  }
  if (!status.ok()) std::fprintf(stderr, "%s: error: %s\n", program, status.ToString().c_str());
  return ExitCodeFor(status);
}

}  // namespace headwarp::cli
