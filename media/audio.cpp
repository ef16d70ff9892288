// AudioReader, DecodeAudio, ProbeAudio, Resampler and ResampleAudio (media/audio.h).
#include "media/audio.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <sstream>
#include <vector>

#include "core/check.h"
#include "core/csv.h"
#include "core/limits.h"
#include "core/log.h"
#include "media/ffmpeg_util.h"

namespace headwarp::media {

int64_t ResampledLength(int64_t samples, int in_rate_hz, int out_rate_hz) {
  return (2 * samples * out_rate_hz + in_rate_hz) / (2 * static_cast<int64_t>(in_rate_hz));
}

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

// An in-memory file read by libavformat through a custom AVIO context.
class MemoryFile {
 public:
  explicit MemoryFile(std::string bytes) : bytes_(std::move(bytes)) {}
  ~MemoryFile() {
    if (avio_ != nullptr) {
      av_freep(&avio_->buffer);
      avio_context_free(&avio_);
    }
  }
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;

  AVIOContext* Context() {
    if (avio_ == nullptr) {
      constexpr int kBufferBytes = 1 << 16;
      auto* buffer = static_cast<unsigned char*>(av_malloc(kBufferBytes));
      if (buffer == nullptr) return nullptr;
      avio_ = avio_alloc_context(buffer, kBufferBytes, 0, this, &MemoryFile::Read, nullptr,
                                 &MemoryFile::Seek);
      if (avio_ == nullptr) av_free(buffer);
    }
    return avio_;
  }
  size_t size() const { return bytes_.size(); }

 private:
  static int Read(void* opaque, uint8_t* buf, int size) {
    auto* m = static_cast<MemoryFile*>(opaque);
    const int64_t left = static_cast<int64_t>(m->bytes_.size()) - m->pos_;
    if (left <= 0) return AVERROR_EOF;
    const int n = static_cast<int>(std::min<int64_t>(size, left));
    std::memcpy(buf, m->bytes_.data() + m->pos_, static_cast<size_t>(n));
    m->pos_ += n;
    return n;
  }
  static int64_t Seek(void* opaque, int64_t offset, int whence) {
    auto* m = static_cast<MemoryFile*>(opaque);
    const auto size = static_cast<int64_t>(m->bytes_.size());
    if (whence == AVSEEK_SIZE) return size;
    whence &= ~AVSEEK_FORCE;
    int64_t base = 0;
    if (whence == SEEK_CUR) {
      base = m->pos_;
    } else if (whence == SEEK_END) {
      base = size;
    } else if (whence != SEEK_SET) {
      return AVERROR(EINVAL);
    }
    if (offset > size - base || base + offset < 0) return AVERROR(EINVAL);
    m->pos_ = base + offset;
    return m->pos_;
  }

  std::string bytes_;
  int64_t pos_ = 0;
  AVIOContext* avio_ = nullptr;
};

struct OpenedAudio {
  std::unique_ptr<MemoryFile> memory;  // declared first: outlives fmt, which reads from it
  int64_t input_bytes = 0;             // of the file (bounds the length estimate)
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

// The stream, the decoder and the checks of a just-opened input (file or memory).
Status FinishOpen(OpenedAudio& a, const std::filesystem::path& path) {
  const std::string name = path.string();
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
  HW_RETURN_IF_ERROR(CheckCap(name, "the audio stream's channel count", a.info.channels,
                              limits::kMaxAudioChannels,
                              "the file header may be corrupt; re-export the audio"));
  if (a.info.source_rate_hz < limits::kMinAudioRateHz ||
      a.info.source_rate_hz > limits::kMaxAudioRateHz) {
    return InvalidInput(name,
                        "the sample rate " + FormatDouble(a.info.source_rate_hz) +
                            " Hz is outside the " + std::to_string(limits::kMinAudioRateHz) +
                            " to " + std::to_string(limits::kMaxAudioRateHz) +
                            " Hz of recorded speech",
                        "the file header may be corrupt; re-export the audio");
  }
  return Status::Ok();
}

Result<OpenedAudio> OpenAudio(const std::filesystem::path& path) {
  OpenedAudio a;
  HW_ASSIGN_OR_RETURN(a.fmt, internal::OpenInput(path));
  std::error_code ec;
  a.input_bytes = static_cast<int64_t>(std::filesystem::file_size(path, ec));
  HW_RETURN_IF_ERROR(FinishOpen(a, path));
  return a;
}

Result<OpenedAudio> OpenAudioMemory(std::string bytes, const std::string& name) {
  if (bytes.empty()) {
    return InvalidInput(name, "is empty (0 bytes)", "re-export or re-copy the file");
  }
  OpenedAudio a;
  a.input_bytes = static_cast<int64_t>(bytes.size());
  a.memory = std::make_unique<MemoryFile>(std::move(bytes));
  AVIOContext* avio = a.memory->Context();
  AVFormatContext* raw = avformat_alloc_context();
  if (avio == nullptr || raw == nullptr) {
    avformat_free_context(raw);
    return Internal("out of memory opening " + name);
  }
  raw->pb = avio;
  raw->flags |= AVFMT_FLAG_CUSTOM_IO;
  int err = avformat_open_input(&raw, name.c_str(), nullptr, nullptr);  // frees raw on failure
  if (err < 0) {
    return InvalidInput(name, "not a media file FFmpeg can read (" + AvError(err) + ")",
                        "check that it is an audio/video file and not truncated");
  }
  a.fmt.reset(raw);
  err = avformat_find_stream_info(raw, nullptr);
  if (err < 0) {
    return InvalidInput(name, "cannot read the stream information (" + AvError(err) + ")",
                        "the file may be truncated or corrupt");
  }
  HW_RETURN_IF_ERROR(FinishOpen(a, name));
  return a;
}

// Pulls decoded frames of the audio stream one at a time (demux -> decode). Corrupt packets
// are skipped with a warning (real recordings sometimes have one bad frame), as is the rest
// of a file whose reading fails part-way; both warnings come once, at the end.
class FrameSource {
 public:
  explicit FrameSource(OpenedAudio* a)
      : a_(a), packet_(internal::MakePacket()), frame_(internal::MakeFrame()) {}

  // The next decoded frame, valid until the next call; nullptr at the end of the stream.
  const AVFrame* Next() {
    av_frame_unref(frame_.get());
    for (;;) {
      if (draining_) {
        const int err = avcodec_receive_frame(a_->dec.get(), frame_.get());
        if (err >= 0) return frame_.get();
        draining_ = false;
        if (err != AVERROR(EAGAIN) && err != AVERROR_EOF) ++bad_packets_;
      }
      if (flushed_) {
        Report();
        return nullptr;
      }
      // One packet, then drain what the decoder has (send, receive until EAGAIN).
      const int err = demuxed_ ? AVERROR_EOF : av_read_frame(a_->fmt.get(), packet_.get());
      if (err < 0) {
        if (err != AVERROR_EOF) read_error_ = true;
        demuxed_ = true;
        avcodec_send_packet(a_->dec.get(), nullptr);
        flushed_ = true;
      } else {
        if (packet_->stream_index == a_->stream) {
          const int sent = avcodec_send_packet(a_->dec.get(), packet_.get());
          if (sent < 0 && sent != AVERROR(EAGAIN)) ++bad_packets_;
        }
        av_packet_unref(packet_.get());
      }
      draining_ = true;
    }
  }

 private:
  void Report() {
    if (reported_) return;
    reported_ = true;
    const std::string& name = a_->info.path;
    if (bad_packets_ > 0) {
      LogWarning(name + ": skipped " + std::to_string(bad_packets_) +
                 " corrupt audio packet(s); the decoded audio has gaps there");
    }
    if (read_error_) {
      LogWarning(name + ": reading stopped early at a damaged or truncated part of the file");
    }
  }

  OpenedAudio* a_;
  internal::PacketPtr packet_;
  internal::FramePtr frame_;
  bool draining_ = false, demuxed_ = false, flushed_ = false, reported_ = false;
  bool read_error_ = false;
  int64_t bad_packets_ = 0;
};

Status ZeroSamplesError(const std::string& name) {
  return InvalidInput(name, "the audio stream has zero samples",
                      "give a recording that contains audio");
}

// Non-finite samples are an error; samples beyond [-1, 1] (float sources) are a warning,
// given once for the whole stream with its peak.
class SampleCheck {
 public:
  // `first_index` is the index of x[0] in the whole stream, for the error's time.
  Status Check(std::span<const float> x, int64_t first_index, double rate_hz,
               std::string_view name) {
    bool all_finite = true;
    for (const float v : x) {
      all_finite &= std::isfinite(v);
      peak_ = std::max(peak_, std::fabs(v));
    }
    if (all_finite) return Status::Ok();
    for (size_t i = 0; i < x.size(); ++i) {
      if (!std::isfinite(x[i])) {
        std::ostringstream s;
        s << "contains non-finite samples (NaN or infinity), first near t = "
          << static_cast<double>(first_index + static_cast<int64_t>(i)) / rate_hz << " s";
        return InvalidInput(name, s.str(), "repair or re-export the audio");
      }
    }
    return Status::Ok();
  }
  void WarnOnce(std::string_view name) {
    if (warned_ || !(peak_ > 1.0f + 1e-6f)) return;
    warned_ = true;
    std::ostringstream s;
    s << name << ": samples exceed [-1, 1] (peak " << peak_ << "); kept unclipped";
    LogWarning(s.str());
  }

 private:
  float peak_ = 0.0f;
  bool warned_ = false;
};

Status CheckFinite(const std::vector<float>& samples, double rate_hz, std::string_view name) {
  SampleCheck check;
  HW_RETURN_IF_ERROR(check.Check(samples, 0, rate_hz, name));
  check.WarnOnce(name);
  return Status::Ok();
}

// A MonoConverter whose output has exactly round(pushed * out_rate / in_rate) samples. The
// total is known only at the end, so output beyond the exact length of what was pushed so
// far is held back (the resampler's output lags its input, so this only ever holds its
// last few samples); Finish cuts or zero-pads the tail. Output is taken in any amounts.
class ExactConverter {
 public:
  Status Init(const AVChannelLayout& layout, AVSampleFormat format, int in_rate, int out_rate) {
    in_rate_ = in_rate;
    out_rate_ = out_rate;
    return converter_.Init(layout, format, in_rate, out_rate);
  }
  Status Push(const uint8_t* const* data, int n) {
    Compact();
    pushed_ += n;
    return converter_.Push(data, n, pending_);
  }
  Status Finish() {
    Compact();
    HW_RETURN_IF_ERROR(converter_.Flush(pending_));
    finished_ = true;
    const int64_t rest = ResampledLength(pushed_, in_rate_, out_rate_) - taken_;
    pending_.resize(pending_pos_ + static_cast<size_t>(rest), 0.0f);
    return Status::Ok();
  }
  // Output ready to take: final samples only.
  int64_t Available() const {
    const int64_t held = static_cast<int64_t>(pending_.size() - pending_pos_);
    if (finished_) return held;
    return std::min(held, ResampledLength(pushed_, in_rate_, out_rate_) - taken_);
  }
  // The next `n` <= Available() samples; valid until the next call.
  std::span<const float> Take(int64_t n) {
    const float* p = pending_.data() + pending_pos_;
    pending_pos_ += static_cast<size_t>(n);
    taken_ += n;
    return {p, static_cast<size_t>(n)};
  }
  bool finished() const { return finished_; }
  int64_t pushed() const { return pushed_; }
  int64_t taken() const { return taken_; }

 private:
  // Drops what was taken once it is worth moving the rest.
  void Compact() {
    if (pending_pos_ == pending_.size()) {
      pending_.clear();
      pending_pos_ = 0;
    } else if (pending_pos_ >= (1u << 16)) {
      pending_.erase(pending_.begin(), pending_.begin() + static_cast<int64_t>(pending_pos_));
      pending_pos_ = 0;
    }
  }

  MonoConverter converter_;
  int in_rate_ = 0, out_rate_ = 0;
  int64_t pushed_ = 0, taken_ = 0;
  std::vector<float> pending_;
  size_t pending_pos_ = 0;
  bool finished_ = false;
};

}  // namespace

struct AudioReader::Impl {
  OpenedAudio a;
  std::unique_ptr<FrameSource> source;  // points into `a`; Impl never moves
  ExactConverter converter;
  bool have_converter = false;
  int frame_rate = 0, frame_channels = 0, frame_format = -1;
  int out_rate = 0;
  int64_t estimated = 0;
  SampleCheck check;
  Status error;  // sticky: once a read failed, every later one fails the same way

  // Decodes and converts one more frame; at the end of the stream, finishes the converter.
  Status DecodeMore() {
    const std::string& name = a.info.path;
    for (;;) {
      const AVFrame* f = source->Next();
      if (f == nullptr) {
        if (!have_converter || converter.pushed() == 0) return ZeroSamplesError(name);
        return converter.Finish();
      }
      if (f->nb_samples <= 0) continue;
      if (!have_converter) {
        frame_rate = f->sample_rate;
        frame_channels = f->ch_layout.nb_channels;
        frame_format = f->format;
        const int header_rate = static_cast<int>(a.info.source_rate_hz);
        if (frame_rate != header_rate) {
          LogWarning(name + ": decoded sample rate " + std::to_string(frame_rate) +
                     " Hz differs from the header's " + std::to_string(header_rate) +
                     " Hz; using the decoded rate");
        }
        HW_RETURN_IF_ERROR(converter.Init(f->ch_layout, static_cast<AVSampleFormat>(f->format),
                                          frame_rate, out_rate));
        have_converter = true;
        a.info.source_rate_hz = frame_rate;
      } else if (f->sample_rate != frame_rate || f->ch_layout.nb_channels != frame_channels ||
                 f->format != frame_format) {
        return Unsupported(name, "the audio changes sample rate, channels or format mid-stream",
                           "convert it first: ffmpeg -i IN -ac 1 -ar 16000 OUT.wav");
      }
      HW_RETURN_IF_ERROR(converter.Push(f->extended_data, f->nb_samples));
      a.info.source_samples = converter.pushed();
      a.info.duration_s = static_cast<double>(converter.pushed()) / frame_rate;
      return Status::Ok();
    }
  }

  // Takes up to n samples (appending them to `out` unless it is null); fewer at the end.
  Result<int64_t> Take(int64_t n, std::vector<float>* out) {
    HW_CHECK(n >= 0) << "AudioReader: negative sample count " << n;
    if (!error.ok()) return error;
    int64_t done = 0;
    while (done < n) {
      if (converter.Available() == 0) {
        if (converter.finished()) break;
        if (Status s = DecodeMore(); !s.ok()) return error = s;
        continue;
      }
      const int64_t first = converter.taken();
      const std::span<const float> x = converter.Take(std::min(n - done, converter.Available()));
      if (Status s = check.Check(x, first, out_rate, a.info.path); !s.ok()) return error = s;
      if (out != nullptr) out->insert(out->end(), x.begin(), x.end());
      done += static_cast<int64_t>(x.size());
    }
    if (converter.finished() && converter.Available() == 0) check.WarnOnce(a.info.path);
    return done;
  }
};

AudioReader::AudioReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AudioReader::AudioReader(AudioReader&&) noexcept = default;
AudioReader& AudioReader::operator=(AudioReader&&) noexcept = default;
AudioReader::~AudioReader() = default;

Result<AudioReader> AudioReader::Open(const std::filesystem::path& path, double target_rate_hz) {
  auto impl = std::make_unique<Impl>();
  HW_ASSIGN_OR_RETURN(impl->a, OpenAudio(path));
  return Start(std::move(impl), target_rate_hz);
}

Result<AudioReader> AudioReader::OpenMemory(std::string bytes, const std::string& name,
                                            double target_rate_hz) {
  auto impl = std::make_unique<Impl>();
  HW_ASSIGN_OR_RETURN(impl->a, OpenAudioMemory(std::move(bytes), name));
  return Start(std::move(impl), target_rate_hz);
}

Result<AudioReader> AudioReader::Start(std::unique_ptr<Impl> impl, double target_rate_hz) {
  const std::string& name = impl->a.info.path;
  // <= 0: the header's rate (also when the decoder reports another: then the decoded audio
  // is resampled to it, with a warning).
  impl->out_rate = static_cast<int>(impl->a.info.source_rate_hz);
  if (target_rate_hz > 0) {
    HW_ASSIGN_OR_RETURN(impl->out_rate, IntegralRate(target_rate_hz, name, "the target rate"));
  }
  impl->source = std::make_unique<FrameSource>(&impl->a);
  const AVStream* st = impl->a.fmt->streams[impl->a.stream];
  double expected_s = 0.0;
  if (st->duration != AV_NOPTS_VALUE && st->duration > 0) {
    expected_s = static_cast<double>(st->duration) * av_q2d(st->time_base);
  } else if (impl->a.fmt->duration != AV_NOPTS_VALUE && impl->a.fmt->duration > 0) {
    expected_s = static_cast<double>(impl->a.fmt->duration) / AV_TIME_BASE;
  }
  if (expected_s > 0 && expected_s < limits::kMaxAudioDurationS) {
    // A header may claim any length: the estimate (used only to reserve memory) is held to
    // what the file's bytes can hold, 64 output samples a byte (6 kbit/s Opus at 48 kHz).
    impl->estimated = std::min(static_cast<int64_t>(expected_s * impl->out_rate),
                               64 * std::max<int64_t>(impl->a.input_bytes, 1));
  }
  // The first frame: the converter's input format, the decoded rate, and the zero-samples
  // error all come from it.
  HW_RETURN_IF_ERROR(impl->DecodeMore());
  return AudioReader(std::move(impl));
}

Result<int64_t> AudioReader::Read(int64_t max_samples, std::vector<float>& out) {
  return impl_->Take(max_samples, &out);
}

Result<int64_t> AudioReader::Skip(int64_t num_samples) { return impl_->Take(num_samples, nullptr); }

Result<Waveform> AudioReader::ReadExactly(int64_t num_samples) {
  Waveform w;
  w.sample_rate_hz = sample_rate_hz();
  const int64_t from = position();
  w.samples.reserve(static_cast<size_t>(num_samples));
  HW_ASSIGN_OR_RETURN(const int64_t got, Read(num_samples, w.samples));
  if (got < num_samples) {
    std::ostringstream s;
    s << "the audio ends at sample " << from + got << " (" << (from + got) / w.sample_rate_hz
      << " s at " << w.sample_rate_hz << " Hz) but samples " << from << " to " << from + num_samples
      << " were asked for";
    return InvalidInput(impl_->a.info.path, s.str(),
                        "the file may have changed while it was read; run again");
  }
  return w;
}

double AudioReader::sample_rate_hz() const { return impl_->out_rate; }
int64_t AudioReader::position() const { return impl_->converter.taken(); }
bool AudioReader::at_end() const {
  return impl_->converter.finished() && impl_->converter.Available() == 0;
}
const AudioInfo& AudioReader::info() const { return impl_->a.info; }
int64_t AudioReader::estimated_samples() const { return impl_->estimated; }

Result<DecodedAudio> DecodeAudio(const std::filesystem::path& path, double target_rate_hz) {
  HW_ASSIGN_OR_RETURN(AudioReader reader, AudioReader::Open(path, target_rate_hz));
  DecodedAudio out;
  out.wave.sample_rate_hz = reader.sample_rate_hz();
  // Reserve the expected length once: growing a vector of an hour of audio would briefly hold
  // two or three copies (the memory target is 1.5x the output).
  if (const int64_t n = reader.estimated_samples(); n > 0) {
    out.wave.samples.reserve(static_cast<size_t>(n + n / 1000 + 8192));
  }
  constexpr int64_t kChunk = 1 << 20;
  for (;;) {
    HW_ASSIGN_OR_RETURN(const int64_t got, reader.Read(kChunk, out.wave.samples));
    if (got == 0) break;
  }
  out.info = reader.info();
  return out;
}

Result<DecodedAudio> DecodeAudioViaSourceRate(const std::filesystem::path& path,
                                              double target_rate_hz) {
  HW_ASSIGN_OR_RETURN(AudioReader reader, AudioReader::Open(path, 0.0));
  HW_ASSIGN_OR_RETURN(Resampler resampler,
                      Resampler::Create(reader.sample_rate_hz(), target_rate_hz));
  DecodedAudio out;
  out.wave.sample_rate_hz = target_rate_hz;
  if (const int64_t n = reader.estimated_samples(); n > 0) {
    const int64_t m = ResampledLength(n, static_cast<int>(reader.sample_rate_hz()),
                                      static_cast<int>(std::round(target_rate_hz)));
    out.wave.samples.reserve(static_cast<size_t>(m + m / 1000 + 8192));
  }
  std::vector<float> chunk;
  for (;;) {
    chunk.clear();
    HW_ASSIGN_OR_RETURN(const int64_t got, reader.Read(Resampler::kBlockSamples, chunk));
    if (got == 0) break;
    HW_RETURN_IF_ERROR(resampler.Push(chunk, out.wave.samples));
  }
  HW_RETURN_IF_ERROR(resampler.Finish(out.wave.samples));
  out.info = reader.info();
  return out;
}

Result<AudioInfo> ProbeAudio(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(OpenedAudio a, OpenAudio(path));
  int64_t source_samples = 0;
  int rate = 0;
  FrameSource source(&a);
  while (const AVFrame* f = source.Next()) {
    source_samples += f->nb_samples;
    if (rate == 0) rate = f->sample_rate;
  }
  if (source_samples == 0) return ZeroSamplesError(a.info.path);
  AudioInfo info = a.info;
  if (rate > 0) info.source_rate_hz = rate;
  info.source_samples = source_samples;
  info.duration_s = static_cast<double>(source_samples) / info.source_rate_hz;
  return info;
}

struct Resampler::Impl {
  int in_rate = 0, out_rate = 0;
  ExactConverter converter;
  std::vector<float> block;  // input not yet converted, < kBlockSamples
  int64_t pushed = 0;
  SampleCheck check;
  bool finished = false;

  Status Convert(const float* x, int64_t n) {
    const uint8_t* src = reinterpret_cast<const uint8_t*>(x);
    return converter.Push(&src, static_cast<int>(n));
  }
  void Drain(std::vector<float>& out) {
    const std::span<const float> y = converter.Take(converter.Available());
    out.insert(out.end(), y.begin(), y.end());
  }
};

Resampler::Resampler(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Resampler::Resampler(Resampler&&) noexcept = default;
Resampler& Resampler::operator=(Resampler&&) noexcept = default;
Resampler::~Resampler() = default;

Result<Resampler> Resampler::Create(double in_rate_hz, double out_rate_hz) {
  auto impl = std::make_unique<Impl>();
  HW_ASSIGN_OR_RETURN(impl->in_rate, IntegralRate(in_rate_hz, "", "the input rate"));
  HW_ASSIGN_OR_RETURN(impl->out_rate, IntegralRate(out_rate_hz, "", "the target rate"));
  if (impl->in_rate != impl->out_rate) {
    AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
    HW_RETURN_IF_ERROR(
        impl->converter.Init(mono, AV_SAMPLE_FMT_FLT, impl->in_rate, impl->out_rate));
    impl->block.reserve(static_cast<size_t>(kBlockSamples));
  }
  return Resampler(std::move(impl));
}

Status Resampler::Push(std::span<const float> in, std::vector<float>& out) {
  Impl& r = *impl_;
  if (r.finished) return Internal("Resampler::Push after Finish");
  HW_RETURN_IF_ERROR(r.check.Check(in, r.pushed, r.in_rate, "the waveform to resample"));
  r.pushed += static_cast<int64_t>(in.size());
  if (r.in_rate == r.out_rate) {
    out.insert(out.end(), in.begin(), in.end());
    return Status::Ok();
  }
  // Whole blocks, as ResampleAudio always converted them, so the chunking of the input
  // never changes the output.
  while (!in.empty()) {
    const size_t room = static_cast<size_t>(kBlockSamples) - r.block.size();
    const size_t n = std::min(room, in.size());
    if (r.block.empty() && n == static_cast<size_t>(kBlockSamples)) {
      HW_RETURN_IF_ERROR(r.Convert(in.data(), kBlockSamples));
    } else {
      r.block.insert(r.block.end(), in.begin(), in.begin() + static_cast<int64_t>(n));
      if (r.block.size() == static_cast<size_t>(kBlockSamples)) {
        HW_RETURN_IF_ERROR(r.Convert(r.block.data(), kBlockSamples));
        r.block.clear();
      }
    }
    in = in.subspan(n);
  }
  r.Drain(out);
  return Status::Ok();
}

Status Resampler::Finish(std::vector<float>& out) {
  Impl& r = *impl_;
  if (r.finished) return Internal("Resampler::Finish called twice");
  r.finished = true;
  if (r.in_rate == r.out_rate) return Status::Ok();
  if (r.pushed == 0) return Status::Ok();  // as ResampleAudio: no input, no output
  if (!r.block.empty()) {
    HW_RETURN_IF_ERROR(r.Convert(r.block.data(), static_cast<int64_t>(r.block.size())));
    r.block.clear();
  }
  HW_RETURN_IF_ERROR(r.converter.Finish());
  r.Drain(out);
  return Status::Ok();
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
  HW_ASSIGN_OR_RETURN(Resampler resampler, Resampler::Create(in_rate, out_rate));
  const int64_t expected = ResampledLength(in.size(), in_rate, out_rate);
  out.samples.reserve(static_cast<size_t>(expected) + 8192);
  HW_RETURN_IF_ERROR(resampler.Push(in.samples, out.samples));
  HW_RETURN_IF_ERROR(resampler.Finish(out.samples));
  return out;
}

}  // namespace headwarp::media
