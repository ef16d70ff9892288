// headwarp::model speed, default training options:
//   - synthesis of one hour of speech features (features excluded) with the shipped
//     models/default.json (BM_SynthesizeHourDefaultModel) and with a model trained on the
//     known synthetic process (BM_SynthesizeHour), next to a reference measured in the same
//     run: rendering the same number of frames from fixed templates with motion::Reconstruct
//     (the floor any template synthesiser pays);
//   - training: on 4.4 minutes of synthetic motion (the size of the shared real data), and on
//     the real data itself (models/corpus_shared.json, ../shared/data): loading (features +
//     motion import) and fitting measured separately. Skipped with a message without the data.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "synth/model/corpus.h"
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

const std::filesystem::path kSource = HEADWARP_BENCH_SOURCE_DIR;

void BM_SynthesizeHourDefaultModel(benchmark::State& state) {
  const auto m = TemplateModel::Load(kSource / "models/default.json");
  if (!m.ok()) {
    state.SkipWithError(m.status().ToString().c_str());
    return;
  }
  const auto track = testing::SyntheticFeatures(360000, 4);
  SynthesisOptions so;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m->Synthesize(track, so)->r.back());
    ++so.seed;
  }
}
BENCHMARK(BM_SynthesizeHourDefaultModel)->Unit(benchmark::kMillisecond);

// The shared real data, loaded once; empty (with the reason) when it is missing.
const Result<std::vector<LoadedClip>>& SharedClips() {
  static const Result<std::vector<LoadedClip>> clips = [] {
    auto corpus = LoadCorpus(kSource / "models/corpus_shared.json");
    if (!corpus.ok()) return Result<std::vector<LoadedClip>>(corpus.status());
    return LoadClips(*corpus, features::FeatureOptions{}, 2);
  }();
  return clips;
}

void BM_LoadSharedCorpus(benchmark::State& state) {
  auto corpus = LoadCorpus(kSource / "models/corpus_shared.json");
  if (!corpus.ok() || !SharedClips().ok()) {
    state.SkipWithError(("real data missing (../shared/data): " +
                         (corpus.ok() ? SharedClips().status() : corpus.status()).ToString())
                            .c_str());
    return;
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(LoadClips(*corpus, features::FeatureOptions{}, 2).ok());
  }
}
BENCHMARK(BM_LoadSharedCorpus)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_TrainSharedCorpus(benchmark::State& state) {
  if (!SharedClips().ok()) {
    state.SkipWithError(
        ("real data missing (../shared/data): " + SharedClips().status().ToString()).c_str());
    return;
  }
  std::vector<TrainingClip> clips;
  for (const LoadedClip& lc : *SharedClips()) clips.push_back(lc.clip);
  TrainingOptions o;  // the defaults, as models/default.json is trained
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(TemplateModel::Train(clips, o).ok());
}
BENCHMARK(BM_TrainSharedCorpus)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(2);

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
