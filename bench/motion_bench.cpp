// motion: import + resample + segmentation of one hour of motion, per format, against
// a reference measured in the same run: parsing the same CSV's numbers with std::from_chars
// and nothing else (the least any CSV importer must do). Target: < 1 s per hour.
//   motion_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>

#include "core/file_util.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/npy.h"
#include "synth/motion/templates.h"

namespace {

using namespace headwarp;
using namespace headwarp::motion;

constexpr double kHourS = 3600.0;

// Head-like motion: per axis a chain of random templates (0.1-1.5 s, 0.5-8 degrees) plus
// 0.05 degrees of jitter, sampled at `rate`.
RotationCurve SyntheticHour(double rate) {
  const auto n = static_cast<int64_t>(kHourS * rate);
  RotationCurve c;
  c.rate_hz = rate;
  c.r.assign(static_cast<size_t>(n), Vec3::Zero());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> dur(0.1, 1.5), amp(DegToRad(0.5), DegToRad(8));
  std::normal_distribution<double> jitter(0, DegToRad(0.05));
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<Template> chain;
    Template t;
    t.duration_s = dur(rng);
    t.amplitude = amp(rng);
    t.end_value = t.amplitude;
    t.offset = t.end_value;
    chain.push_back(t);
    while (chain.back().start_s + chain.back().duration_s < kHourS) {
      chain.push_back(NextTemplate(chain.back(), dur(rng), amp(rng)));
    }
    const auto x = Reconstruct(chain, TemplateShape::kHalfCosine, rate, n);
    for (int64_t i = 0; i < n; ++i) c.r[i][axis] = x[i] + jitter(rng);
  }
  return c;
}

const std::string& CsvText(double rate) {
  static std::map<double, std::string> cache;
  auto& s = cache[rate];
  if (s.empty()) s = *FormatMotion(SyntheticHour(rate), "csv");
  return s;
}

void Report(benchmark::State& state, int64_t frames_out) {
  state.counters["frames_100hz"] = static_cast<double>(frames_out);
  state.counters["hours_per_s"] =
      benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Reference_ParseNumbersOnly(benchmark::State& state) {
  const std::string& text = CsvText(100);
  for (auto _ : state) {
    double sum = 0;
    const char* p = text.data() + text.find('\n') + 1;
    const char* end = text.data() + text.size();
    while (p < end) {
      double v = 0;
      auto r = std::from_chars(p, end, v);
      sum += v;
      p = r.ptr + 1;  // skip ',' or '\n'
    }
    benchmark::DoNotOptimize(sum);
  }
  Report(state, 360000);
}
BENCHMARK(BM_Reference_ParseNumbersOnly)->Unit(benchmark::kMillisecond);

void Pipeline(benchmark::State& state, const std::string& bytes, const std::string& name) {
  int64_t frames = 0;
  for (auto _ : state) {
    auto curve = ParseMotion(bytes, name);  // parse, head relative to torso, slerp to 100 Hz
    if (!curve.ok()) {
      state.SkipWithError(curve.status().ToString().c_str());
      return;
    }
    auto templates = SegmentCurve(*curve);
    benchmark::DoNotOptimize(templates);
    frames = curve->size();
  }
  Report(state, frames);
}

void BM_Csv100HzHour(benchmark::State& state) { Pipeline(state, CsvText(100), "hour.csv"); }
BENCHMARK(BM_Csv100HzHour)->Unit(benchmark::kMillisecond);

void BM_Csv30HzHourResampled(benchmark::State& state) {
  Pipeline(state, CsvText(30), "hour30.csv");
}
BENCHMARK(BM_Csv30HzHourResampled)->Unit(benchmark::kMillisecond);

void BM_Bvh100HzHour(benchmark::State& state) {
  static const std::string text = *FormatMotion(SyntheticHour(100), "bvh");
  Pipeline(state, text, "hour.bvh");
}
BENCHMARK(BM_Bvh100HzHour)->Unit(benchmark::kMillisecond);

void BM_Npz30HzHourResampled(benchmark::State& state) {
  static const std::string bytes = [] {
    const RotationCurve c = SyntheticHour(30);
    // SMPL-X layout: the head rotation on joint 15 (neck identity), 55 joints per frame.
    std::vector<float> poses(c.r.size() * 165, 0.0f);
    for (size_t i = 0; i < c.r.size(); ++i) {
      for (int k = 0; k < 3; ++k) poses[i * 165 + 45 + k] = static_cast<float>(c.r[i][k]);
    }
    const auto path = std::filesystem::temp_directory_path() / "headwarp_motion_bench.npz";
    (void)WriteNpz(path, {{"poses", FormatNpyF4({static_cast<int64_t>(c.r.size()), 165}, poses)},
                          {"mocap_frame_rate", FormatNpyF8({}, {30})}});
    std::string b = *ReadFile(path);
    std::filesystem::remove(path);
    return b;
  }();
  Pipeline(state, bytes, "hour.npz");
}
BENCHMARK(BM_Npz30HzHourResampled)->Unit(benchmark::kMillisecond);

void BM_SegmentOnly100HzHour(benchmark::State& state) {
  static const RotationCurve c = SyntheticHour(100);
  for (auto _ : state) benchmark::DoNotOptimize(SegmentCurve(c));
  Report(state, c.size());
}
BENCHMARK(BM_SegmentOnly100HzHour)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
