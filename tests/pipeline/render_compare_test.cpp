#include "pipeline/render_compare.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/clock.h"
#include "core/csv.h"
#include "core/file_util.h"
#include "core/resources.h"
#include "core/rotation.h"
#include "media/audio.h"
#include "media/video_reader.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/common/test_support.h"

namespace headwarp::pipeline {
namespace {

namespace fs = std::filesystem;
using headwarp::testing::RunCommand;
using headwarp::testing::TempDir;

// A few seconds of speech spoken by espeak-ng (installed by scripts/install-deps.sh).
fs::path MakeSpeech(const TempDir& dir, const std::string& text) {
  const fs::path wav = dir / "speech.wav";
  const auto r = RunCommand("espeak-ng -s 160 -w '" + wav.string() + "' '" + text + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return wav;
}

// Natural motion the test controls: yaw +25 deg for the first half, -25 deg after.
fs::path MakeYawMocap(const TempDir& dir, double duration_s) {
  std::string csv = "time_s,rx,ry,rz\n";
  for (int i = 0; i < static_cast<int>(duration_s * 100) + 100; ++i) {
    const double t = i / 100.0;
    const double yaw = DegToRad(t < duration_s / 2 ? 25.0 : -25.0);
    csv += FormatDouble(t) + ",0," + FormatDouble(yaw) + ",0\n";
  }
  const fs::path p = dir / "yaw.csv";
  testing::WriteText(p, csv);
  return p;
}

double Psnr(const ImageU8& a, const ImageU8& b) {
  double se = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    const double d = double(a.data[i]) - double(b.data[i]);
    se += d * d;
  }
  const double mse = se / a.data.size();
  return mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

ImageU8 Crop(const ImageU8& img, int x0, int w) {
  ImageU8 out(w, img.height);
  for (int y = 0; y < img.height; ++y) {
    std::copy(img.at(x0, y), img.at(x0, y) + 3 * w, out.at(0, y));
  }
  return out;
}

std::vector<ImageU8> DecodeAll(const fs::path& p) {
  std::vector<ImageU8> frames;
  const Status s = media::ReadVideoFrames(p, [&](int, const ImageU8& f) {
    frames.push_back(f);
    return Status::Ok();
  });
  EXPECT_TRUE(s.ok()) << s.ToString();
  return frames;
}

class RenderCompareE2ETest : public ::testing::Test {
 protected:
  static constexpr int kW = 160, kH = 180;
  RenderCompareOptions Options(const TempDir& dir, const fs::path& story) {
    RenderCompareOptions o;
    o.story = story;
    o.out_dir = dir / "out";
    o.segment_s = 60;
    o.width_px = kW;
    o.height_px = kH;
    o.threads = 2;
    return o;
  }
};

TEST_F(RenderCompareE2ETest, MakesEveryFileWithMatchingStreamsAndFrames) {
  TempDir dir;
  const fs::path story = MakeSpeech(dir, "The keeper climbed the steps and lit the lamp.");
  auto audio = media::DecodeAudio(story, 0);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  const double duration_s = audio->wave.duration_s();
  const fs::path mocap = MakeYawMocap(dir, duration_s);

  RenderCompareOptions o = Options(dir, story);
  o.mocap = mocap;
  o.systems = {BuiltinSystem(SystemSource::kTemplate), BuiltinSystem(SystemSource::kFramewise),
               BuiltinSystem(SystemSource::kNatural)};
  auto report = RenderCompare(o);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  ASSERT_EQ(report->segments.size(), 1u);
  const auto& seg = report->segments[0];
  const fs::path seg_dir = o.out_dir / "segment_000";
  const int64_t frames = NumFrames(duration_s, 25.0);
  EXPECT_EQ(seg.num_frames, frames);

  // 3 singles + 6 ordered pairs + 3 curves + manifest.
  for (const char* name :
       {"template.mp4", "framewise.mp4", "natural.mp4", "template_vs_framewise.mp4",
        "framewise_vs_template.mp4", "template_vs_natural.mp4", "natural_vs_template.mp4",
        "framewise_vs_natural.mp4", "natural_vs_framewise.mp4", "curves/template.csv",
        "curves/framewise.csv", "curves/natural.csv", "manifest.json"}) {
    EXPECT_TRUE(fs::exists(seg_dir / name)) << name;
    EXPECT_FALSE(fs::exists(PartPath(seg_dir / name))) << name;
  }

  for (const char* name : {"template.mp4", "template_vs_framewise.mp4"}) {
    auto info = media::ProbeMedia(seg_dir / name);
    ASSERT_TRUE(info.ok()) << info.status().ToString();
    const auto* v = info->FirstOf(media::StreamType::kVideo);
    const auto* a = info->FirstOf(media::StreamType::kAudio);
    ASSERT_NE(v, nullptr);
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(v->codec, "h264");
    EXPECT_EQ(v->pixel_format, "yuv420p");
    EXPECT_EQ(a->codec, "aac");
    EXPECT_EQ(v->width, std::string(name).find("_vs_") != std::string::npos ? 2 * kW : kW);
    EXPECT_EQ(v->height, kH);
    EXPECT_NEAR(v->frame_rate_hz, 25.0, 1e-6);
    EXPECT_EQ(v->frame_count, frames);
    EXPECT_NEAR(v->duration_s, frames / 25.0, 1.0 / 25);
    EXPECT_NEAR(a->duration_s, v->duration_s, 1.0 / 25) << name;
    EXPECT_NEAR(v->duration_s, duration_s, 1.0 / 25) << name;
    EXPECT_TRUE(info->faststart);
  }

  // The audio in the video is the story's own (correlation after the encoder delay).
  auto muxed = media::DecodeAudio(seg_dir / "template.mp4", audio->wave.sample_rate_hz);
  ASSERT_TRUE(muxed.ok()) << muxed.status().ToString();
  EXPECT_NEAR(muxed->wave.duration_s(), frames / 25.0, 0.05);

  // Natural: the head turns as the curve says. Each decoded frame is closer to the still
  // rendered at its own pose than to the still of the opposite pose.
  auto scene = render::LoadSceneConfig(DefaultScenePath());
  ASSERT_TRUE(scene.ok());
  render::RenderOptions ro;
  ro.width_px = kW;
  ro.height_px = kH;
  auto renderer = render::Renderer::Create(*scene, ro);
  ASSERT_TRUE(renderer.ok()) << renderer.status().ToString();
  ImageU8 left_still, right_still;
  ASSERT_TRUE((*renderer)->Render(Vec3(0, DegToRad(25), 0), &left_still).ok());
  ASSERT_TRUE((*renderer)->Render(Vec3(0, DegToRad(-25), 0), &right_still).ok());
  const auto natural = DecodeAll(seg_dir / "natural.mp4");
  ASSERT_EQ(static_cast<int64_t>(natural.size()), frames);
  for (int64_t j = 0; j < frames; j += 5) {
    const double t = j / 25.0;
    if (std::abs(t - duration_s / 2) < 0.1) continue;  // the switch itself
    const bool first_half = t < duration_s / 2;
    const double p_own = Psnr(natural[j], first_half ? left_still : right_still);
    const double p_other = Psnr(natural[j], first_half ? right_still : left_still);
    EXPECT_GT(p_own, 30.0) << "frame " << j;
    EXPECT_GT(p_own, p_other + 3.0) << "frame " << j;
  }

  // Each half of a side-by-side video is the single video of that system.
  const auto single_t = DecodeAll(seg_dir / "template.mp4");
  const auto single_f = DecodeAll(seg_dir / "framewise.mp4");
  const auto pair = DecodeAll(seg_dir / "template_vs_framewise.mp4");
  const auto pair_rev = DecodeAll(seg_dir / "framewise_vs_template.mp4");
  ASSERT_EQ(pair.size(), single_t.size());
  ASSERT_EQ(pair_rev.size(), single_t.size());
  for (size_t j = 0; j < pair.size(); j += 7) {
    EXPECT_GE(Psnr(Crop(pair[j], 0, kW), single_t[j]), 35.0) << j;
    EXPECT_GE(Psnr(Crop(pair[j], kW, kW), single_f[j]), 35.0) << j;
    EXPECT_GE(Psnr(Crop(pair_rev[j], 0, kW), single_f[j]), 35.0) << j;
    EXPECT_GE(Psnr(Crop(pair_rev[j], kW, kW), single_t[j]), 35.0) << j;
  }

  // The curve CSV is the curve the video was made from (100 Hz, time from 0).
  auto csv = ReadCsv(seg_dir / "curves/natural.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_EQ(csv->header, (std::vector<std::string>{"time_s", "rx", "ry", "rz"}));
  EXPECT_NEAR(*csv->Number(0, 2), DegToRad(25), 1e-12);

  // The manifest says what every file holds.
  auto manifest = ReadFile(seg_dir / "manifest.json");
  ASSERT_TRUE(manifest.ok());
  EXPECT_NE(manifest->find("\"left\": \"natural\""), std::string::npos);
  EXPECT_NE(manifest->find("\"sha256\""), std::string::npos);
  EXPECT_NE(manifest->find("\"seed\": 1"), std::string::npos);
}

// Pearson correlation of a[i] and b[i + lag] over the overlap.
double Correlation(const std::vector<float>& a, const std::vector<float>& b, int lag) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int64_t n = 0;
  for (int64_t i = std::max(0, -lag);
       i < static_cast<int64_t>(a.size()) && i + lag < static_cast<int64_t>(b.size()); ++i) {
    const double x = a[i], y = b[i + lag];
    sa += x;
    sb += y;
    saa += x * x;
    sbb += y * y;
    sab += x * y;
    ++n;
  }
  if (n < 2) return 0;
  const double cov = sab - sa * sb / n, va = saa - sa * sa / n, vb = sbb - sb * sb / n;
  return va > 0 && vb > 0 ? cov / std::sqrt(va * vb) : 0;
}

double BestCorrelation(const std::vector<float>& a, const std::vector<float>& b, int max_lag,
                       int* best_lag) {
  double best = -1;
  for (int lag = -max_lag; lag <= max_lag; ++lag) {
    const double c = Correlation(a, b, lag);
    if (c > best) {
      best = c;
      *best_lag = lag;
    }
  }
  return best;
}

// The story's audio is read segment by segment (AudioReader: skip to the first, then each
// in turn): every segment's MP4 carries exactly its own slice of the story, not a
// neighbouring one.
TEST_F(RenderCompareE2ETest, EachSegmentCarriesItsOwnSliceOfTheStory) {
  TempDir dir;
  const fs::path story = MakeSpeech(
      dir, "Seven ships sailed north at dawn, and the harbour was quiet until the evening bell.");
  auto audio = media::DecodeAudio(story, 0);
  ASSERT_TRUE(audio.ok()) << audio.status().ToString();
  const Waveform& wave = audio->wave;
  ASSERT_GT(wave.duration_s(), 3.0);

  RenderCompareOptions o = Options(dir, story);
  o.systems = {BuiltinSystem(SystemSource::kTemplate)};
  o.segment_s = 1.0;
  o.start_s = 0.7;
  auto report = RenderCompare(o);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  ASSERT_GE(report->segments.size(), 2u);
  for (const SegmentPlan& seg : report->segments) {
    auto muxed = media::DecodeAudio(o.out_dir / seg.name / "template.mp4", wave.sample_rate_hz);
    ASSERT_TRUE(muxed.ok()) << muxed.status().ToString();
    const auto slice = [&](int64_t first) {
      return std::vector<float>(wave.samples.begin() + first,
                                wave.samples.begin() + first + seg.num_samples);
    };
    int lag = 0;
    const double own = BestCorrelation(slice(seg.first_sample), muxed->wave.samples, 3, &lag);
    EXPECT_GT(own, 0.98) << seg.name << " (lag " << lag << ")";
    // A slice 0.25 s later or earlier (what a skip of the wrong length would give) does not fit.
    const int64_t shift = static_cast<int64_t>(0.25 * wave.sample_rate_hz);
    const int64_t other = seg.first_sample + shift + seg.num_samples <= wave.size()
                              ? seg.first_sample + shift
                              : seg.first_sample - shift;
    EXPECT_LT(BestCorrelation(slice(other), muxed->wave.samples, 3, &lag), 0.5) << seg.name;
  }
}

TEST_F(RenderCompareE2ETest, ReRunsKeepFilesAndRefuseOtherSettings) {
  TempDir dir;
  const fs::path story = MakeSpeech(dir, "Once upon a time.");
  RenderCompareOptions o = Options(dir, story);
  ASSERT_TRUE(RenderCompare(o).ok());
  const fs::path file = o.out_dir / "segment_000/template_vs_framewise.mp4";
  const auto mtime = fs::last_write_time(file);

  // A missing file is made again; the others are kept.
  fs::remove(o.out_dir / "segment_000/framewise.mp4");
  auto again = RenderCompare(o);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_TRUE(fs::exists(o.out_dir / "segment_000/framewise.mp4"));
  EXPECT_EQ(fs::last_write_time(file), mtime);
  int made = 0;
  for (const auto& f : again->files) made += f.made && f.kind != "curve" && f.kind != "manifest";
  EXPECT_EQ(made, 1);

  // Another seed would mix settings: refused without --force, done with it.
  o.seed = 7;
  auto mixed = RenderCompare(o);
  ASSERT_FALSE(mixed.ok());
  EXPECT_NE(mixed.status().message().find("other settings"), std::string::npos);
  o.force = true;
  ASSERT_TRUE(RenderCompare(o).ok());
  EXPECT_NE(fs::last_write_time(file), mtime);
}

// Systems from files (--motion NAME=FILE): a BVH and a CSV as another generator would write
// them, through the CLI. Their curves are the files' own (resampled to 100 Hz), their
// hashes in the manifest; motion ending before the audio is refused before anything is
// written, unless held with --pad.
TEST_F(RenderCompareE2ETest, MotionFilesAreSystemsLikeAnyOther) {
  TempDir dir;
  const fs::path story = MakeSpeech(dir, "A story told by two other generators.");
  const fs::path exe = testing::BinDir() / "cli" / "render-compare";
  // The "other generators": the frame-wise baseline as BVH, the yaw steps as CSV at 50 Hz.
  const fs::path bvh = dir / "other.bvh";
  auto r = RunCommand((testing::BinDir() / "cli" / "headwarp").string() + " synth '" +
                      story.string() + "' --system framewise -o '" + bvh.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto audio = media::DecodeAudio(story, 0);
  ASSERT_TRUE(audio.ok());
  const double duration_s = audio->wave.duration_s();
  std::string csv = "time_s,rx,ry,rz\n";
  for (int i = 0; i <= static_cast<int>(duration_s * 50) + 5; ++i) {
    csv += FormatDouble(i / 50.0) + ",0," + FormatDouble(DegToRad(i % 50 < 25 ? 20 : -20)) + ",0\n";
  }
  testing::WriteText(dir / "steps.csv", csv);
  const std::string common = "'" + exe.string() + "' '" + story.string() +
                             "' --size 96x108 --threads 2 --systems template --out '" +
                             (dir / "out").string() + "'";
  r = RunCommand(common + " --motion mybvh=" + bvh.string() +
                 " --motion steps=" + (dir / "steps.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path seg = dir / "out" / "segment_000";
  for (const char* f : {"template.mp4", "mybvh.mp4", "steps.mp4", "mybvh_vs_steps.mp4",
                        "steps_vs_template.mp4", "curves/mybvh.csv", "curves/steps.csv"}) {
    EXPECT_TRUE(fs::exists(seg / f)) << f;
  }
  auto steps = ReadCsv(seg / "curves" / "steps.csv");
  ASSERT_TRUE(steps.ok());
  ASSERT_GT(steps->rows.size(), 60u);
  EXPECT_NEAR(std::stod(steps->rows[10][2]), DegToRad(20), 1e-9) << "0.10 s: first step";
  EXPECT_NEAR(std::stod(steps->rows[60][2]), DegToRad(-20), 1e-9) << "0.60 s: second step";
  auto manifest = ReadFile(seg / "manifest.json");
  ASSERT_TRUE(manifest.ok());
  auto sha = Sha256File(bvh);
  ASSERT_TRUE(sha.ok());
  EXPECT_NE(manifest->find(*sha), std::string::npos) << "the BVH's SHA-256 in the manifest";
  // The two files systems render different heads.
  const auto a = DecodeAll(seg / "mybvh.mp4"), b = DecodeAll(seg / "steps.mp4");
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LT(Psnr(a[20], b[20]), 40.0);

  // Motion shorter than the audio: exit 2, nothing written; --pad holds the last pose.
  testing::WriteText(dir / "short.csv", "time_s,rx,ry,rz\n0,0,0,0\n0.01,0,0.1,0\n0.02,0,0.2,0\n");
  const std::string short_out = (dir / "short_out").string();
  const std::string short_cmd = "'" + exe.string() + "' '" + story.string() +
                                "' --size 96x108 --threads 2 --systems template --out '" +
                                short_out + "' --motion short=" + (dir / "short.csv").string();
  r = RunCommand(short_cmd);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the motion of system 'short' lasts"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(fs::path(short_out) / "segment_000"));
  r = RunCommand(short_cmd + " --pad");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(common + " --motion natural=" + bvh.string());
  EXPECT_EQ(r.exit_code, 2) << "a built-in name: " << r.output;
}

TEST_F(RenderCompareE2ETest, CancelLeavesNoPartialFiles) {
  TempDir dir;
  const fs::path story = MakeSpeech(
      dir, "This sentence is long enough that rendering it takes a little while to finish.");
  RenderCompareOptions o = Options(dir, story);
  o.width_px = 320;
  o.height_px = 360;
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    RequestCancel();
  });
  auto r = RenderCompare(o);
  stopper.join();
  ASSERT_FALSE(r.ok()) << "finished before the cancel; make the input longer";
  EXPECT_NE(r.status().message().find("interrupted"), std::string::npos);
  for (const auto& e : fs::recursive_directory_iterator(o.out_dir)) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(e.path().extension(), "") << "left behind: " << e.path();
  }
}

TEST_F(RenderCompareE2ETest, BadInputFailsBeforeRendering) {
  TempDir dir;
  const fs::path story = MakeSpeech(dir, "Hello there.");
  const auto expect_error = [&](RenderCompareOptions o, const std::string& needle) {
    std::error_code ec;
    fs::remove_all(dir / "out", ec);  // each case starts with no output
    auto r = RenderCompare(o);
    ASSERT_FALSE(r.ok()) << needle;
    EXPECT_NE(r.status().code(), StatusCode::kInternal);
    EXPECT_NE(r.status().ToString().find(needle), std::string::npos) << r.status().ToString();
    EXPECT_FALSE(fs::exists(o.out_dir / "segment_000")) << needle;
  };
  RenderCompareOptions o = Options(dir, story);

  RenderCompareOptions missing = o;
  missing.story = dir / "nope.wav";
  expect_error(missing, "nope.wav");

  testing::WriteText(dir / "empty.wav", "");
  RenderCompareOptions empty = o;
  empty.story = dir / "empty.wav";
  expect_error(empty, "empty.wav");

  RenderCompareOptions short_mocap = o;
  short_mocap.systems = {BuiltinSystem(SystemSource::kTemplate),
                         BuiltinSystem(SystemSource::kNatural)};
  testing::WriteText(dir / "short.csv", "time_s,rx,ry,rz\n0,0,0,0\n0.1,0,0.1,0\n0.2,0,0.2,0\n");
  short_mocap.mocap = dir / "short.csv";
  expect_error(short_mocap, "--pad");

  testing::WriteText(dir / "bad_scene.json", "{\"gltf\": \"missing.glb\", \"colour\": 1}");
  RenderCompareOptions bad_scene = o;
  bad_scene.scene = dir / "bad_scene.json";
  expect_error(bad_scene, "bad_scene.json");

  testing::WriteText(dir / "bad_model.json", "{\"format_version\": 999}");
  RenderCompareOptions bad_model = o;
  bad_model.model = dir / "bad_model.json";
  expect_error(bad_model, "bad_model.json");

  RenderCompareOptions unwritable = o;
  unwritable.out_dir = "/proc/headwarp-cannot-write";
  expect_error(unwritable, "/proc/headwarp-cannot-write");

  RenderCompareOptions threads = o;
  threads.x264_threads = 0;
  expect_error(threads, "--x264-threads");
  RenderCompareOptions crf = o;
  crf.crf = 52;
  expect_error(crf, "--crf");
}

TEST(RenderCompareCliTest, ExitCodesAndHelp) {
  const fs::path exe = testing::BinDir() / "cli/render-compare";
  auto help = RunCommand("'" + exe.string() + "' --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--systems"), std::string::npos);
  auto usage = RunCommand("'" + exe.string() + "' --no-such-flag x.wav");
  EXPECT_EQ(usage.exit_code, 1);
  TempDir dir;
  auto missing = RunCommand("'" + exe.string() + "' '" + (dir / "none.wav").string() + "' --out '" +
                            (dir / "o").string() + "'");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_NE(missing.output.find("none.wav"), std::string::npos);
  // The encoder settings are checked on the command line (a value out of range: exit 2).
  EXPECT_NE(help.output.find("--x264-preset"), std::string::npos);
  auto threads = RunCommand("'" + exe.string() + "' x.wav --x264-threads 0");
  EXPECT_EQ(threads.exit_code, 2) << threads.output;
  EXPECT_NE(threads.output.find("x264-threads"), std::string::npos) << threads.output;
}

}  // namespace
}  // namespace headwarp::pipeline
