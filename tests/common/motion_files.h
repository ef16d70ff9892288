// Small motion files for tests that need a file the motion importers read.
#pragma once

#include <string>

namespace headwarp::testing {

// A valid BVH (a root and a "Head" joint, 30 frames per second) lasting `seconds`, whose head
// turns in yaw by `yaw_deg_per_s` and nods in pitch at half that rate.
std::string TinyBvh(double seconds, double yaw_deg_per_s = 6.0);

}  // namespace headwarp::testing
