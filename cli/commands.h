// The subcommands of `headwarp`. Each Add*Command registers one CLI11 subcommand whose
// callback parses its options, calls one library entry point and returns a Status; main()
// maps that Status to the exit code (cli/exit_codes.h) and prints its message.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

#include "core/status.h"

namespace headwarp::cli {

// Set by a subcommand's callback; main() reports it after parsing.
using CommandAction = std::function<Status()>;
void SetAction(CommandAction action);

void AddAudioInfoCommand(CLI::App& app);

}  // namespace headwarp::cli
