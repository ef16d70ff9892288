// Audio decoding and resampling: any file FFmpeg reads -> mono float samples.
//
//   auto decoded = media::DecodeAudio("story.m4a", 16000.0);   // Result<DecodedAudio>
//   const Waveform& wave = decoded->wave;                      // 16 kHz mono, [-1, 1]
//
//   auto reader = media::AudioReader::Open("story.m4a", 0.0);  // source rate, streamed
//   HW_RETURN_IF_ERROR(reader->Skip(first_sample).status());   // exact: decodes, drops
//   auto segment = reader->ReadExactly(num_samples);           // Result<Waveform>
//
// Stages, in order: open the container (libavformat) -> pick the best audio stream ->
// decode packet by packet (libavcodec) -> convert to float and mix all channels to mono by
// averaging them (each channel weighted 1/channels; LFE included) -> resample to the target
// rate with libswresample's SoX engine (passband to 0.95 of the lower Nyquist, >= 100 dB
// stop band) -> trim or zero-pad the tail so that the output has exactly
// round(source_samples * target_rate_hz / source_rate_hz) samples (no length drift: sample n
// is at t = n / target_rate_hz, as in the source). Encoder priming (MP3, AAC, Opus) is
// removed as the container signals it, so sample 0 is the first sample of the recording.
//
// AudioReader runs these stages on demand, holding only a few decoded frames: memory does
// not grow with the file. DecodeAudio is AudioReader read to the end (one code path), so a
// reader's consecutive reads are DecodeAudio's output sample for sample.
//
// Errors (Status values, never exceptions): a missing file is NotFound; a directory, an
// empty file, a truncated header, bytes no demuxer recognises, a file without an audio
// stream, a stream with zero samples and non-finite float samples are InvalidInput; a codec
// this FFmpeg build cannot decode is Unsupported.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "core/waveform.h"

namespace headwarp::media {

// What the source holds, before any conversion.
struct AudioInfo {
  std::string path;
  std::string container;      // libavformat's short name, e.g. "wav", "mov,mp4,m4a,3gp,3g2,mj2"
  std::string codec;          // e.g. "pcm_s16le", "flac", "mp3", "opus", "aac"
  std::string sample_format;  // decoder output format, e.g. "s16", "s32", "flt", "fltp"
  double source_rate_hz = 0.0;
  int channels = 0;
  int bits_per_sample = 0;     // of the coded samples when the codec has one (PCM, FLAC); else 0
  int64_t source_samples = 0;  // decoded samples per channel (exact: counted by decoding)
  double duration_s = 0.0;     // source_samples / source_rate_hz
};

struct DecodedAudio {
  Waveform wave;  // mono, at the target rate (or the source rate when target_rate_hz <= 0)
  AudioInfo info;
};

// Sequential reader of the best audio stream of `path`: mono float at `target_rate_hz`
// (<= 0 keeps the source rate), with DecodeAudio's semantics, delivered in order. Reads and
// skips may have any sizes; their concatenation is DecodeAudio's output. Not thread-safe
// (one user); movable, not copyable. The file stays open until the reader is destroyed.
class AudioReader {
 public:
  // Opens the file and decodes up to its first samples, so every error DecodeAudio gives
  // before its first sample (missing file, no audio stream, zero samples, bad target rate,
  // unknown codec) is given here.
  static Result<AudioReader> Open(const std::filesystem::path& path, double target_rate_hz);
  // The same for a file's bytes held in memory (read through a custom AVIO context); `name`
  // is used in messages.
  static Result<AudioReader> OpenMemory(std::string bytes, const std::string& name,
                                        double target_rate_hz);

  AudioReader(AudioReader&&) noexcept;
  AudioReader& operator=(AudioReader&&) noexcept;
  ~AudioReader();

  // Appends the next samples, at most `max_samples` (>= 0), to `out`; returns how many.
  // Fewer only at the end of the stream, and 0 once it is reached. Errors (non-finite
  // samples, with their time; a format change mid-stream) stop the reader: every later call
  // returns the same error.
  Result<int64_t> Read(int64_t max_samples, std::vector<float>& out);
  // Exactly `num_samples` samples from position(), or InvalidInput naming the file, where
  // it ends and what was asked when the stream ends sooner.
  Result<Waveform> ReadExactly(int64_t num_samples);
  // Drops the next `num_samples` (>= 0) samples; returns how many (fewer at the end). The
  // samples are decoded and converted as for Read (exact positions for every codec; an hour
  // of 48 kHz WAV skips in about a second).
  Result<int64_t> Skip(int64_t num_samples);

  double sample_rate_hz() const;  // of the output
  int64_t position() const;       // samples read or skipped so far
  bool at_end() const;            // position() is the last sample's index + 1
  // What the file holds; source_samples and duration_s count what has been decoded so far
  // and are exact once at_end().
  const AudioInfo& info() const;
  // The output length the container's header suggests (0 when it gives none): an estimate
  // for reserving memory, never a promise (MP3 and AAC durations are estimates).
  int64_t estimated_samples() const;

 private:
  struct Impl;
  explicit AudioReader(std::unique_ptr<Impl> impl);
  // The common part of Open and OpenMemory once impl->a is open.
  static Result<AudioReader> Start(std::unique_ptr<Impl> impl, double target_rate_hz);
  std::unique_ptr<Impl> impl_;
};

// Decodes the best audio stream of `path`, mixes to mono and resamples to `target_rate_hz`
// (<= 0 keeps the source rate: the original audio, e.g. to mux into a video). AudioReader
// read to its end; the output vector is reserved once from the container's duration.
Result<DecodedAudio> DecodeAudio(const std::filesystem::path& path, double target_rate_hz);

// The same samples as ResampleAudio(DecodeAudio(path, 0.0).wave, target_rate_hz), without
// holding the source-rate waveform (an hour at 48 kHz is 691 MB): the source-rate samples
// stream from an AudioReader into a Resampler. Not DecodeAudio(path, target_rate_hz), which
// resamples in the decoder's own sample format in one step and may differ in the last bits;
// this is for results that must equal those computed from the source-rate waveform.
Result<DecodedAudio> DecodeAudioViaSourceRate(const std::filesystem::path& path,
                                              double target_rate_hz);

// Decodes without converting and reports what the file holds (exact sample count).
Result<AudioInfo> ProbeAudio(const std::filesystem::path& path);

// round(samples * out_rate_hz / in_rate_hz) in exact integer arithmetic (samples < 2^40,
// rates < 2^20): the length of every resampled output here, so sample n is at n / rate.
int64_t ResampledLength(int64_t samples, int in_rate_hz, int out_rate_hz);

// Resamples mono audio with the same filter as DecodeAudio. The output has exactly
// round(in.size() * target_rate_hz / in.sample_rate_hz) samples; equal rates copy.
// InvalidInput for a non-positive rate or non-finite samples.
Result<Waveform> ResampleAudio(const Waveform& in, double target_rate_hz);

// ResampleAudio in pieces: Push chunks of any sizes, then Finish. Input is converted in
// fixed blocks of kBlockSamples, so the output is the same sample for sample whatever the
// chunking (and equal to ResampleAudio's), and its length is exactly
// round(pushed * out_rate / in_rate). Equal rates pass the samples through.
class Resampler {
 public:
  static constexpr int64_t kBlockSamples = 1 << 16;
  // InvalidInput for a rate that is not a whole number of Hz in [1, 1e6].
  static Result<Resampler> Create(double in_rate_hz, double out_rate_hz);

  Resampler(Resampler&&) noexcept;
  Resampler& operator=(Resampler&&) noexcept;
  ~Resampler();

  // Appends the output that is final so far to `out`. InvalidInput for non-finite samples.
  Status Push(std::span<const float> in, std::vector<float>& out);
  // Appends the rest (the resampler's delay line, cut or padded to the exact length).
  // Push and Finish after Finish are Internal errors.
  Status Finish(std::vector<float>& out);

 private:
  struct Impl;
  explicit Resampler(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace headwarp::media
