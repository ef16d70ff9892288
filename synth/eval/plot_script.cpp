#include "synth/eval/plot_script.h"

namespace headwarp::eval {

std::filesystem::path KinematicsPlotScript() { return HEADWARP_EVAL_PLOT_SCRIPT; }

}  // namespace headwarp::eval
