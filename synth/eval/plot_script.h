// Where the kinematics plotting script (synth/eval/plot_kinematics.py) is: the source tree's
// copy, recorded at build time. The script needs python3 with matplotlib and numpy.
#pragma once

#include <filesystem>

namespace headwarp::eval {

std::filesystem::path KinematicsPlotScript();

}  // namespace headwarp::eval
