// Running an external program (the ffmpeg CLI for preview stimuli, python3 for figures)
// without a shell: arguments are passed as they are, so file names need no quoting.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"

namespace headwarp::study {

// Runs argv[0] (searched on PATH) with its stdout and stderr written to `log` (a temporary file
// when empty). Ok on exit status 0; otherwise an error with the last lines of its output.
// NotFound when the program does not exist.
Status RunProgram(const std::vector<std::string>& argv, const std::filesystem::path& log = {});

}  // namespace headwarp::study
