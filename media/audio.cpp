// DecodeAudio / ProbeAudio / ResampleAudio (media/audio.h).
#include "media/audio.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <vector>

#include "core/log.h"
#include "media/ffmpeg_util.h"

namespace headwarp::media {
namespace {

using internal::AvError;
using internal::CodecContextPtr;
using internal::InputFormatPtr;
using internal::SwrPtr;

// An integral sample rate in Hz for libswresample, or an error naming `what`.
Result<int> IntegralRate(double rate_hz, std::string_view file, std::string_view what) {
  if (!std::isfinite(rate_hz) || rate_hz < 1.0 || rate_hz > 1.0e6) {
    return InvalidInput(file, std::string(what) + " must be in [1, 1e6] Hz",
                        "give a positive sample rate such as 16000");
  }
  const double r = std::round(rate_hz);
  if (std::fabs(r - rate_hz) > 1e-6) {
    return Unsupported(file, std::string(what) + " must be a whole number of Hz",
                       "round the rate, e.g. 16000");
  }
  return static_cast<int>(r);
}

// round(n * out / in) in exact integer arithmetic (n < 2^40, rates < 2^20).
int64_t ResampledLength(int64_t n, int in_rate, int out_rate) {
  return (2 * n * out_rate + in_rate) / (2 * static_cast<int64_t>(in_rate));
}

// Streaming converter: any channel layout and sample format at in_rate -> mono float at
// out_rate. The channel mix is a custom matrix of 1/channels (a plain average, unlike
// FFmpeg's default downmix, which weights surround channels and drops LFE).
class MonoConverter {
 public:
  Status Init(const AVChannelLayout& in_layout, AVSampleFormat in_format, int in_rate,
              int out_rate) {
    AVChannelLayout layout{};
    if (in_layout.order == AV_CHANNEL_ORDER_UNSPEC || in_layout.order == AV_CHANNEL_ORDER_CUSTOM) {
      av_channel_layout_default(&layout, in_layout.nb_channels);
    } else {
      av_channel_layout_copy(&layout, &in_layout);
    }
    const int channels = layout.nb_channels;
    // Prefer the SoX resampler (fast, >= 100 dB stop band); fall back to FFmpeg's own with
    // a long filter if this build lacks libsoxr.
    for (const bool soxr : {true, false}) {
      SwrContext* raw = nullptr;
      AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
      int err = swr_alloc_set_opts2(&raw, &mono, AV_SAMPLE_FMT_FLT, out_rate, &layout, in_format,
                                    in_rate, 0, nullptr);
      SwrPtr swr(raw);
      if (err < 0) {
        av_channel_layout_uninit(&layout);
        return Internal("swr_alloc_set_opts2: " + AvError(err));
      }
      std::vector<double> matrix(static_cast<size_t>(channels), 1.0 / channels);
      err = swr_set_matrix(swr.get(), matrix.data(), channels);
      if (err < 0) {
        av_channel_layout_uninit(&layout);
        return Internal("swr_set_matrix: " + AvError(err));
      }
      if (in_rate != out_rate) {
        if (soxr) {
          av_opt_set_int(swr.get(), "resampler", SWR_ENGINE_SOXR, 0);
          av_opt_set_double(swr.get(), "precision", 20.0, 0);  // soxr "high quality"
        } else {
          av_opt_set_int(swr.get(), "filter_size", 64, 0);
          av_opt_set_int(swr.get(), "phase_shift", 10, 0);
          av_opt_set_double(swr.get(), "cutoff", 0.95, 0);
        }
      }
      err = swr_init(swr.get());
      if (err >= 0) {
        swr_ = std::move(swr);
        break;
      }
      if (!soxr || in_rate == out_rate) {
        av_channel_layout_uninit(&layout);
        return Internal("swr_init: " + AvError(err));
      }
    }
    av_channel_layout_uninit(&layout);
    return Status::Ok();
  }

  // Converts `n` input samples (per channel) and appends the output to `out`.
  Status Push(const uint8_t* const* data, int n, std::vector<float>& out) {
    const int capacity = swr_get_out_samples(swr_.get(), n);
    if (capacity < 0) return Internal("swr_get_out_samples: " + AvError(capacity));
    buf_.resize(static_cast<size_t>(capacity) + 16);
    uint8_t* dst = reinterpret_cast<uint8_t*>(buf_.data());
    const int got = swr_convert(swr_.get(), &dst, static_cast<int>(buf_.size()),
                                const_cast<const uint8_t**>(data), n);
    if (got < 0) return Internal("swr_convert: " + AvError(got));
    out.insert(out.end(), buf_.begin(), buf_.begin() + got);
    return Status::Ok();
  }

  // Drains the resampler's delay line.
  Status Flush(std::vector<float>& out) {
    for (;;) {
      buf_.resize(4096);
      uint8_t* dst = reinterpret_cast<uint8_t*>(buf_.data());
      const int got = swr_convert(swr_.get(), &dst, static_cast<int>(buf_.size()), nullptr, 0);
      if (got < 0) return Internal("swr_convert (flush): " + AvError(got));
      if (got == 0) return Status::Ok();
      out.insert(out.end(), buf_.begin(), buf_.begin() + got);
    }
  }

 private:
  SwrPtr swr_;
  std::vector<float> buf_;
};

struct OpenedAudio {
  InputFormatPtr fmt;
  CodecContextPtr dec;
  int stream = -1;
  AudioInfo info;
};

std::string DescribeStreams(const AVFormatContext* fmt) {
  int video = 0, other = 0;
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    if (fmt->streams[i]->codecpar->codec_type == AVMEDIA_TYPE_VIDEO) {
      ++video;
    } else {
      ++other;
    }
  }
  std::ostringstream s;
  s << "it has " << video << " video and " << other << " other stream(s)";
  return s.str();
}

Result<OpenedAudio> OpenAudio(const std::filesystem::path& path) {
  const std::string name = path.string();
  OpenedAudio a;
  HW_ASSIGN_OR_RETURN(a.fmt, internal::OpenInput(path));
  const int stream = av_find_best_stream(a.fmt.get(), AVMEDIA_TYPE_AUDIO, -1, -1, nullptr, 0);
  if (stream < 0) {
    return InvalidInput(name, "has no audio stream (" + DescribeStreams(a.fmt.get()) + ")",
                        "give a file that contains speech audio");
  }
  a.stream = stream;
  HW_ASSIGN_OR_RETURN(a.dec, internal::OpenDecoder(path, a.fmt.get(), stream));
  const AVCodecParameters* par = a.fmt->streams[stream]->codecpar;
  a.info.path = name;
  a.info.container = a.fmt->iformat->name;
  a.info.codec = avcodec_get_name(par->codec_id);
  const char* sf = av_get_sample_fmt_name(a.dec->sample_fmt);
  a.info.sample_format = sf ? sf : "unknown";
  a.info.source_rate_hz = a.dec->sample_rate;
  a.info.channels = a.dec->ch_layout.nb_channels;
  a.info.bits_per_sample =
      par->bits_per_raw_sample > 0 ? par->bits_per_raw_sample : par->bits_per_coded_sample;
  if (av_get_exact_bits_per_sample(par->codec_id) == 0 && par->bits_per_raw_sample == 0 &&
      par->codec_id != AV_CODEC_ID_FLAC) {
    a.info.bits_per_sample = 0;  // lossy codecs have no sample width
  }
  if (a.info.source_rate_hz <= 0 || a.info.channels <= 0) {
    return InvalidInput(name, "the audio stream has no sample rate or no channels",
                        "the file header may be corrupt");
  }
  return a;
}

// Demuxes and decodes every packet of the audio stream, calling fn for each frame. Corrupt
// packets are skipped with a warning (real recordings sometimes have one bad frame).
Status DecodeFrames(OpenedAudio& a, const std::function<Status(const AVFrame&)>& fn) {
  const std::string& name = a.info.path;
  auto packet = internal::MakePacket();
  auto frame = internal::MakeFrame();
  int64_t bad_packets = 0;
  bool read_error = false;
  auto drain = [&]() -> Status {
    for (;;) {
      const int err = avcodec_receive_frame(a.dec.get(), frame.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return Status::Ok();
      if (err < 0) {
        ++bad_packets;
        return Status::Ok();
      }
      Status s = fn(*frame);
      av_frame_unref(frame.get());
      if (!s.ok()) return s;
    }
  };
  for (;;) {
    const int err = av_read_frame(a.fmt.get(), packet.get());
    if (err == AVERROR_EOF) break;
    if (err < 0) {
      read_error = true;
      break;
    }
    if (packet->stream_index == a.stream) {
      const int sent = avcodec_send_packet(a.dec.get(), packet.get());
      if (sent < 0 && sent != AVERROR(EAGAIN)) ++bad_packets;
    }
    av_packet_unref(packet.get());
    HW_RETURN_IF_ERROR(drain());
  }
  avcodec_send_packet(a.dec.get(), nullptr);
  HW_RETURN_IF_ERROR(drain());
  if (bad_packets > 0) {
    LogWarning(name + ": skipped " + std::to_string(bad_packets) +
               " corrupt audio packet(s); the decoded audio has gaps there");
  }
  if (read_error) {
    LogWarning(name + ": reading stopped early at a damaged or truncated part of the file");
  }
  return Status::Ok();
}

Status ZeroSamplesError(const std::string& name) {
  return InvalidInput(name, "the audio stream has zero samples",
                      "give a recording that contains audio");
}

// Non-finite samples are an error; samples beyond [-1, 1] (float sources) are a warning.
Status CheckFinite(const std::vector<float>& samples, double rate_hz, std::string_view name) {
  float peak = 0.0f;
  bool all_finite = true;
  for (const float x : samples) {
    all_finite &= std::isfinite(x);
    peak = std::max(peak, std::fabs(x));
  }
  if (all_finite) {
    if (peak > 1.0f + 1e-6f) {
      std::ostringstream s;
      s << name << ": samples exceed [-1, 1] (peak " << peak << "); kept unclipped";
      LogWarning(s.str());
    }
    return Status::Ok();
  }
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!std::isfinite(samples[i])) {
      std::ostringstream s;
      s << "contains non-finite samples (NaN or infinity), first near t = "
        << static_cast<double>(i) / rate_hz << " s";
      return InvalidInput(name, s.str(), "repair or re-export the audio");
    }
  }
  return Status::Ok();
}

}  // namespace

Result<DecodedAudio> DecodeAudio(const std::filesystem::path& path, double target_rate_hz) {
  HW_ASSIGN_OR_RETURN(OpenedAudio a, OpenAudio(path));
  const std::string name = a.info.path;
  const int in_rate = static_cast<int>(a.info.source_rate_hz);
  int out_rate = in_rate;
  if (target_rate_hz > 0) {
    HW_ASSIGN_OR_RETURN(out_rate, IntegralRate(target_rate_hz, name, "the target rate"));
  }

  DecodedAudio out;
  std::vector<float>& samples = out.wave.samples;
  // Reserve the expected length once: growing a vector of an hour of audio would briefly hold
  // two or three copies (the memory target is 1.5x the output).
  const AVStream* st = a.fmt->streams[a.stream];
  double expected_s = 0.0;
  if (st->duration != AV_NOPTS_VALUE && st->duration > 0) {
    expected_s = static_cast<double>(st->duration) * av_q2d(st->time_base);
  } else if (a.fmt->duration != AV_NOPTS_VALUE && a.fmt->duration > 0) {
    expected_s = static_cast<double>(a.fmt->duration) / AV_TIME_BASE;
  }
  if (expected_s > 0 && expected_s < 1e6) {
    const double n = expected_s * out_rate;
    samples.reserve(static_cast<size_t>(n + n / 1000.0 + 8192.0));
  }

  MonoConverter converter;
  bool have_converter = false;
  int64_t source_samples = 0;
  int frame_rate = 0, frame_channels = 0, frame_format = -1;
  auto on_frame = [&](const AVFrame& f) -> Status {
    if (f.nb_samples <= 0) return Status::Ok();
    if (!have_converter) {
      frame_rate = f.sample_rate;
      frame_channels = f.ch_layout.nb_channels;
      frame_format = f.format;
      if (frame_rate != in_rate) {
        LogWarning(name + ": decoded sample rate " + std::to_string(frame_rate) +
                   " Hz differs from the header's " + std::to_string(in_rate) +
                   " Hz; using the decoded rate");
      }
      HW_RETURN_IF_ERROR(
          converter.Init(f.ch_layout, static_cast<AVSampleFormat>(f.format), frame_rate, out_rate));
      have_converter = true;
    } else if (f.sample_rate != frame_rate || f.ch_layout.nb_channels != frame_channels ||
               f.format != frame_format) {
      return Unsupported(name, "the audio changes sample rate, channels or format mid-stream",
                         "convert it first: ffmpeg -i IN -ac 1 -ar 16000 OUT.wav");
    }
    source_samples += f.nb_samples;
    return converter.Push(f.extended_data, f.nb_samples, samples);
  };
  HW_RETURN_IF_ERROR(DecodeFrames(a, on_frame));
  if (!have_converter || source_samples == 0) return ZeroSamplesError(name);
  HW_RETURN_IF_ERROR(converter.Flush(samples));

  // The resampler's output length differs from the exact ratio by a few samples at the end;
  // fix it so that sample n is at n / out_rate for the whole file.
  const int64_t expected = ResampledLength(source_samples, frame_rate, out_rate);
  samples.resize(static_cast<size_t>(expected), 0.0f);
  HW_RETURN_IF_ERROR(CheckFinite(samples, out_rate, name));

  out.wave.sample_rate_hz = out_rate;
  out.info = a.info;
  out.info.source_rate_hz = frame_rate;
  out.info.source_samples = source_samples;
  out.info.duration_s = static_cast<double>(source_samples) / frame_rate;
  return out;
}

Result<AudioInfo> ProbeAudio(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(OpenedAudio a, OpenAudio(path));
  int64_t source_samples = 0;
  int rate = 0;
  HW_RETURN_IF_ERROR(DecodeFrames(a, [&](const AVFrame& f) -> Status {
    source_samples += f.nb_samples;
    if (rate == 0) rate = f.sample_rate;
    return Status::Ok();
  }));
  if (source_samples == 0) return ZeroSamplesError(a.info.path);
  AudioInfo info = a.info;
  if (rate > 0) info.source_rate_hz = rate;
  info.source_samples = source_samples;
  info.duration_s = static_cast<double>(source_samples) / info.source_rate_hz;
  return info;
}

Result<Waveform> ResampleAudio(const Waveform& in, double target_rate_hz) {
  HW_ASSIGN_OR_RETURN(const int in_rate, IntegralRate(in.sample_rate_hz, "", "the input rate"));
  HW_ASSIGN_OR_RETURN(const int out_rate, IntegralRate(target_rate_hz, "", "the target rate"));
  HW_RETURN_IF_ERROR(CheckFinite(in.samples, in_rate, "the waveform to resample"));
  Waveform out;
  out.sample_rate_hz = out_rate;
  if (in_rate == out_rate || in.samples.empty()) {
    out.samples = in.samples;
    return out;
  }
  MonoConverter converter;
  AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
  HW_RETURN_IF_ERROR(converter.Init(mono, AV_SAMPLE_FMT_FLT, in_rate, out_rate));
  const int64_t expected = ResampledLength(in.size(), in_rate, out_rate);
  out.samples.reserve(static_cast<size_t>(expected) + 8192);
  constexpr int64_t kChunk = 1 << 16;
  for (int64_t pos = 0; pos < in.size(); pos += kChunk) {
    const int n = static_cast<int>(std::min<int64_t>(kChunk, in.size() - pos));
    const uint8_t* src = reinterpret_cast<const uint8_t*>(in.samples.data() + pos);
    HW_RETURN_IF_ERROR(converter.Push(&src, n, out.samples));
  }
  HW_RETURN_IF_ERROR(converter.Flush(out.samples));
  out.samples.resize(static_cast<size_t>(expected), 0.0f);
  return out;
}

}  // namespace headwarp::media
