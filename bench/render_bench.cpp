// Renderer speed: ms per 640x720 frame of the default head on 2 threads, at each quality,
// against a bare Embree loop that traces one primary ray per pixel of the same scene in the
// same run (Renderer::TracePrimaryOnly). The pose changes every iteration (a slow turn and
// nod), so each frame pays the per-frame instance update like a real video.
//
//   build/<dir>/bench/render_bench --benchmark_counters_tabular=true
// The ratio to report is BM_Render/<quality> / BM_PrimaryOnly (docs/render.md).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "render/renderer.h"

namespace {

using headwarp::Vec3;
namespace render = headwarp::render;

std::filesystem::path DefaultScene() {
  const char* src = std::getenv("HEADWARP_SOURCE_DIR");
  return std::filesystem::path(src ? src : HEADWARP_BENCH_SOURCE_DIR) / "scenes" / "default.json";
}

std::unique_ptr<render::Renderer> Make(render::Quality q, int threads) {
  auto config = render::LoadSceneConfig(DefaultScene());
  if (!config.ok()) return nullptr;
  render::RenderOptions o;
  o.width_px = 640;
  o.height_px = 720;
  o.threads = threads;
  o.quality = q;
  auto r = render::Renderer::Create(*config, o);
  if (!r.ok()) return nullptr;
  return std::move(r).value();
}

Vec3 Pose(int64_t i) {
  const double t = static_cast<double>(i) / 25.0;
  return Vec3(0.15 * std::sin(2.1 * t), 0.35 * std::sin(0.9 * t), 0.1 * std::sin(1.3 * t));
}

void BM_Render(benchmark::State& state) {
  const auto q = static_cast<render::Quality>(state.range(0));
  auto r = Make(q, static_cast<int>(state.range(1)));
  if (!r) {
    state.SkipWithError("cannot load scenes/default.json (set HEADWARP_SOURCE_DIR)");
    return;
  }
  headwarp::ImageU8 img;
  int64_t i = 0, shadow = 0, refined = 0, traced = 0, blocks = 0;
  for (auto _ : state) {
    if (!r->Render(Pose(i++), &img).ok()) state.SkipWithError("render failed");
    shadow += r->last_stats().shadow_rays;
    refined += r->last_stats().refined_pixels;
    traced += r->last_stats().traced_blocks;
    blocks += r->last_stats().total_blocks;
  }
  state.SetLabel(std::string(render::QualityName(q)) + ", " + std::to_string(state.range(1)) +
                 " threads");
  state.counters["ms_per_frame"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-3,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["shadow_rays"] =
      benchmark::Counter(static_cast<double>(shadow), benchmark::Counter::kAvgIterations);
  state.counters["refined_px"] =
      benchmark::Counter(static_cast<double>(refined), benchmark::Counter::kAvgIterations);
  state.counters["traced_frac"] = blocks > 0 ? static_cast<double>(traced) / blocks : 0.0;
}

void BM_PrimaryOnly(benchmark::State& state) {
  auto r = Make(render::Quality::kDraft, static_cast<int>(state.range(0)));
  if (!r) {
    state.SkipWithError("cannot load scenes/default.json (set HEADWARP_SOURCE_DIR)");
    return;
  }
  int64_t i = 0, hits = 0;
  for (auto _ : state) {
    if (!r->TracePrimaryOnly(Pose(i++), &hits).ok()) state.SkipWithError("trace failed");
    benchmark::DoNotOptimize(hits);
  }
  state.SetLabel(std::to_string(state.range(0)) + " threads");
  state.counters["ms_per_frame"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * 1e-3,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["hit_px"] = static_cast<double>(hits);
}

// Process CPU time (all threads) is reported next to wall time: on a shared, loaded machine
// the CPU ratio is the steadier comparison.
BENCHMARK(BM_PrimaryOnly)
    ->Arg(2)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->MinTime(2.0);
BENCHMARK(BM_Render)
    ->Args({static_cast<int>(render::Quality::kDraft), 2})
    ->Args({static_cast<int>(render::Quality::kDefault), 2})
    ->Args({static_cast<int>(render::Quality::kHigh), 2})
    ->Args({static_cast<int>(render::Quality::kDefault), 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
