// One scene's frames on one thread, for a profiler (perf record) and for what the incremental
// frames retrace: per frame, the blocks traced, the rays, and how many pixels of the 8-bit
// image change from the previous frame (the pixels a frame had to recompute at the least).
//
//   build/<dir>/bench/frame_profile [scenes/avatar.json] [FRAMES]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>

#include "core/image.h"
#include "render/compose.h"
#include "render/image_io.h"
#include "render/renderer.h"

namespace {

namespace render = headwarp::render;

double CpuNow() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The pose of render_bench's frames.
headwarp::Vec3 Pose(int64_t i) {
  const double t = static_cast<double>(i) / 25.0;
  return headwarp::Vec3(0.15 * std::sin(2.1 * t), 0.35 * std::sin(0.9 * t),
                        0.1 * std::sin(1.3 * t));
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path scene =
      argc > 1 ? std::filesystem::path(argv[1])
               : std::filesystem::path(HEADWARP_BENCH_SOURCE_DIR) / "scenes" / "default.json";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 100;
  auto config = render::LoadSceneConfig(scene);
  if (!config.ok()) {
    std::fprintf(stderr, "%s\n", config.status().ToString().c_str());
    return 2;
  }
  render::RenderOptions o;
  o.width_px = 640;
  o.height_px = 720;
  o.threads = 1;
  o.quality = render::Quality::kDefault;
  auto made = render::Renderer::Create(*config, o);
  if (!made.ok()) {
    std::fprintf(stderr, "%s\n", made.status().ToString().c_str());
    return 2;
  }
  render::Renderer& r = **made;
  headwarp::ImageU8 img, prev;
  double cpu = 0, blocks = 0, primary = 0, shadow = 0, refined = 0, changed = 0;
  for (int i = 0; i < frames; ++i) {
    const double c0 = CpuNow();
    if (!r.Render(Pose(i), &img).ok()) return 1;
    cpu += CpuNow() - c0;
    const render::RenderStats& s = r.last_stats();
    blocks += static_cast<double>(s.traced_blocks) / static_cast<double>(s.total_blocks);
    primary += static_cast<double>(s.primary_rays);
    shadow += static_cast<double>(s.shadow_rays);
    refined += static_cast<double>(s.refined_pixels);
    if (i > 0) {
      int64_t n = 0;
      for (size_t p = 0; p < img.data.size(); p += 3)
        n += !std::equal(img.data.begin() + p, img.data.begin() + p + 3, prev.data.begin() + p);
      changed += static_cast<double>(n);
    }
    std::swap(img, prev);
  }
  if (argc > 3) {  // the last frame and its refined pixels (white), side by side
    render::RenderLayers layers;
    if (!r.RenderWithLayers(Pose(frames - 1), &layers).ok()) return 1;
    headwarp::ImageU8 mask(prev.width, prev.height);  // the last frame is in prev
    for (size_t p = 0; p < layers.refined.size(); ++p)
      for (int c = 0; c < 3; ++c)
        mask.data[p * 3 + c] = layers.refined[p]             ? 255
                               : layers.is_head[p] && c == 0 ? 200
                                                             : prev.data[p * 3 + c] / 3;
    if (!render::WriteImage(std::filesystem::path(argv[3]), render::SideBySide(prev, mask)).ok())
      return 1;
  }
  const double f = frames;
  std::printf(
      "%s: %d frames, %.2f ms CPU a frame, %.1f %% of blocks traced, %.0f "
      "primary rays, %.0f shadow rays, %.0f refined px, %.0f px changed from the previous frame\n",
      scene.filename().string().c_str(), frames, 1e3 * cpu / f, 100 * blocks / f, primary / f,
      shadow / f, refined / f, frames > 1 ? changed / (f - 1) : 0.0);
  return 0;
}
