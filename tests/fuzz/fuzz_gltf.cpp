// libFuzzer target: glTF (JSON) and GLB (binary) models -> render::LoadGltf, then the checks
// a scene makes of its model (the head node, its parent chain). The first byte picks .gltf or
// .glb; the loader takes a path (it resolves buffers and images next to the file), so the
// input is written to a file of its own.
#include "render/gltf_scene.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string name = (data[0] & 1) ? "fuzz.glb" : "fuzz.gltf";
  const auto path = fuzz::InputFile(fuzz::Bytes(data + 1, size - 1), name);
  auto scene = render::LoadGltf(path);
  fuzz::RequireNotInternal(scene);
  if (scene.ok()) {
    const int head = scene->FindNode("Head");
    if (head >= 0) (void)scene->IsUnder(head, 0);
  }
  return 0;
}
