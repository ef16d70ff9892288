// The axes of BVH and marker data (MotionReadOptions::source_forward, motion_io.h): Y is up
// and the subject faces "+Z" (also "Z", "+z"), "-Z", "+X" or "-X" in the rest pose.
#pragma once

#include <string>

#include "core/rotation.h"
#include "core/status.h"

namespace headwarp::motion {

// Rows of C are the project axes (subject's left, up, forward) in source coordinates, so a
// source rotation R becomes C R C^T in the project frame. Another `forward` is InvalidInput
// naming no file (the caller knows where the value came from).
Result<Mat3> SourceToProject(const std::string& forward);

}  // namespace headwarp::motion
