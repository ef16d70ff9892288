// libFuzzer target: study files -> study::ParseStudySpec and, for a valid spec, MakePlan (the
// design, balancing and opaque ids; story files are two empty files next to the study).
#include "study/plan.h"
#include "study/study_spec.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto dir = fuzz::InputFile("", "a.wav").parent_path();
  fuzz::InputFile("", "a.bvh");
  auto spec = study::ParseStudySpec(fuzz::Bytes(data, size), "fuzz.json", dir);
  fuzz::RequireNotInternal(spec);
  if (spec.ok()) fuzz::RequireNotInternal(study::MakePlan(*spec));
  return 0;
}
