#include "synth/eval/plot_script.h"

#include <cstdlib>
#include <string>

#include "core/log.h"

namespace headwarp::eval {

std::filesystem::path KinematicsPlotScript() { return HEADWARP_EVAL_PLOT_SCRIPT; }

bool RunPlotScript(const std::filesystem::path& script, const std::filesystem::path& dir) {
  if (!std::filesystem::exists(script)) {
    LogWarning("plot script " + script.string() + " not found; figure skipped");
    return false;
  }
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " '" + script.string() + "' '" + dir.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    LogWarning("figure not drawn (python3 with matplotlib is needed; '" + cmd + "' exited " +
               std::to_string(rc) + "); the CSV and JSON results are complete");
    return false;
  }
  return true;
}

}  // namespace headwarp::eval
