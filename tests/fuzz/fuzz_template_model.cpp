// libFuzzer target: template-model and frame-wise-model JSON files -> TemplateModel::FromJson
// and FramewiseModel::FromJson (the first byte picks which).
#include "synth/baseline/framewise.h"
#include "synth/model/template_model.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view text = fuzz::Bytes(data + 1, size - 1);
  if (data[0] & 1) {
    fuzz::RequireNotInternal(baseline::FramewiseModel::FromJson(text, "fuzz.json"));
  } else {
    fuzz::RequireNotInternal(model::TemplateModel::FromJson(text, "fuzz.json"));
  }
  return 0;
}
