// Mp4Writer round trips, read back with ProbeMedia / ReadVideoFrames / DecodeAudio.
#include "media/mp4_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <thread>

#include "media/audio.h"
#include "media/video_reader.h"
#include "media/yuv.h"
#include "tests/common/test_support.h"
#include "tests/media/media_test_util.h"

namespace headwarp::media {
namespace {

using headwarp::testing::TempDir;

// A gradient with a white 16x16 square at x = 4 * i: each frame differs, and its index can be
// read back from the square's position.
ImageU8 TestFrame(int w, int h, int i) {
  ImageU8 f(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = f.at(x, y);
      p[0] = static_cast<uint8_t>(40 + 150 * x / w);
      p[1] = static_cast<uint8_t>(60 + 120 * y / h);
      p[2] = 90;
    }
  }
  const int x0 = (4 * i) % (w - 16), y0 = h / 2 - 8;
  for (int y = y0; y < y0 + 16; ++y) {
    for (int x = x0; x < x0 + 16; ++x) {
      uint8_t* p = f.at(x, y);
      p[0] = p[1] = p[2] = 250;
    }
  }
  return f;
}

// Speech-like test audio: three partials with a 3 Hz amplitude modulation (a pure tone would
// correlate well at the wrong lag too).
Waveform TestAudio(double rate_hz, double duration_s) {
  Waveform w;
  w.sample_rate_hz = rate_hz;
  const auto n = static_cast<int64_t>(std::llround(rate_hz * duration_s));
  w.samples.resize(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    const double env = 0.5 + 0.4 * std::sin(2 * std::numbers::pi * 3.0 * t);
    w.samples[i] =
        static_cast<float>(env * (0.3 * std::sin(2 * std::numbers::pi * 220.0 * t) +
                                  0.15 * std::sin(2 * std::numbers::pi * 710.0 * t + 1.0) +
                                  0.08 * std::sin(2 * std::numbers::pi * 1830.0 * t + 2.0)));
  }
  return w;
}

// Test frames 0 .. frames - 1, then Finish().
Status WriteFrames(Mp4Writer& writer, const Mp4Options& opt, int frames) {
  for (int i = 0; i < frames; ++i)
    HW_RETURN_IF_ERROR(writer.AddFrame(TestFrame(opt.width, opt.height, i)));
  return writer.Finish();
}

Status WriteVideo(const std::filesystem::path& path, const Mp4Options& opt, const Waveform* audio,
                  int frames) {
  HW_ASSIGN_OR_RETURN(auto writer, Mp4Writer::Create(path, opt, audio));
  return WriteFrames(*writer, opt, frames);
}

bool Exists(const std::filesystem::path& p) { return std::filesystem::exists(p); }

TEST(Mp4Writer, RoundTripTwoSecondsOfFramesAndAudio) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 320;
  opt.height = 240;
  opt.fps = 25;
  const Waveform audio = TestAudio(48000, 2.0);
  const auto path = dir / "out" / "a.mp4";  // parent directory is created
  ASSERT_TRUE(WriteVideo(path, opt, &audio, 50).ok());
  EXPECT_TRUE(Exists(path));
  EXPECT_FALSE(Exists(path.string() + ".part"));

  auto info = ProbeMedia(path);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_TRUE(info->faststart);
  const StreamInfo* v = info->FirstOf(StreamType::kVideo);
  const StreamInfo* a = info->FirstOf(StreamType::kAudio);
  ASSERT_NE(v, nullptr);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(v->codec, "h264");
  EXPECT_EQ(v->pixel_format, "yuv420p");
  EXPECT_EQ(v->color_space, "bt709");
  EXPECT_EQ(v->width, 320);
  EXPECT_EQ(v->height, 240);
  EXPECT_DOUBLE_EQ(v->frame_rate_hz, 25.0);
  EXPECT_EQ(v->frame_count, 50);
  EXPECT_NEAR(v->duration_s, 2.0, 1e-6);
  EXPECT_EQ(a->codec, "aac");
  EXPECT_EQ(a->sample_rate_hz, 48000.0);
  EXPECT_EQ(a->channels, 1);
  EXPECT_NEAR(a->duration_s, v->duration_s, 1.0 / 25.0);

  // Frames come back in order and close to what went in (CRF 20 on flat content).
  int count = 0;
  Status s = ReadVideoFrames(path, [&](int i, const ImageU8& f) -> Status {
    EXPECT_EQ(i, count);
    ++count;
    const ImageU8 ref = TestFrame(320, 240, i);
    EXPECT_EQ(f.width, 320);
    EXPECT_EQ(f.height, 240);
    double err = 0;
    for (size_t k = 0; k < f.data.size(); ++k) err += std::abs(int(f.data[k]) - int(ref.data[k]));
    EXPECT_LT(err / static_cast<double>(f.data.size()), 3.0) << "frame " << i;
    // The square's centre pixel is white: this frame is frame i, not a neighbour.
    const int x0 = (4 * i) % (320 - 16);
    EXPECT_GT(f.at(x0 + 8, 120)[0], 220) << "frame " << i;
    EXPECT_LT(f.at((x0 + 8 + 160) % 300, 100)[0], 200);
    return Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(count, 50);

  // The audio matches the input after the encoder delay (the edit list removes the priming,
  // so the best lag is at or near zero).
  auto back = DecodeAudio(path, 0.0);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->wave.sample_rate_hz, 48000.0);
  EXPECT_NEAR(static_cast<double>(back->wave.size()), 96000.0, 1024.0);
  // Find the lag on a 0.2 s excerpt (cheap under ASan), then correlate the whole signal.
  const std::vector<float> excerpt(audio.samples.begin() + 48000, audio.samples.begin() + 57600);
  double best = -1;
  int64_t best_lag = 0;
  for (int64_t lag = -2048; lag <= 2048; ++lag) {
    const double c = testing::Correlation(excerpt, back->wave.samples, 48000 + lag);
    if (c > best) {
      best = c;
      best_lag = lag;
    }
  }
  EXPECT_GT(testing::Correlation(audio.samples, back->wave.samples, best_lag), 0.99);
  EXPECT_LE(std::abs(best_lag), 2) << "audio is shifted by " << best_lag << " samples";
}

TEST(Mp4Writer, AudioIsCutOrPaddedToTheVideoDuration) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 64;
  opt.fps = 25;
  for (const double audio_s : {0.4, 3.0}) {
    const Waveform audio = TestAudio(44100, audio_s);
    const auto path = dir / ("cut" + std::to_string(audio_s) + ".mp4");
    ASSERT_TRUE(WriteVideo(path, opt, &audio, 25).ok());  // 1 s of video
    auto info = ProbeMedia(path);
    ASSERT_TRUE(info.ok());
    const double vd = info->FirstOf(StreamType::kVideo)->duration_s;
    const double ad = info->FirstOf(StreamType::kAudio)->duration_s;
    EXPECT_NEAR(vd, 1.0, 1e-6);
    EXPECT_NEAR(ad, vd, 1.0 / 25.0) << "audio of " << audio_s << " s";
    auto back = DecodeAudio(path, 0.0);
    ASSERT_TRUE(back.ok());
    EXPECT_NEAR(back->info.duration_s, 1.0, 1024.0 / 44100.0);
    if (audio_s < 1.0) {
      // Padded with silence after 0.4 s.
      double e = 0;
      for (int64_t i = 22050; i < 44100 && i < back->wave.size(); ++i) {
        e += back->wave.samples[i] * back->wave.samples[i];
      }
      EXPECT_LT(e, 1e-3);
    }
  }
}

TEST(Mp4Writer, ResamplesRatesAacCannotEncodeAndHandlesFractionalFps) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 96;
  opt.height = 64;
  opt.fps = 30000.0 / 1001.0;
  const Waveform audio = TestAudio(20000, 1.0);  // the FDA recordings' rate
  ASSERT_TRUE(WriteVideo(dir / "b.mp4", opt, &audio, 30).ok());
  auto info = ProbeMedia(dir / "b.mp4");
  ASSERT_TRUE(info.ok());
  const StreamInfo* v = info->FirstOf(StreamType::kVideo);
  const StreamInfo* a = info->FirstOf(StreamType::kAudio);
  EXPECT_EQ(a->sample_rate_hz, 22050.0);
  EXPECT_NEAR(v->frame_rate_hz, 29.97, 0.001);
  EXPECT_EQ(v->frame_count, 30);
  EXPECT_NEAR(v->duration_s, 30 * 1001.0 / 30000.0, 1e-3);
  EXPECT_NEAR(a->duration_s, v->duration_s, 1001.0 / 30000.0);
}

TEST(Mp4Writer, OddSizeIsRejectedWithoutAFile) {
  TempDir dir;
  for (const auto& [w, h] : {std::pair{321, 240}, std::pair{320, 241}, std::pair{0, 240}}) {
    Mp4Options opt;
    opt.width = w;
    opt.height = h;
    auto r = Mp4Writer::Create(dir / "odd.mp4", opt, nullptr);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(r.status().message().find("even"), std::string::npos);
    EXPECT_FALSE(Exists(dir / "odd.mp4"));
    EXPECT_FALSE(Exists(dir / "odd.mp4.part"));
  }
}

TEST(Mp4Writer, NanAudioIsRejectedWithoutAFile) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 64;
  Waveform audio = TestAudio(16000, 1.0);
  audio.samples[4000] = std::nanf("");
  auto r = Mp4Writer::Create(dir / "nan.mp4", opt, &audio);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidInput);
  EXPECT_NE(r.status().message().find("sample 4000"), std::string::npos) << r.status().ToString();
  EXPECT_FALSE(Exists(dir / "nan.mp4"));
  EXPECT_FALSE(Exists(dir / "nan.mp4.part"));
}

TEST(Mp4Writer, DestroyedWithoutFinishLeavesNothingAndKeepsAnOldFile) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 64;
  const Waveform audio = TestAudio(16000, 1.0);
  {
    auto w = Mp4Writer::Create(dir / "gone.mp4", opt, &audio);
    ASSERT_TRUE(w.ok());
    for (int i = 0; i < 10; ++i) ASSERT_TRUE((*w)->AddFrame(TestFrame(64, 64, i)).ok());
    EXPECT_TRUE(Exists(dir / "gone.mp4.part"));
  }
  EXPECT_FALSE(Exists(dir / "gone.mp4"));
  EXPECT_FALSE(Exists(dir / "gone.mp4.part"));

  headwarp::testing::WriteText(dir / "old.mp4", "previous run");
  {
    auto w = Mp4Writer::Create(dir / "old.mp4", opt, nullptr);
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE((*w)->AddFrame(TestFrame(64, 64, 0)).ok());
  }
  std::ifstream in(dir / "old.mp4");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "previous run");
}

TEST(Mp4Writer, MisuseGivesErrors) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 64;
  auto w = Mp4Writer::Create(dir / "m.mp4", opt, nullptr);
  ASSERT_TRUE(w.ok());
  const Status wrong = (*w)->AddFrame(TestFrame(64, 32, 0));
  EXPECT_EQ(wrong.code(), StatusCode::kInvalidInput);
  EXPECT_NE(wrong.message().find("64x32"), std::string::npos);
  // No frames: Finish fails and leaves nothing.
  EXPECT_EQ((*w)->Finish().code(), StatusCode::kInvalidInput);
  EXPECT_FALSE(Exists(dir / "m.mp4"));
  EXPECT_EQ((*w)->Finish().code(), StatusCode::kInternal);
  EXPECT_EQ((*w)->AddFrame(TestFrame(64, 64, 0)).code(), StatusCode::kInternal);

  opt.preset = "warp-speed";
  auto bad = Mp4Writer::Create(dir / "p.mp4", opt, nullptr);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("warp-speed"), std::string::npos);
  EXPECT_FALSE(Exists(dir / "p.mp4.part"));
}

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A frame that differs from TestFrame in colour, so a swapped or shifted tile shows.
ImageU8 OtherFrame(int w, int h, int i) {
  ImageU8 f = TestFrame(w, h, i + 3);
  for (size_t k = 0; k < f.data.size(); k += 3) std::swap(f.data[k], f.data[k + 2]);
  return f;
}

// WriteVideo with the audio of a shared track.
Status WriteWithTrack(const std::filesystem::path& path, const Mp4Options& opt,
                      std::shared_ptr<AacTrack> track, int frames) {
  HW_ASSIGN_OR_RETURN(auto writer, Mp4Writer::CreateWithTrack(path, opt, std::move(track)));
  return WriteFrames(*writer, opt, frames);
}

// render-compare's files of a segment share one AAC encode: each file must come out byte for
// byte as it would with its own encoder, whichever writer encodes which packet. Superfast,
// as render-compare: at this size libx264's MB-tree (veryfast and slower) reads uninitialised
// memory and its bytes can change from writer to writer (docs/render_compare.md).
TEST(Mp4Writer, SharedAudioTrackWritesTheSameBytesAsSeparateEncodes) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 96;
  opt.height = 64;
  opt.threads = 1;
  opt.preset = "superfast";
  opt.audio_rate_hz = 48000;  // resampled from 22.05 kHz, as render-compare does
  const Waveform audio = TestAudio(22050, 2.5);
  const int frames = 53;  // 2.12 s: the audio ends inside an AAC frame and is cut
  ASSERT_TRUE(WriteVideo(dir / "own.mp4", opt, &audio, frames).ok());

  auto track = AacTrack::Create("test audio", audio, opt);
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  EXPECT_EQ((*track)->sample_rate_hz(), 48000);
  // Two files on other threads and one on this thread, all at once.
  Status sa, sb;
  std::thread ta([&] { sa = WriteWithTrack(dir / "a.mp4", opt, *track, frames); });
  std::thread tb([&] { sb = WriteWithTrack(dir / "b.mp4", opt, *track, frames); });
  const Status sc = WriteWithTrack(dir / "c.mp4", opt, *track, frames);
  ta.join();
  tb.join();
  ASSERT_TRUE(sa.ok() && sb.ok() && sc.ok()) << sa.ToString() << sb.ToString() << sc.ToString();

  const std::string own = ReadBytes(dir / "own.mp4");
  ASSERT_GT(own.size(), 10000u);
  for (const char* f : {"a.mp4", "b.mp4", "c.mp4"}) EXPECT_TRUE(ReadBytes(dir / f) == own) << f;
  auto info = ProbeMedia(dir / "b.mp4");
  ASSERT_TRUE(info.ok());
  EXPECT_NEAR(info->FirstOf(StreamType::kAudio)->duration_s, frames / 25.0, 1.0 / 25);
  // And the audio is there: it decodes to the test signal's energy.
  auto back = DecodeAudio(dir / "c.mp4", 0.0);
  ASSERT_TRUE(back.ok());
  double e = 0;
  for (float v : back->wave.samples) e += v * v;
  EXPECT_GT(e / back->wave.samples.size(), 0.01);
}

TEST(Mp4Writer, FilesSharingAnAudioTrackMustEndTogether) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 64;
  opt.height = 64;
  const Waveform audio = TestAudio(48000, 2.0);
  auto track = AacTrack::Create("test audio", audio, opt);
  ASSERT_TRUE(track.ok());
  ASSERT_TRUE(WriteWithTrack(dir / "first.mp4", opt, *track, 25).ok());
  const Status s = WriteWithTrack(dir / "second.mp4", opt, *track, 30);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput) << s.ToString();
  EXPECT_NE(s.message().find("end at different samples"), std::string::npos) << s.ToString();
  EXPECT_TRUE(Exists(dir / "first.mp4"));
  EXPECT_FALSE(Exists(dir / "second.mp4"));
  EXPECT_FALSE(Exists(dir / "second.mp4.part"));
  // Bad audio fails before any file exists, as with a writer's own audio.
  Waveform bad = audio;
  bad.samples[100] = std::nanf("");
  EXPECT_EQ(AacTrack::Create("bad audio", bad, opt).status().code(), StatusCode::kInvalidInput);
}

TEST(Mp4Writer, OneConvertedTileEncodesToTheSameBytesAsItsRgbFrame) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 96;
  opt.height = 64;
  opt.threads = 1;
  ASSERT_TRUE(WriteVideo(dir / "rgb.mp4", opt, nullptr, 12).ok());
  {
    auto w = Mp4Writer::Create(dir / "yuv.mp4", opt, nullptr);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    YuvConverter conv;
    Yuv420Frame yuv;
    for (int i = 0; i < 12; ++i) {
      ASSERT_TRUE(conv.Convert(TestFrame(opt.width, opt.height, i), &yuv).ok());
      ASSERT_TRUE((*w)->AddFrameTiles({&yuv}).ok());
    }
    ASSERT_TRUE((*w)->Finish().ok());
  }
  const std::string a = ReadBytes(dir / "rgb.mp4"), b = ReadBytes(dir / "yuv.mp4");
  ASSERT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == b) << "sizes " << a.size() << " and " << b.size();
}

TEST(Mp4Writer, TwoTilesShowEachFrameOnItsSide) {
  // Lossless H.264 (crf 0): the decoded halves of the pair must equal the decoded single
  // videos of each side, except next to the seam where the decoder's chroma upsampling reads
  // both tiles.
  TempDir dir;
  constexpr int kW = 64, kH = 48, kFrames = 5;
  Mp4Options single;
  single.width = kW;
  single.height = kH;
  single.crf = 0;
  single.threads = 1;
  Mp4Options pair = single;
  pair.width = 2 * kW;
  auto left = Mp4Writer::Create(dir / "left.mp4", single, nullptr);
  auto right = Mp4Writer::Create(dir / "right.mp4", single, nullptr);
  auto both = Mp4Writer::Create(dir / "pair.mp4", pair, nullptr);
  ASSERT_TRUE(left.ok() && right.ok() && both.ok());
  YuvConverter conv;
  Yuv420Frame l, r;
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(conv.Convert(TestFrame(kW, kH, i), &l).ok());
    ASSERT_TRUE(conv.Convert(OtherFrame(kW, kH, i), &r).ok());
    ASSERT_TRUE((*left)->AddFrameTiles({&l}).ok());
    ASSERT_TRUE((*right)->AddFrameTiles({&r}).ok());
    ASSERT_TRUE((*both)->AddFrameTiles({&l, &r}).ok());
  }
  ASSERT_TRUE((*left)->Finish().ok() && (*right)->Finish().ok() && (*both)->Finish().ok());

  std::vector<ImageU8> lf, rf;
  ASSERT_TRUE(ReadVideoFrames(dir / "left.mp4", [&](int, const ImageU8& f) {
                lf.push_back(f);
                return Status::Ok();
              }).ok());
  ASSERT_TRUE(ReadVideoFrames(dir / "right.mp4", [&](int, const ImageU8& f) {
                rf.push_back(f);
                return Status::Ok();
              }).ok());
  int compared = 0, mismatched = 0;
  const Status read = ReadVideoFrames(dir / "pair.mp4", [&](int i, const ImageU8& f) {
    if (f.width != 2 * kW || f.height != kH || i >= kFrames) {
      return Internal("unexpected frame " + std::to_string(i));
    }
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < 2 * kW; ++x) {
        if (std::abs(x - kW) <= 2) continue;  // the seam
        const uint8_t* want = x < kW ? lf[i].at(x, y) : rf[i].at(x - kW, y);
        for (int c = 0; c < 3; ++c) mismatched += f.at(x, y)[c] != want[c];
        ++compared;
      }
    }
    return Status::Ok();
  });
  ASSERT_TRUE(read.ok()) << read.ToString();
  ASSERT_EQ(lf.size(), static_cast<size_t>(kFrames));
  ASSERT_EQ(rf.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(compared, kFrames * kH * (2 * kW - 5));
  EXPECT_EQ(mismatched, 0);
}

TEST(Mp4Writer, TilesOfTheWrongSizeAreRejected) {
  TempDir dir;
  Mp4Options opt;
  opt.width = 128;
  opt.height = 64;
  auto w = Mp4Writer::Create(dir / "t.mp4", opt, nullptr);
  ASSERT_TRUE(w.ok());
  YuvConverter conv;
  Yuv420Frame half, short_tile;
  ASSERT_TRUE(conv.Convert(TestFrame(64, 64, 0), &half).ok());
  ASSERT_TRUE(conv.Convert(TestFrame(64, 32, 0), &short_tile).ok());
  const Status narrow = (*w)->AddFrameTiles({&half});
  EXPECT_EQ(narrow.code(), StatusCode::kInvalidInput);
  EXPECT_NE(narrow.message().find("64 pixels wide"), std::string::npos) << narrow.ToString();
  EXPECT_EQ((*w)->AddFrameTiles({&half, &short_tile}).code(), StatusCode::kInvalidInput);
  EXPECT_EQ(conv.Convert(TestFrame(63, 64, 0), &half).code(), StatusCode::kInvalidInput);
  EXPECT_TRUE((*w)->AddFrameTiles({&half, &half}).ok());
  EXPECT_TRUE((*w)->Finish().ok());
  EXPECT_EQ((*w)->frames_added(), 1);
}

}  // namespace
}  // namespace headwarp::media
