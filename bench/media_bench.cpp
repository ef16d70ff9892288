// Benchmarks of headwarp::media.
//
// Google Benchmark cases (run without arguments): DecodeAudio of a 60 s 44.1 kHz stereo WAV to
// 16 kHz mono, ResampleAudio, and Mp4Writer on 1280x720 frames.
//
// Whole-process modes, timed with /usr/bin/time -v by bench/media_timing.sh (which also times
// the ffmpeg CLI on the same input in the same run):
//   media_bench --decode FILE RATE_HZ          DecodeAudio(FILE, RATE_HZ); prints samples, s
//   media_bench --make-frames FILE N W H       writes N raw rgb24 frames (two lit moving spheres)
//   media_bench --encode FILE N W H OUT.mp4    reads those frames one at a time into Mp4Writer
//                                              with the default options
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "media/audio.h"
#include "media/mp4_writer.h"

namespace {

using headwarp::ImageU8;
using headwarp::Waveform;
namespace media = headwarp::media;

// A render-like frame: a vertical gradient and two Lambert-shaded spheres that move smoothly.
void MakeFrame(int w, int h, int i, ImageU8& f) {
  f.width = w;
  f.height = h;
  f.data.resize(static_cast<size_t>(w) * h * 3);
  const double t = i / 25.0;
  const double cx[2] = {w * (0.27 + 0.03 * std::sin(1.3 * t)),
                        w * (0.73 + 0.03 * std::sin(1.7 * t))};
  const double cy[2] = {h * (0.5 + 0.04 * std::sin(0.9 * t)), h * (0.5 + 0.04 * std::cos(1.1 * t))};
  const double r = 0.3 * h;
  const double lx = 0.4 * std::cos(t), ly = -0.5, lz = 0.75;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &f.data[(static_cast<size_t>(y) * w + x) * 3];
      p[0] = static_cast<uint8_t>(30 + 40 * y / h);
      p[1] = static_cast<uint8_t>(35 + 45 * y / h);
      p[2] = static_cast<uint8_t>(50 + 60 * y / h);
      for (int s = 0; s < 2; ++s) {
        const double dx = (x - cx[s]) / r, dy = (y - cy[s]) / r, d2 = dx * dx + dy * dy;
        if (d2 < 1.0) {
          const double nz = std::sqrt(1.0 - d2);
          const double lambert = std::max(0.0, dx * lx + dy * ly + nz * lz);
          const double v = 0.08 + 0.85 * lambert;
          p[0] = static_cast<uint8_t>(std::lround(255 * std::min(1.0, v * 0.95)));
          p[1] = static_cast<uint8_t>(std::lround(255 * std::min(1.0, v * 0.78)));
          p[2] = static_cast<uint8_t>(std::lround(255 * std::min(1.0, v * 0.66)));
        }
      }
    }
  }
}

std::filesystem::path BenchDir() {
  auto d = std::filesystem::temp_directory_path() / "headwarp-media-bench";
  std::filesystem::create_directories(d);
  return d;
}

// 44.1 kHz stereo 16-bit WAV of `seconds`: a tone on the left, noise-like chirp on the right.
std::filesystem::path MakeWav(double seconds) {
  const auto path = BenchDir() / ("stereo_" + std::to_string(static_cast<int>(seconds)) + "s.wav");
  if (std::filesystem::exists(path)) return path;
  const int rate = 44100;
  const auto n = static_cast<uint32_t>(seconds * rate);
  std::FILE* f = std::fopen(path.string().c_str(), "wb");
  auto u32 = [&](uint32_t v) { std::fwrite(&v, 4, 1, f); };
  auto u16 = [&](uint16_t v) { std::fwrite(&v, 2, 1, f); };
  std::fwrite("RIFF", 1, 4, f);
  u32(36 + n * 4);
  std::fwrite("WAVEfmt ", 1, 8, f);
  u32(16);
  u16(1);
  u16(2);
  u32(rate);
  u32(rate * 4);
  u16(4);
  u16(16);
  std::fwrite("data", 1, 4, f);
  u32(n * 4);
  std::vector<int16_t> buf;
  for (uint32_t i = 0; i < n;) {
    buf.clear();
    for (uint32_t k = 0; k < 65536 && i < n; ++k, ++i) {
      const double t = static_cast<double>(i) / rate;
      buf.push_back(static_cast<int16_t>(8000 * std::sin(2 * std::numbers::pi * 440 * t)));
      buf.push_back(static_cast<int16_t>(
          6000 * std::sin(2 * std::numbers::pi * (200 + 50 * std::fmod(t, 60)) * t)));
    }
    std::fwrite(buf.data(), 2, buf.size(), f);
  }
  std::fclose(f);
  return path;
}

void BM_DecodeAudio60sStereoTo16k(benchmark::State& state) {
  const auto path = MakeWav(60);
  for (auto _ : state) {
    auto r = media::DecodeAudio(path, 16000.0);
    if (!r.ok()) state.SkipWithError(r.status().ToString().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.counters["x_realtime"] = benchmark::Counter(60.0 * static_cast<double>(state.iterations()),
                                                    benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DecodeAudio60sStereoTo16k)->Unit(benchmark::kMillisecond);

void BM_ResampleAudio60s(benchmark::State& state) {
  Waveform in;
  in.sample_rate_hz = static_cast<double>(state.range(0));
  in.samples.resize(static_cast<size_t>(60 * state.range(0)));
  for (size_t i = 0; i < in.samples.size(); ++i)
    in.samples[i] = static_cast<float>(std::sin(0.01 * i));
  for (auto _ : state) {
    auto r = media::ResampleAudio(in, 16000.0);
    benchmark::DoNotOptimize(r);
  }
  state.counters["x_realtime"] = benchmark::Counter(60.0 * static_cast<double>(state.iterations()),
                                                    benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ResampleAudio60s)->Arg(22050)->Arg(44100)->Arg(48000)->Unit(benchmark::kMillisecond);

void BM_Mp4Writer100Frames720p(benchmark::State& state) {
  std::vector<ImageU8> frames(10);
  for (int i = 0; i < 10; ++i) MakeFrame(1280, 720, i * 10, frames[static_cast<size_t>(i)]);
  media::Mp4Options opt;
  opt.width = 1280;
  opt.height = 720;
  const auto out = BenchDir() / "bm.mp4";
  for (auto _ : state) {
    auto w = media::Mp4Writer::Create(out, opt, nullptr);
    if (!w.ok()) {
      state.SkipWithError(w.status().ToString().c_str());
      break;
    }
    for (int i = 0; i < 100; ++i) (void)(*w)->AddFrame(frames[static_cast<size_t>(i % 10)]);
    (void)(*w)->Finish();
  }
  state.counters["fps"] = benchmark::Counter(100.0 * static_cast<double>(state.iterations()),
                                             benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Mp4Writer100Frames720p)->Unit(benchmark::kMillisecond)->Iterations(2);

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int RunDecode(const char* file, double rate) {
  const double t0 = Now();
  auto r = media::DecodeAudio(file, rate);
  const double t1 = Now();
  if (!r.ok()) {
    std::fprintf(stderr, "%s\n", r.status().ToString().c_str());
    return 2;
  }
  std::printf(
      "decoded %s: %.3f s of audio -> %lld samples at %g Hz (%.1f MB) in %.3f s = %.0fx real "
      "time\n",
      file, r->info.duration_s, static_cast<long long>(r->wave.size()), r->wave.sample_rate_hz,
      r->wave.size() * 4.0 / 1e6, t1 - t0, r->info.duration_s / (t1 - t0));
  return 0;
}

int RunMakeFrames(const char* file, int n, int w, int h) {
  std::FILE* f = std::fopen(file, "wb");
  if (!f) return 2;
  ImageU8 frame;
  for (int i = 0; i < n; ++i) {
    MakeFrame(w, h, i, frame);
    if (std::fwrite(frame.data.data(), 1, frame.data.size(), f) != frame.data.size()) return 2;
  }
  return std::fclose(f) == 0 ? 0 : 2;
}

int RunEncode(const char* file, int n, int w, int h, const char* out) {
  std::FILE* f = std::fopen(file, "rb");
  if (!f) return 2;
  media::Mp4Options opt;
  opt.width = w;
  opt.height = h;
  const double t0 = Now();
  auto writer = media::Mp4Writer::Create(out, opt, nullptr);
  if (!writer.ok()) {
    std::fprintf(stderr, "%s\n", writer.status().ToString().c_str());
    return 2;
  }
  ImageU8 frame(w, h);
  for (int i = 0; i < n; ++i) {
    if (std::fread(frame.data.data(), 1, frame.data.size(), f) != frame.data.size()) return 2;
    auto s = (*writer)->AddFrame(frame);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.ToString().c_str());
      return 2;
    }
  }
  auto s = (*writer)->Finish();
  std::fclose(f);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.ToString().c_str());
    return 2;
  }
  const double t1 = Now();
  std::printf("encoded %d frames %dx%d in %.3f s = %.1f fps\n", n, w, h, t1 - t0, n / (t1 - t0));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "--decode") == 0)
    return RunDecode(argv[2], std::atof(argv[3]));
  if (argc >= 6 && std::strcmp(argv[1], "--make-frames") == 0) {
    return RunMakeFrames(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atoi(argv[5]));
  }
  if (argc >= 7 && std::strcmp(argv[1], "--encode") == 0) {
    return RunEncode(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atoi(argv[5]), argv[6]);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
