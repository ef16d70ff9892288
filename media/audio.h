// Audio decoding and resampling: any file FFmpeg reads -> mono float Waveform.
//
//   auto decoded = media::DecodeAudio("story.m4a", 16000.0);   // Result<DecodedAudio>
//   const Waveform& wave = decoded->wave;                      // 16 kHz mono, [-1, 1]
//   auto original = media::DecodeAudio("story.m4a", 0.0);      // source rate, for muxing
//
// Stages, in order: open the container (libavformat) -> pick the best audio stream ->
// decode every packet (libavcodec) -> convert to float and mix all channels to mono by
// averaging them (each channel weighted 1/channels; LFE included) -> resample to the target
// rate with libswresample's SoX engine (passband to 0.95 of the lower Nyquist, >= 100 dB
// stop band) -> trim or zero-pad the tail so that the output has exactly
// round(source_samples * target_rate_hz / source_rate_hz) samples (no length drift: sample n
// is at t = n / target_rate_hz, as in the source). Encoder priming (MP3, AAC, Opus) is
// removed as the container signals it, so sample 0 is the first sample of the recording.
//
// Errors (Status values, never exceptions): a missing file is NotFound; a directory, an
// empty file, a truncated header, bytes no demuxer recognises, a file without an audio
// stream, a stream with zero samples and non-finite float samples are InvalidInput; a codec
// this FFmpeg build cannot decode is Unsupported.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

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

// Decodes the best audio stream of `path`, mixes to mono and resamples to `target_rate_hz`
// (<= 0 keeps the source rate: the original audio, e.g. to mux into a video).
Result<DecodedAudio> DecodeAudio(const std::filesystem::path& path, double target_rate_hz);

// Decodes without converting and reports what the file holds (exact sample count).
Result<AudioInfo> ProbeAudio(const std::filesystem::path& path);

// Resamples mono audio with the same filter as DecodeAudio. The output has exactly
// round(in.size() * target_rate_hz / in.sample_rate_hz) samples; equal rates copy.
// InvalidInput for a non-positive rate or non-finite samples.
Result<Waveform> ResampleAudio(const Waveform& in, double target_rate_hz);

}  // namespace headwarp::media
