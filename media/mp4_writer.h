// Mp4Writer: sRGB frames (+ optional mono audio) -> an H.264/AAC MP4 that browsers play.
//
//   Mp4Options opt;  opt.width = 1280;  opt.height = 720;  opt.fps = 25;
//   HW_ASSIGN_OR_RETURN(auto writer, media::Mp4Writer::Create("out/a.mp4", opt, &audio));
//   for (...) HW_RETURN_IF_ERROR(writer->AddFrame(frame));   // one at a time
//   HW_RETURN_IF_ERROR(writer->Finish());                    // renames a.mp4.part -> a.mp4
//
// Stages: AddFrame copies the frame into a small bounded queue (so memory is constant and
// the caller can render the next frame meanwhile) -> an internal encoder thread converts it
// to yuv420p with swscale using the BT.709 matrix (limited range; the stream is tagged
// BT.709 primaries/transfer/matrix) -> libx264 (preset, CRF, threads) -> the mp4 muxer.
// AddFrameTiles queues frames the caller converted already (media/yuv.h), e.g. two heads
// side by side, each converted once for all the files that show it.
// Audio is resampled to audio_rate_hz when that differs from the waveform's rate, and encoded
// with FFmpeg's native AAC encoder in frames of exactly 1024 samples (only the last may be
// shorter), interleaved with the video as frames arrive. Files that carry the same audio can
// share one AacTrack (CreateWithTrack): it is encoded once, by whichever writer first needs
// each part, and every file gets the same packets, so the bytes equal those of separate
// encodes.
//
// Duration rule: the video of N frames lasts N / fps seconds (frame i shown from i / fps).
// The audio is cut or zero-padded to exactly round(N / fps * audio_rate_hz) samples, so the
// two stream durations agree to within one AAC frame of padding in the container (< one video
// frame at any fps up to 40 at 44.1 kHz; the mp4 edit list trims the AAC priming).
//
// Timestamps are rescaled to the muxer's time bases (av_packet_rescale_ts); the moov index
// is moved to the front (+faststart). The file is written as `<final>.part` and renamed in
// Finish(); a writer destroyed without Finish() (or after an error) removes the part file
// and never touches the final name. Odd width/height, NaN/Inf audio samples and frames of the
// wrong size are InvalidInput. Use from one thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <string>

#include "core/image.h"
#include "core/status.h"
#include "core/waveform.h"
#include "media/yuv.h"

namespace headwarp::media {

struct Mp4Options {
  int width = 0;   // pixels, even
  int height = 0;  // pixels, even
  double fps = 25.0;
  int crf = 20;                     // libx264 constant rate factor, 0 (lossless) .. 51
  std::string preset = "veryfast";  // libx264 preset: ultrafast .. placebo
  int threads = 0;                  // libx264 threads; 0 = auto (x264's choice for the CPU)
  double audio_rate_hz = 0.0;       // AAC sample rate; 0 = the given waveform's rate
  int audio_bitrate = 192000;       // bits per second
  int queue_frames = 4;             // frames buffered between AddFrame and the encoder
};

// Mono audio encoded to AAC once for several MP4s (render-compare's files of one segment):
//
//   HW_ASSIGN_OR_RETURN(auto track, media::AacTrack::Create("story.wav", audio, opt));
//   HW_ASSIGN_OR_RETURN(auto a, media::Mp4Writer::CreateWithTrack("a.mp4", opt, track));
//   HW_ASSIGN_OR_RETURN(auto b, media::Mp4Writer::CreateWithTrack("b.mp4", opt, track));
//
// The writers (on any threads) take the packets up to the sample their video has reached;
// the first to need a packet encodes it. All writers of a track must end at the same sample,
// i.e. the same frame count and rate (Finish() says so otherwise). The packets stay in memory
// with the track: about 1.4 MB a minute at 192 kbit/s.
class AacTrack {
 public:
  // `name` is for messages (the audio's source). Uses options.audio_rate_hz (0 = the
  // waveform's rate, or the next rate AAC has) and options.audio_bitrate, as Mp4Writer does.
  static Result<std::shared_ptr<AacTrack>> Create(const std::string& name, const Waveform& audio,
                                                  const Mp4Options& options);
  ~AacTrack();
  AacTrack(const AacTrack&) = delete;
  AacTrack& operator=(const AacTrack&) = delete;
  int sample_rate_hz() const;

  struct Impl;  // the encoder and its packets (mp4_writer.cpp)
  Impl& impl() const { return *impl_; }

 private:
  AacTrack() = default;
  std::unique_ptr<Impl> impl_;
};

class Mp4Writer {
 public:
  // Opens `<final_path>.part` and writes the header. `audio` may be null (no audio stream);
  // it is copied, so it need not outlive the call.
  static Result<std::unique_ptr<Mp4Writer>> Create(const std::filesystem::path& final_path,
                                                   const Mp4Options& options,
                                                   const Waveform* audio);
  // The same with the audio of a shared track (may be null: no audio stream).
  static Result<std::unique_ptr<Mp4Writer>> CreateWithTrack(const std::filesystem::path& final_path,
                                                            const Mp4Options& options,
                                                            std::shared_ptr<AacTrack> audio);
  ~Mp4Writer();
  Mp4Writer(const Mp4Writer&) = delete;
  Mp4Writer& operator=(const Mp4Writer&) = delete;

  // Queues one frame (width x height, sRGB), converted on the encoder thread. Blocks while
  // the queue is full. Returns an earlier encoder error if one happened.
  Status AddFrame(const ImageU8& srgb_frame);
  // Queues one frame made of yuv420p tiles placed left to right (each the video's height,
  // widths adding up to its width): a single converted frame, or two side by side. The
  // planes are copied; same blocking and errors as AddFrame. Converted with YuvConverter,
  // a single tile encodes to the same bytes as AddFrame of its sRGB frame.
  Status AddFrameTiles(std::initializer_list<const Yuv420Frame*> tiles);
  // Flushes encoders, writes the index (faststart) and renames the part file. Call once.
  Status Finish();

  int64_t frames_added() const { return frames_added_; }
  const std::filesystem::path& final_path() const { return final_path_; }

  struct Impl;  // the FFmpeg state and the encoder thread (mp4_writer.cpp)

 private:
  Mp4Writer() = default;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path final_path_;
  int64_t frames_added_ = 0;
  bool finished_ = false;
};

}  // namespace headwarp::media
