// libFuzzer target: a plan's key (key.json or key.csv) -> study::ReadKey, and its plan.json ->
// study::LoadJobs. The first byte picks the file; the input is written to it.
#include "study/plan.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view bytes = fuzz::Bytes(data + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      fuzz::RequireNotInternal(study::ReadKey(fuzz::InputFile(bytes, "key.json")));
      break;
    case 1:
      fuzz::RequireNotInternal(study::ReadKey(fuzz::InputFile(bytes, "key.csv")));
      break;
    default:
      fuzz::RequireNotInternal(study::LoadJobs(fuzz::InputFile(bytes, "plan.json").parent_path()));
      break;
  }
  return 0;
}
