// libFuzzer target: rotation CSV -> ParseMotion (rotation vectors or Euler angles, a time
// column or a declared rate; the first byte picks the options).
#include "synth/motion/motion_io.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t pick = data[0];
  motion::MotionReadOptions options;
  options.format = motion::MotionFormat::kRotationCsv;
  if (pick & 1) options.declared_rate_hz = 30;
  if (pick & 2) options.euler_order = (pick & 4) ? "ZYX" : "xyz";
  if (pick & 8) options.angle_unit = "deg";
  if (pick & 16) options.column_prefix = "head_";
  if (pick & 32) options.rate_hz = 0;
  fuzz::RequireNotInternal(
      motion::ParseMotion(fuzz::Bytes(data + 1, size - 1), "fuzz.csv", options));
  return 0;
}
