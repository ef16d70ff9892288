#include "tests/common/motion_files.h"

#include <cmath>
#include <sstream>

namespace headwarp::testing {

std::string TinyBvh(double seconds, double yaw_deg_per_s) {
  constexpr double kFps = 30.0;
  const int frames = static_cast<int>(std::lround(seconds * kFps));
  std::ostringstream o;
  o << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
       " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
       " JOINT Head\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
       "  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\nMOTION\n"
    << "Frames: " << frames << "\nFrame Time: " << 1.0 / kFps << "\n";
  for (int i = 0; i < frames; ++i) {
    const double t = i / kFps;
    o << "0 0 0 0 0 0 0 " << -0.5 * yaw_deg_per_s * t << " " << yaw_deg_per_s * t << "\n";
  }
  return o.str();
}

}  // namespace headwarp::testing
