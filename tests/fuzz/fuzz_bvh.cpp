// libFuzzer target: BVH text -> motion::ParseBvh, the joint chain, and the whole import
// (ParseMotion: head chain, axes, resampling to 100 Hz).
#include "synth/motion/bvh.h"
#include "synth/motion/motion_io.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = fuzz::Bytes(data, size);
  auto bvh = motion::ParseBvh(text, "fuzz.bvh");
  fuzz::RequireNotInternal(bvh);
  if (bvh.ok() && !bvh->joints.empty()) {
    const int head = static_cast<int>(bvh->joints.size()) - 1;
    auto chain = motion::BvhChain(*bvh, 0, head, "fuzz.bvh");
    if (chain.ok() && !bvh->frames.empty()) (void)motion::BvhRelativeRotation(*bvh, *chain, 0);
  }
  motion::MotionReadOptions options;
  options.format = motion::MotionFormat::kBvh;
  fuzz::RequireNotInternal(motion::ParseMotion(text, "fuzz.bvh", options));
  return 0;
}
