// libFuzzer target: .npy bytes -> motion::ParseNpy, and .npz archives -> ReadNpzArrayFromMemory
// and the SMPL-X import (ParseMotion on an npz).
#include "synth/motion/motion_io.h"
#include "synth/motion/npy.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = fuzz::Bytes(data, size);
  if (bytes.substr(0, 4) == std::string_view("PK\x03\x04", 4)) {
    fuzz::RequireNotInternal(motion::ReadNpzArrayFromMemory(bytes, "fuzz.npz", "poses"));
    motion::MotionReadOptions options;
    options.format = motion::MotionFormat::kNpz;
    fuzz::RequireNotInternal(motion::ParseMotion(bytes, "fuzz.npz", options));
  } else {
    fuzz::RequireNotInternal(motion::ParseNpy(bytes, "fuzz.npy", true));
    fuzz::RequireNotInternal(motion::ParseNpy(bytes, "fuzz.npy", false, 48));
  }
  return 0;
}
