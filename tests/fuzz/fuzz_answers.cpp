// libFuzzer target: the test page's answer CSV export -> study::ReadAnswers (a path API: the
// input is written to a file).
#include "study/analysis.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = fuzz::InputFile(fuzz::Bytes(data, size), "answers.csv");
  fuzz::RequireNotInternal(study::ReadAnswers({path}));
  return 0;
}
