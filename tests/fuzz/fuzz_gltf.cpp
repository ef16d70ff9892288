// libFuzzer target: glTF (JSON) and GLB (binary) models -> render::LoadGltf, then what a scene
// does with its model (render::Renderer::Create: the rig or the head node and the parts under
// it, morph weights, materials and textures, the tracer's geometry, the camera fitted to the
// head) and one 8x8 draft frame. The first byte picks .gltf or .glb (bit 0) and the scene:
// head node "Head" or "*" (bit 1), a rig turning the joint "Head" (bit 2), morph weights for
// mesh "m" (bit 3). The loader takes a path (it resolves buffers and images next to the
// file), so the input is written to a file of its own.
#include "render/gltf_scene.h"
#include "render/renderer.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t pick = data[0];
  const std::string name = (pick & 1) ? "fuzz.glb" : "fuzz.gltf";
  const auto path = fuzz::InputFile(fuzz::Bytes(data + 1, size - 1), name);
  auto scene = render::LoadGltf(path);
  fuzz::RequireNotInternal(scene);
  if (!scene.ok()) return 0;
  const int head = scene->FindNode("Head");
  if (head >= 0) (void)scene->IsUnder(head, 0);

  render::SceneConfig config;
  config.config_path = path.parent_path() / "fuzz-scene.json";
  config.gltf = path;
  config.head_node = (pick & 2) ? "Head" : "*";
  if (pick & 4) config.rig = render::RigConfig{{{"Head", 1.0}}, {}};
  if (pick & 8) config.morph_weights.push_back({"m", {0.5}});
  config.quality = render::Quality::kDraft;
  render::RenderOptions options;
  options.width_px = options.height_px = 8;
  options.threads = 1;
  auto renderer = render::Renderer::Create(config, options);
  fuzz::RequireNotInternal(renderer);
  if (!renderer.ok()) return 0;
  ImageU8 frame;
  fuzz::RequireNotInternal((*renderer)->Render(Vec3(0.1, 0.3, 0), &frame));
  return 0;
}
