// RunApp: what every headwarp executable's main() does after declaring its options: parse the
// command line, run the action a command's callback set (SetAction), print a failed Status
// as "<program>: error: ..." and return the exit code (cli/exit_codes.h).
#pragma once

#include <CLI/CLI.hpp>

namespace headwarp::cli {

int RunApp(CLI::App& app, int argc, char** argv, const char* program);

}  // namespace headwarp::cli
