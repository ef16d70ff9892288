// Frame-wise baseline: synthesis of one hour of 100 Hz features on one thread.
// Target: >= 100x real time, i.e. <= 36 s per hour. The counter `x_real_time` is the audio
// duration over the wall time. Reference in the same run: one plain joint-GMM log-density +
// gradient evaluation per frame (gmm::Gmm::LogDensity), i.e. the floor any per-frame GMM
// method pays; `evaluations_per_frame` of the optimiser says how far above it synthesis is.
//
// The models are the committed models/framewise.json (argument 0, the paper's joint GMM) and
// models/le2012.json (argument 1, Le et al.'s per-angle GMMs) when present, else a model of
// that variant trained here on synthetic speech-like clips (same code path).
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "core/log.h"
#include "synth/baseline/framewise.h"
#include "synth/baseline/framewise_train.h"

namespace headwarp::baseline {
namespace {

features::FeatureTrack SpeechLikeTrack(int64_t frames) {
  features::FeatureTrack t;
  t.f0_hz.resize(static_cast<size_t>(frames));
  t.loudness.resize(static_cast<size_t>(frames));
  for (int64_t i = 0; i < frames; ++i) {
    const double s = static_cast<double>(i) / 100.0;
    // Syllables at ~4 Hz inside phrases of ~3 s separated by pauses.
    const double phrase = std::sin(2 * kPi * s / 3.7) > -0.3 ? 1.0 : 0.0;
    const double syll = std::max(0.0, std::sin(2 * kPi * 4.1 * s + std::sin(0.37 * s)));
    const bool voiced = phrase > 0 && syll > 0.25;
    t.f0_hz[static_cast<size_t>(i)] = voiced ? 110.0 + 30.0 * std::sin(2 * kPi * 0.23 * s) : 0.0;
    t.loudness[static_cast<size_t>(i)] = 0.05 + phrase * syll;
  }
  t.loudness_smooth = t.loudness;
  return t;
}

const FramewiseModel* LoadOrTrain(FramewiseVariant variant) {
  const std::filesystem::path path =
      std::filesystem::path(HEADWARP_BENCH_SOURCE_DIR) / "models" /
      (variant == FramewiseVariant::kJoint ? "framewise.json" : "le2012.json");
  if (std::filesystem::exists(path)) {
    auto r = FramewiseModel::Load(path);
    HW_CHECK(r.ok()) << r.status().ToString();
    return new FramewiseModel(std::move(r).value());
  }
  ScopedLogCapture quiet;
  TrainingClip clip;
  clip.name = "synthetic";
  clip.track = SpeechLikeTrack(6000);
  clip.motion.rate_hz = 100.0;
  for (int i = 0; i < 6000; ++i) {
    const double s = i / 100.0;
    clip.motion.r.push_back(Vec3(0.05 * clip.track.loudness[static_cast<size_t>(i)],
                                 0.1 * std::sin(2 * kPi * 0.3 * s),
                                 0.03 * std::sin(2 * kPi * 0.7 * s)));
  }
  FramewiseTrainOptions o;
  o.variant = variant;
  o.candidate_components = {4, 8};
  auto r = TrainFramewise({clip}, o);
  HW_CHECK(r.ok()) << r.status().ToString();
  return new FramewiseModel(std::move(r).value());
}

const FramewiseModel& Model(int64_t which = 0) {
  static const FramewiseModel* joint = LoadOrTrain(FramewiseVariant::kJoint);
  static const FramewiseModel* le = LoadOrTrain(FramewiseVariant::kLe2012);
  return which == 0 ? *joint : *le;
}

// Argument: 0 the joint model, 1 le2012.
void BM_SynthesizeOneHour(benchmark::State& state) {
  const FramewiseModel& m = Model(state.range(0));
  const features::FeatureTrack track = SpeechLikeTrack(360000);
  FramewiseSynthStats stats;
  for (auto _ : state) {
    auto curve = m.Synthesize(track, {}, &stats);
    HW_CHECK(curve.ok());
    benchmark::DoNotOptimize(curve->r.data());
  }
  state.counters["x_real_time"] = benchmark::Counter(
      track.duration_s() * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["evaluations_per_frame"] =
      static_cast<double>(stats.optimiser_evaluations) / static_cast<double>(stats.frames);
  state.counters["voiced_fraction"] =
      static_cast<double>(stats.voiced_frames) / static_cast<double>(stats.frames);
}
BENCHMARK(BM_SynthesizeOneHour)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

void BM_ReferenceOneLogDensityPerFrame(benchmark::State& state) {
  const FramewiseModel& m = Model();
  const gmm::Gmm& g = m.voiced_terms[0].gmm;
  Eigen::VectorXd x = g.Mean(), grad(g.dims());
  const int64_t frames = 360000;
  for (auto _ : state) {
    double sum = 0.0;
    for (int64_t i = 0; i < frames; ++i) {
      x[0] = 1e-7 * static_cast<double>(i % 1000);
      sum += g.LogDensity(x, &grad);
    }
    benchmark::DoNotOptimize(sum);
  }
  state.counters["x_real_time"] = benchmark::Counter(
      3600.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReferenceOneLogDensityPerFrame)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace headwarp::baseline

BENCHMARK_MAIN();
