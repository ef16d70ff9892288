// libFuzzer target: corpus files -> model::ParseCorpus (ids, splits, motion_options; item
// files are resolved next to the corpus and must exist, so most items stop at that check).
#include "synth/model/corpus.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const auto dir = fuzz::InputFile("", "a.wav").parent_path();
  fuzz::InputFile("", "m.bvh");
  fuzz::RequireNotInternal(model::ParseCorpus(fuzz::Bytes(data, size), dir / "corpus.json"));
  return 0;
}
