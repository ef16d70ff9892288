// headwarp::model speed: synthesis of one hour of speech features (features excluded) and
// training on 4.4 minutes of motion (the size of the shared real data), next to a reference
// measured in the same run: rendering the same number of frames from fixed templates with
// motion::Reconstruct (the floor any template synthesiser pays).
// Whole-process timing of training on the real data: bench/model_timing.sh.
#include <benchmark/benchmark.h>

#include "synth/model/template_model.h"
#include "tests/model/model_test_util.h"

namespace headwarp::model {
namespace {

const TemplateModel& Model() {
  static const TemplateModel m = *TemplateModel::Train(
      testing::KnownClips(testing::KnownProcess(), 4, 66.0, 5), testing::TestOptions());
  return m;
}

void BM_ReferenceReconstructHour(benchmark::State& state) {
  const auto g = testing::GenerateKnownMotion(testing::KnownProcess(), 3600.0, 3);
  for (auto _ : state) {
    for (int a = 0; a < 3; ++a) {
      benchmark::DoNotOptimize(
          motion::Reconstruct(g.templates[a], motion::TemplateShape::kHalfCosine, 100.0, 360000)
              .back());
    }
  }
}
BENCHMARK(BM_ReferenceReconstructHour)->Unit(benchmark::kMillisecond);

void BM_SynthesizeHour(benchmark::State& state) {
  const auto track = testing::SyntheticFeatures(360000, 4);
  const TemplateModel& m = Model();
  SynthesisOptions so;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m.Synthesize(track, so)->r.back());
    ++so.seed;
  }
}
BENCHMARK(BM_SynthesizeHour)->Unit(benchmark::kMillisecond);

void BM_Train4Minutes(benchmark::State& state) {
  const auto clips = testing::KnownClips(testing::KnownProcess(), 4, 66.0, 5);
  TrainingOptions o = testing::TestOptions();
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(TemplateModel::Train(clips, o).ok());
}
BENCHMARK(BM_Train4Minutes)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace headwarp::model

BENCHMARK_MAIN();
