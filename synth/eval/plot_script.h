// The figure scripts: where the kinematics plotting script (synth/eval/plot_kinematics.py) is
// (the source tree's copy, recorded at build time), and how a figure script is run. The
// scripts need python3 with matplotlib and numpy.
#pragma once

#include <filesystem>

namespace headwarp::eval {

std::filesystem::path KinematicsPlotScript();

// Runs `python3 script dir` with Debian's /usr/bin/python3 when it exists (its matplotlib is
// the packaged one; a python3 earlier on PATH, pyenv or a virtualenv, may lack it). Figures
// are optional: a missing script or a failing run is a warning, never an error. Returns
// whether the script ran and succeeded.
bool RunPlotScript(const std::filesystem::path& script, const std::filesystem::path& dir);

}  // namespace headwarp::eval
