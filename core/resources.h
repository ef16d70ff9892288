// Where the shipped resources are: the models (models/*.json) and scenes (scenes/*.json and
// their meshes), and the defaults every command falls back to.
//
// ResourceRoot(), the one resolution rule, in order:
//   1. $HEADWARP_HOME, when set and not empty;
//   2. <folder of the running executable>/../share/headwarp, when it holds models/ — the
//      layout `cmake --install build --prefix PREFIX` makes: PREFIX/bin/{headwarp,
//      render-compare}, PREFIX/share/headwarp/{models,scenes};
//   3. the source tree the executable was built from (a build tree).
// Commands that take --model or --scene use the file given, else DefaultModelPath(source) or
// DefaultScenePath() under that root; `stimuli plan` writes the resolved absolute paths into
// the plan, so rendering never depends on the environment of the machine that renders.
#pragma once

#include <filesystem>

#include "core/system.h"

namespace headwarp {

std::filesystem::path ResourceRoot();

// models/default.json (template) or models/framewise.json (framewise) under ResourceRoot();
// empty for sources without a model.
std::filesystem::path DefaultModelPath(SystemSource source);
// scenes/default.json under ResourceRoot().
std::filesystem::path DefaultScenePath();

// The absolute path of the running executable (/proc/self/exe); empty if unknown.
std::filesystem::path CurrentExecutable();

}  // namespace headwarp
