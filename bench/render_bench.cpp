// Renderer speed: ms per 640x720 frame of the default head on 2 threads, at each quality,
// against a bare Embree loop that traces one primary ray per pixel of the same scene in the
// same run (Renderer::TracePrimaryOnly). The pose changes every iteration (a slow turn and
// nod), so each frame pays the per-frame instance update like a real video.
//
//   build/<dir>/bench/render_bench --benchmark_counters_tabular=true
// The ratio to report is BM_Render/<quality> / BM_PrimaryOnly (docs/render.md), and
// BM_DefaultOverBare measures it interleaved: on a shared virtual machine whose speed drifts
// by 10-30 % within minutes, runs seconds apart are not comparable, chunks of frames
// alternating between the two loops are. BM_AvatarOverMannequin compares the rigged avatar
// (scenes/avatar.json, needs ../shared/data) with the mannequin the same way, on one thread,
// with each one's rays per frame: --benchmark_filter=AvatarOverMannequin.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "render/renderer.h"

namespace {

using headwarp::Vec3;
namespace render = headwarp::render;

std::filesystem::path SceneFile(const char* name = "default.json") {
  const char* src = std::getenv("HEADWARP_SOURCE_DIR");
  return std::filesystem::path(src ? src : HEADWARP_BENCH_SOURCE_DIR) / "scenes" / name;
}

std::unique_ptr<render::Renderer> Make(render::Quality q, int threads,
                                       const char* scene = "default.json") {
  auto config = render::LoadSceneConfig(SceneFile(scene));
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

// The process's CPU time (all threads), in seconds.
double CpuNow() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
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

// Default quality against the bare loop, 2 threads, in alternating chunks of 5 frames (the
// same poses for both): the medians of the chunks' wall and process CPU times, per frame,
// and their ratios.
void BM_DefaultOverBare(benchmark::State& state) {
  auto r = Make(render::Quality::kDefault, 2);
  auto bare = Make(render::Quality::kDraft, 2);
  if (!r || !bare) {
    state.SkipWithError("cannot load scenes/default.json (set HEADWARP_SOURCE_DIR)");
    return;
  }
  constexpr int kChunk = 5;
  std::vector<double> wall[2], cpu[2];
  headwarp::ImageU8 img;
  int64_t i = 0, hits = 0;
  for (auto _ : state) {
    for (int which = 0; which < 2; ++which) {
      const auto w0 = std::chrono::steady_clock::now();
      const double c0 = CpuNow();
      for (int k = 0; k < kChunk; ++k) {
        const Vec3 pose = Pose(i + k);
        const bool ok =
            which == 0 ? r->Render(pose, &img).ok() : bare->TracePrimaryOnly(pose, &hits).ok();
        if (!ok) state.SkipWithError("render failed");
      }
      wall[which].push_back(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count() / kChunk);
      cpu[which].push_back((CpuNow() - c0) / kChunk);
    }
    i += kChunk;
    benchmark::DoNotOptimize(hits);
  }
  const double wd = Median(wall[0]), wb = Median(wall[1]);
  const double cd = Median(cpu[0]), cb = Median(cpu[1]);
  state.SetLabel("default / bare loop, 2 threads, interleaved");
  state.counters["default_ms"] = 1e3 * wd;
  state.counters["bare_ms"] = 1e3 * wb;
  state.counters["wall_ratio"] = wb > 0 ? wd / wb : 0.0;
  state.counters["cpu_ratio"] = cb > 0 ? cd / cb : 0.0;
}

// The rigged avatar (scenes/avatar.json) against the mannequin (scenes/default.json), default
// quality, one thread, in alternating chunks of 5 frames with the same poses: the medians of
// the chunks' process CPU time per frame and their ratio, and each one's share of traced
// blocks. Needs ../shared/data/avatar_quaternius_male (skipped without it).
void BM_AvatarOverMannequin(benchmark::State& state) {
  auto man = Make(render::Quality::kDefault, 1);
  auto ava = Make(render::Quality::kDefault, 1, "avatar.json");
  if (!man || !ava) {
    state.SkipWithError("cannot load scenes/default.json and scenes/avatar.json (its data)");
    return;
  }
  constexpr int kChunk = 5;
  std::vector<double> cpu[2];
  int64_t traced[2] = {0, 0}, blocks[2] = {0, 0}, refined[2] = {0, 0}, shadow[2] = {0, 0},
          primary[2] = {0, 0};
  int64_t frames = 0;
  headwarp::ImageU8 img;
  int64_t i = 0;
  for (auto _ : state) {
    for (int which = 0; which < 2; ++which) {
      render::Renderer& r = which == 0 ? *man : *ava;
      const double c0 = CpuNow();
      for (int k = 0; k < kChunk; ++k) {
        if (!r.Render(Pose(i + k), &img).ok()) state.SkipWithError("render failed");
        traced[which] += r.last_stats().traced_blocks;
        blocks[which] += r.last_stats().total_blocks;
        refined[which] += r.last_stats().refined_pixels;
        shadow[which] += r.last_stats().shadow_rays;
        primary[which] += r.last_stats().primary_rays;
      }
      cpu[which].push_back((CpuNow() - c0) / kChunk);
    }
    i += kChunk;
    frames += kChunk;
  }
  const double cm = Median(cpu[0]), ca = Median(cpu[1]);
  const double nf = std::max<double>(1, static_cast<double>(frames));
  for (int which = 0; which < 2; ++which) {
    const std::string who = which == 0 ? "mannequin" : "avatar";
    state.counters[who + "_refined_px"] = static_cast<double>(refined[which]) / nf;
    state.counters[who + "_shadow_rays"] = static_cast<double>(shadow[which]) / nf;
    state.counters[who + "_primary_rays"] = static_cast<double>(primary[which]) / nf;
  }
  state.SetLabel("avatar / mannequin, 1 thread, interleaved");
  state.counters["mannequin_cpu_ms"] = 1e3 * cm;
  state.counters["avatar_cpu_ms"] = 1e3 * ca;
  state.counters["cpu_ratio"] = cm > 0 ? ca / cm : 0.0;
  state.counters["mannequin_traced"] = blocks[0] > 0 ? double(traced[0]) / blocks[0] : 0.0;
  state.counters["avatar_traced"] = blocks[1] > 0 ? double(traced[1]) / blocks[1] : 0.0;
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
BENCHMARK(BM_DefaultOverBare)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(10.0);
BENCHMARK(BM_AvatarOverMannequin)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(10.0);

}  // namespace

BENCHMARK_MAIN();
