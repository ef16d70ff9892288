#include "cli/run_app.h"

#include <csignal>
#include <cstdio>
#include <exception>
#include <new>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "cli/exit_codes.h"
#include "core/interrupt.h"

namespace headwarp::cli {
namespace {
CommandAction g_action;

struct FlagCheck {
  const CLI::Option* option;
  std::function<Status()> check;
};
std::vector<FlagCheck>& FlagChecks() {
  static std::vector<FlagCheck> checks;
  return checks;
}

// The first failing check of a flag given on the command line, named after the flag.
Status CheckGivenFlags() {
  for (const FlagCheck& c : FlagChecks()) {
    if (c.option->count() == 0) continue;
    Status s = c.check();
    if (!s.ok()) return s.WithContext(c.option->get_name());
  }
  return Status::Ok();
}
}  // namespace

void SetAction(CommandAction action) { g_action = std::move(action); }

CLI::Option* CheckFlag(CLI::Option* option, std::function<Status()> check) {
  FlagChecks().push_back({option, std::move(check)});
  return option;
}

int RunApp(CLI::App& app, int argc, char** argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ValidationError& e) {
    // A value CLI11's own check refused (out of its range, a file that does not exist): bad
    // input the user can fix, exit 2 like a value over a limit read from a file; exit 1 is for
    // a command line that is malformed (docs/reliability.md).
    std::fprintf(stderr, "%s: error: %s\n", program,
                 InvalidInput("", e.what(), "see --help").ToString().c_str());
    return kExitBadInput;
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitUsage;
  }
  if (!g_action) return kExitUsage;
  InstallInterruptHandlers();
  Status status;
  try {
    status = CheckGivenFlags();
    if (status.ok()) status = g_action();
  } catch (const std::bad_alloc&) {
    // Bad input is caught at the parser boundaries (core/limits.h); reaching this is a bug.
    status = Internal("out of memory outside any input check (please report this)");
  } catch (const std::exception& e) {
    status = Internal(std::string("unexpected exception: ") + e.what() + " (please report this)");
  }
  if (InterruptRequested()) {
    // Cooperative commands unwound; their part files are gone, finished files kept.
    std::fprintf(stderr, "%s: %s; unfinished files removed\n", program,
                 InterruptSignal() == SIGINT ? "interrupted (SIGINT)" : "terminated (SIGTERM)");
    return InterruptExitCode();
  }
  if (!status.ok()) std::fprintf(stderr, "%s: error: %s\n", program, status.ToString().c_str());
  return ExitCodeFor(status);
}

}  // namespace headwarp::cli
