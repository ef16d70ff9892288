// libFuzzer target: scene config JSON -> render::ParseSceneConfig (every key, range and type
// check of docs/render.md).
#include "render/scene_config.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fuzz::RequireNotInternal(
      render::ParseSceneConfig(fuzz::Bytes(data, size), "fuzz.json", "/nonexistent"));
  return 0;
}
