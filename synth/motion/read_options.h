// Motion-import options (MotionReadOptions, motion_io.h) from named text values, for files
// that carry them: a study file's "motion_read" object, a plan's jobs. The names are the
// command-line flags' without the dashes (docs/motion.md):
//
//   head_joint, ref_joint, forward, declared_rate_hz, euler_order, angle_unit, column_prefix,
//   head_markers, body_markers (comma-separated names), lowpass ("true"/"false"), lowpass_hz
//
// An unknown name or a value that does not parse is an InvalidInput naming `where` and the
// key; the options themselves are checked by the importer when a file is read.
#pragma once

#include <map>
#include <string>

#include "core/status.h"
#include "synth/motion/motion_io.h"

namespace headwarp::motion {

Result<MotionReadOptions> MotionReadOptionsFromKeys(const std::map<std::string, std::string>& keys,
                                                    const std::string& where);

}  // namespace headwarp::motion
