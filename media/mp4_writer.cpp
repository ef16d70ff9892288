// Mp4Writer (media/mp4_writer.h): libx264 + native AAC into mp4, with an encoder thread.
#include "media/mp4_writer.h"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <iterator>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "core/file_util.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "media/audio.h"
#include "media/ffmpeg_util.h"

namespace headwarp::media {

using internal::AvError;
using internal::CodecContextPtr;
using internal::FramePtr;
using internal::OutputFormatPtr;
using internal::PacketPtr;
using internal::SwsPtr;

namespace {
constexpr int kAacFrameSamples = 1024;  // the native AAC encoder's frame size
}  // namespace

struct AacTrack::Impl {
  std::string name;          // the audio's source, for messages
  std::vector<float> audio;  // mono, at `rate`
  int rate = 0;
  CodecContextPtr enc;
  FramePtr frame;
  PacketPtr scratch;

  std::mutex mu;
  int64_t pos = 0;           // samples handed to the encoder
  int64_t final_limit = -1;  // the sample count the track was flushed at
  // Every packet the encoder returned, in order, with the samples it had been handed when
  // the packet came out (INT64_MAX for the flush's packets): a writer whose video has reached
  // sample L takes exactly the packets its own encoder would have returned by then.
  struct Entry {
    PacketPtr packet;
    int64_t out_at;
  };
  std::vector<Entry> packets;

  Status Drain(int64_t out_at) {
    for (;;) {
      const int err = avcodec_receive_packet(enc.get(), scratch.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return Status::Ok();
      if (err < 0) return Internal(name + ": AAC encoding failed: " + AvError(err));
      PacketPtr p = internal::MakePacket();
      av_packet_move_ref(p.get(), scratch.get());
      packets.push_back({std::move(p), out_at});
    }
  }

  // Sends AAC frames of exactly 1024 samples up to sample `limit` (the native encoder
  // zero-pads short frames silently, so only the final one may be shorter). Holds `mu`.
  Status EncodeUpTo(int64_t limit, bool final) {
    while (pos < limit) {
      const int64_t n = std::min<int64_t>(kAacFrameSamples, limit - pos);
      if (n < kAacFrameSamples && !final) break;
      frame->nb_samples = static_cast<int>(n);
      int err = av_frame_make_writable(frame.get());
      if (err < 0) return Internal("av_frame_make_writable: " + AvError(err));
      float* dst = reinterpret_cast<float*>(frame->data[0]);
      const int64_t have = static_cast<int64_t>(audio.size());
      for (int64_t i = 0; i < n; ++i) {
        const int64_t k = pos + i;
        dst[i] = k < have ? audio[static_cast<size_t>(k)] : 0.0f;  // pad past the end
      }
      frame->pts = pos;
      pos += n;
      err = avcodec_send_frame(enc.get(), frame.get());
      if (err < 0) return Internal(name + ": AAC encoder: " + AvError(err));
      HW_RETURN_IF_ERROR(Drain(pos));
    }
    if (final) {
      const int err = avcodec_send_frame(enc.get(), nullptr);
      if (err < 0) return Internal(name + ": AAC flush: " + AvError(err));
      HW_RETURN_IF_ERROR(Drain(INT64_MAX));
      final_limit = limit;
    }
    return Status::Ok();
  }

  // The packets from *next on that a writer whose video has reached sample `limit` needs
  // (all of them when `final`); encodes them first where no writer has yet.
  Result<std::vector<const AVPacket*>> Take(int64_t limit, bool final, size_t* next) {
    std::lock_guard<std::mutex> lock(mu);
    const bool too_far = final_limit >= 0 ? (final ? limit != final_limit : limit > final_limit)
                                          : (final && pos > limit);
    if (too_far) {
      return InvalidInput(name,
                          "the MP4s that share this audio track end at different samples (" +
                              std::to_string(limit) + " and " +
                              std::to_string(final_limit >= 0 ? final_limit : pos) + ")",
                          "give every file of a shared track the same frame count and rate");
    }
    if (final_limit < 0) HW_RETURN_IF_ERROR(EncodeUpTo(limit, final));
    // A writer of its own would have handed the encoder whole frames up to `limit`.
    const int64_t reached = final ? INT64_MAX : limit / kAacFrameSamples * kAacFrameSamples;
    std::vector<const AVPacket*> out;
    for (; *next < packets.size() && packets[*next].out_at <= reached; ++*next)
      out.push_back(packets[*next].packet.get());
    return out;
  }
};

Result<std::shared_ptr<AacTrack>> AacTrack::Create(const std::string& name, const Waveform& audio,
                                                   const Mp4Options& o) {
  internal::InitFfmpegLogging();
  if (o.audio_bitrate <= 0) {
    return InvalidInput(name, "audio bitrate must be positive", "use e.g. 192000");
  }
  for (size_t i = 0; i < audio.samples.size(); ++i) {
    if (!std::isfinite(audio.samples[i])) {
      std::ostringstream s;
      s << "audio sample " << i << " (t = " << static_cast<double>(i) / audio.sample_rate_hz
        << " s) is not finite (NaN or infinity)";
      return InvalidInput(name, s.str(), "check the audio given to the writer");
    }
  }
  const AVCodec* aac = avcodec_find_encoder(AV_CODEC_ID_AAC);
  if (aac == nullptr) return Unsupported(name, "this FFmpeg build has no AAC encoder");
  double rate = o.audio_rate_hz > 0 ? o.audio_rate_hz : audio.sample_rate_hz;
  bool supported = false;
  int next_above = 0;
  for (const int* r = aac->supported_samplerates; r && *r; ++r) {
    if (std::fabs(*r - rate) < 1e-6) supported = true;
    if (*r > rate && (next_above == 0 || *r < next_above)) next_above = *r;
  }
  if (!supported) {
    if (o.audio_rate_hz > 0 || next_above == 0) {
      return InvalidInput(name, "AAC cannot encode audio at " + std::to_string(rate) + " Hz",
                          "use 16000, 22050, 24000, 32000, 44100 or 48000 Hz");
    }
    std::ostringstream msg;
    msg << name << ": AAC has no " << rate << " Hz mode; the audio is resampled to " << next_above
        << " Hz";
    LogInfo(msg.str());
    rate = next_above;
  }
  std::shared_ptr<AacTrack> track(new AacTrack());
  track->impl_ = std::make_unique<Impl>();
  Impl& t = *track->impl_;
  t.name = name;
  t.rate = static_cast<int>(std::lround(rate));
  if (std::fabs(audio.sample_rate_hz - t.rate) > 1e-6) {
    HW_ASSIGN_OR_RETURN(Waveform resampled, ResampleAudio(audio, t.rate));
    t.audio = std::move(resampled.samples);
  } else {
    t.audio = audio.samples;
  }
  // AAC codes [-1, 1]: louder float sources (accepted by the decoder with a warning) are
  // clipped here, as any player would, instead of sending the encoder values it rejects or
  // spins on (a peak of 1e10).
  float peak = 0.0f;
  for (float& v : t.audio) {
    peak = std::max(peak, std::fabs(v));
    v = std::clamp(v, -1.0f, 1.0f);
  }
  if (peak > 1.0f + 1e-6f) {
    std::ostringstream msg;
    msg << name << ": the audio peaks at " << peak << "; clipped to [-1, 1] for AAC";
    LogWarning(msg.str());
  }
  // The native AAC encoder, mono, float planar, with the global header mp4 wants.
  t.enc.reset(avcodec_alloc_context3(aac));
  AVCodecContext* a = t.enc.get();
  a->sample_fmt = AV_SAMPLE_FMT_FLTP;
  a->sample_rate = t.rate;
  AVChannelLayout mono = AV_CHANNEL_LAYOUT_MONO;
  av_channel_layout_copy(&a->ch_layout, &mono);
  a->bit_rate = o.audio_bitrate;
  a->time_base = AVRational{1, t.rate};
  a->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  int err = avcodec_open2(a, aac, nullptr);
  if (err < 0) return InvalidInput(name, "the AAC encoder refused the settings: " + AvError(err));
  if (a->frame_size != kAacFrameSamples) {
    return Internal("unexpected AAC frame size " + std::to_string(a->frame_size));
  }
  t.frame = internal::MakeFrame();
  t.frame->format = AV_SAMPLE_FMT_FLTP;
  t.frame->sample_rate = t.rate;
  av_channel_layout_copy(&t.frame->ch_layout, &mono);
  t.frame->nb_samples = kAacFrameSamples;
  err = av_frame_get_buffer(t.frame.get(), 0);
  if (err < 0) return Internal("av_frame_get_buffer: " + AvError(err));
  t.scratch = internal::MakePacket();
  return track;
}

AacTrack::~AacTrack() = default;

int AacTrack::sample_rate_hz() const { return impl_->rate; }

struct Mp4Writer::Impl {
  std::string name;  // the final path, for messages
  std::filesystem::path part_path;
  Mp4Options opt;
  AVRational fps_q{25, 1};

  OutputFormatPtr oc;
  CodecContextPtr venc;
  AVStream* vst = nullptr;
  AVStream* ast = nullptr;
  SwsPtr sws;
  FramePtr vframe;
  PacketPtr packet;
  std::shared_ptr<AacTrack> track;  // the audio (null: none), perhaps shared with other files
  size_t next_audio_packet = 0;     // the track's packets before this one are muxed
  int audio_rate = 0;
  int64_t video_encoded = 0;  // frames handed to libx264
  bool committed = false;

  // The bounded queue between AddFrame (caller's thread) and the encoder thread.
  std::mutex mu;
  std::condition_variable not_empty;
  std::condition_variable not_full;
  // A queued frame: sRGB for the encoder thread to convert, or yuv420p ready to encode.
  struct Slot {
    ImageU8 rgb;
    FramePtr yuv;  // set: encode this frame as it is
    bool is_yuv = false;
  };
  std::deque<Slot> queue;
  std::vector<Slot> free_frames;
  bool closing = false;
  bool abort = false;
  bool failed = false;
  Status error;
  std::thread thread;

  ~Impl() {
    StopThread(/*abort_now=*/true);
    // Close the file before removing it; encoders and frames go with the members.
    oc.reset();
    if (!committed && !part_path.empty()) {
      std::error_code ec;
      std::filesystem::remove(part_path, ec);
    }
    if (!part_path.empty()) UnregisterPartFile(part_path);
  }

  void StopThread(bool abort_now) {
    {
      std::lock_guard<std::mutex> lock(mu);
      closing = true;
      if (abort_now) abort = true;
    }
    not_empty.notify_all();
    if (thread.joinable()) thread.join();
  }

  // Audio sample count that belongs to the first `frames` video frames:
  // round(frames / fps * rate) exactly, with fps = num / den.
  int64_t AudioSamplesFor(int64_t frames) const {
    const int64_t num = fps_q.num, den = fps_q.den;
    return (2 * frames * audio_rate * den + num) / (2 * num);
  }

  // Hands `packet` (timestamps in `from`) to the muxer as a packet of stream `st`.
  Status Mux(AVRational from, AVStream* st) {
    av_packet_rescale_ts(packet.get(), from, st->time_base);
    packet->stream_index = st->index;
    const int err = av_interleaved_write_frame(oc.get(), packet.get());
    if (err < 0) {
      return IoError(name, "writing the mp4 failed (" + AvError(err) + ")",
                     "check free disk space and permissions");
    }
    return Status::Ok();
  }

  // Muxes what libx264 has finished.
  Status WriteVideoPackets() {
    for (;;) {
      const int err = avcodec_receive_packet(venc.get(), packet.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return Status::Ok();
      if (err < 0) return Internal(std::string("encoding failed: ") + AvError(err));
      if (packet->duration == 0) packet->duration = 1;  // one frame
      HW_RETURN_IF_ERROR(Mux(venc->time_base, vst));
    }
  }

  // One queued frame, or the flush when `slot` is null.
  Status EncodeVideo(Slot* slot) {
    if (slot == nullptr) {
      const int err = avcodec_send_frame(venc.get(), nullptr);
      if (err < 0) return Internal("libx264 flush: " + AvError(err));
      return WriteVideoPackets();
    }
    AVFrame* frame = slot->yuv.get();
    if (!slot->is_yuv) {
      int err = av_frame_make_writable(vframe.get());
      if (err < 0) return Internal("av_frame_make_writable: " + AvError(err));
      const uint8_t* src[1] = {slot->rgb.data.data()};
      const int src_stride[1] = {3 * slot->rgb.width};
      sws_scale(sws.get(), src, src_stride, 0, slot->rgb.height, vframe->data, vframe->linesize);
      frame = vframe.get();
    }
    frame->pts = video_encoded++;
    const int err = avcodec_send_frame(venc.get(), frame);
    if (err < 0) return Internal("libx264: " + AvError(err));
    return WriteVideoPackets();
  }

  // A yuv420p frame of the video's size and tags (the swscale target and each tile slot).
  Result<FramePtr> NewYuvFrame() const {
    FramePtr f = internal::MakeFrame();
    f->format = AV_PIX_FMT_YUV420P;
    f->width = opt.width;
    f->height = opt.height;
    f->colorspace = AVCOL_SPC_BT709;
    f->color_primaries = AVCOL_PRI_BT709;
    f->color_trc = AVCOL_TRC_BT709;
    f->color_range = AVCOL_RANGE_MPEG;
    const int err = av_frame_get_buffer(f.get(), 0);
    if (err < 0) return Internal("av_frame_get_buffer: " + AvError(err));
    return f;
  }

  // Muxes the track's AAC packets that belong to the audio up to sample `limit` (AacTrack
  // encodes them if no other file of the track has yet).
  Status WriteAudioUpTo(int64_t limit, bool final) {
    if (!track) return Status::Ok();
    HW_ASSIGN_OR_RETURN(std::vector<const AVPacket*> list,
                        track->impl().Take(limit, final, &next_audio_packet));
    for (const AVPacket* p : list) {
      const int err = av_packet_ref(packet.get(), p);
      if (err < 0) return Internal("av_packet_ref: " + AvError(err));
      HW_RETURN_IF_ERROR(Mux(AVRational{1, audio_rate}, ast));
    }
    return Status::Ok();
  }

  Status EncodeFrame(Slot& slot) {
    HW_RETURN_IF_ERROR(EncodeVideo(&slot));
    return WriteAudioUpTo(AudioSamplesFor(video_encoded), /*final=*/false);
  }

  // A free slot for the caller to fill, once the queue has room (or the encoder's error).
  Result<Slot> TakeSlot() {
    Slot slot;
    std::unique_lock<std::mutex> lock(mu);
    not_full.wait(lock,
                  [&] { return static_cast<int>(queue.size()) < opt.queue_frames || failed; });
    if (failed) return error;
    if (!free_frames.empty()) {
      slot = std::move(free_frames.back());
      free_frames.pop_back();
    }
    return slot;
  }

  void Queue(Slot slot) {
    {
      std::lock_guard<std::mutex> lock(mu);
      queue.push_back(std::move(slot));
    }
    not_empty.notify_one();
  }

  void Run() {
    for (;;) {
      Slot slot;
      {
        std::unique_lock<std::mutex> lock(mu);
        not_empty.wait(lock, [&] { return !queue.empty() || closing; });
        if (abort || queue.empty()) return;
        slot = std::move(queue.front());
        queue.pop_front();
      }
      not_full.notify_one();
      bool skip;
      {
        std::lock_guard<std::mutex> lock(mu);
        skip = failed;
      }
      Status s = skip ? Status::Ok() : EncodeFrame(slot);
      {
        std::lock_guard<std::mutex> lock(mu);
        free_frames.push_back(std::move(slot));
        if (!s.ok() && !failed) {
          failed = true;
          error = s;
        }
      }
      not_full.notify_one();
    }
  }
};

Result<std::unique_ptr<Mp4Writer>> Mp4Writer::Create(const std::filesystem::path& final_path,
                                                     const Mp4Options& options,
                                                     const Waveform* audio) {
  std::shared_ptr<AacTrack> track;
  if (audio != nullptr) {
    // Bad samples must fail before any file exists.
    HW_ASSIGN_OR_RETURN(track, AacTrack::Create(final_path.string(), *audio, options));
  }
  return CreateWithTrack(final_path, options, std::move(track));
}

Result<std::unique_ptr<Mp4Writer>> Mp4Writer::CreateWithTrack(
    const std::filesystem::path& final_path, const Mp4Options& options,
    std::shared_ptr<AacTrack> audio) {
  internal::InitFfmpegLogging();
  const std::string name = final_path.string();
  const Mp4Options& o = options;
  if (o.width <= 0 || o.height <= 0 || o.width % 2 != 0 || o.height % 2 != 0 || o.width > 16384 ||
      o.height > 16384) {
    return InvalidInput(name,
                        "video size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                            " is not allowed: yuv420p needs positive even width and height",
                        "use an even size such as 1280x720");
  }
  if (!std::isfinite(o.fps) || o.fps <= 0 || o.fps > 1000) {
    return InvalidInput(name, "frame rate must be in (0, 1000] fps", "use e.g. 25");
  }
  static constexpr const char* kPresets[] = {"ultrafast", "superfast", "veryfast", "faster",
                                             "fast",      "medium",    "slow",     "slower",
                                             "veryslow",  "placebo"};
  if (std::find(std::begin(kPresets), std::end(kPresets), o.preset) == std::end(kPresets)) {
    return InvalidInput(name, "unknown libx264 preset '" + o.preset + "'",
                        "use one of ultrafast, superfast, veryfast, faster, fast, medium, slow, "
                        "slower, veryslow, placebo");
  }
  if (o.crf < 0 || o.crf > 51) return InvalidInput(name, "crf must be in 0..51", "use e.g. 20");
  if (o.threads < 0) return InvalidInput(name, "threads must be >= 0 (0 = auto)");
  if (o.queue_frames < 1) return InvalidInput(name, "queue_frames must be >= 1");

  auto impl = std::make_unique<Impl>();
  impl->name = name;
  impl->opt = o;
  impl->fps_q = av_d2q(o.fps, 100000);
  if (impl->fps_q.num <= 0 || impl->fps_q.den <= 0) {
    return InvalidInput(name, "frame rate cannot be represented", "use e.g. 25");
  }

  impl->track = std::move(audio);
  if (impl->track) impl->audio_rate = impl->track->sample_rate_hz();

  std::error_code ec;
  if (final_path.has_parent_path()) {
    std::filesystem::create_directories(final_path.parent_path(), ec);
    if (ec) {
      return IoError(name, "cannot create the output directory: " + ec.message(),
                     "check the path and permissions");
    }
  }
  if (std::filesystem::is_directory(final_path, ec)) {
    return InvalidInput(name, "is a directory", "give a file name ending in .mp4");
  }
  impl->part_path = PartPath(final_path);
  const std::string part = impl->part_path.string();

  AVFormatContext* raw_oc = nullptr;
  int err = avformat_alloc_output_context2(&raw_oc, nullptr, "mp4", part.c_str());
  if (err < 0 || raw_oc == nullptr) return Internal("mp4 muxer: " + AvError(err));
  impl->oc.reset(raw_oc);
  AVFormatContext* oc = raw_oc;
  const bool global_header = (oc->oformat->flags & AVFMT_GLOBALHEADER) != 0;

  // Video: libx264, yuv420p, BT.709 (tagged, and the matrix swscale uses).
  const AVCodec* x264 = avcodec_find_encoder_by_name("libx264");
  if (x264 == nullptr) {
    return Unsupported(name, "this FFmpeg build has no libx264 encoder",
                       "install Debian's libavcodec59 with x264 (scripts/install-deps.sh)");
  }
  impl->venc.reset(avcodec_alloc_context3(x264));
  AVCodecContext* v = impl->venc.get();
  v->width = o.width;
  v->height = o.height;
  v->pix_fmt = AV_PIX_FMT_YUV420P;
  v->time_base = av_inv_q(impl->fps_q);
  v->framerate = impl->fps_q;
  v->sample_aspect_ratio = AVRational{1, 1};
  v->colorspace = AVCOL_SPC_BT709;
  v->color_primaries = AVCOL_PRI_BT709;
  v->color_trc = AVCOL_TRC_BT709;
  v->color_range = AVCOL_RANGE_MPEG;
  v->chroma_sample_location = AVCHROMA_LOC_LEFT;
  v->thread_count = o.threads;
  if (global_header) v->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* vopts = nullptr;
  av_dict_set(&vopts, "preset", o.preset.c_str(), 0);
  av_dict_set(&vopts, "crf", std::to_string(o.crf).c_str(), 0);
  err = avcodec_open2(v, x264, &vopts);
  av_dict_free(&vopts);
  if (err < 0) {
    return InvalidInput(name,
                        "libx264 refused the settings (preset '" + o.preset + "', crf " +
                            std::to_string(o.crf) + "): " + AvError(err),
                        "use a preset from ultrafast .. veryslow");
  }
  impl->vst = avformat_new_stream(oc, nullptr);
  if (impl->vst == nullptr) return Internal("avformat_new_stream failed");
  err = avcodec_parameters_from_context(impl->vst->codecpar, v);
  if (err < 0) return Internal("avcodec_parameters_from_context: " + AvError(err));
  impl->vst->time_base = v->time_base;
  impl->vst->avg_frame_rate = impl->fps_q;
  impl->vst->r_frame_rate = impl->fps_q;

  impl->sws = internal::MakeRgbToYuv420(o.width, o.height);
  if (!impl->sws) return Internal("sws_getContext failed");
  HW_ASSIGN_OR_RETURN(impl->vframe, impl->NewYuvFrame());

  // Audio: the track's AAC stream.
  if (impl->track) {
    impl->ast = avformat_new_stream(oc, nullptr);
    if (impl->ast == nullptr) return Internal("avformat_new_stream failed");
    AacTrack::Impl& t = impl->track->impl();
    {
      std::lock_guard<std::mutex> lock(t.mu);
      err = avcodec_parameters_from_context(impl->ast->codecpar, t.enc.get());
    }
    if (err < 0) return Internal("avcodec_parameters_from_context: " + AvError(err));
    impl->ast->time_base = AVRational{1, impl->audio_rate};
  }
  impl->packet = internal::MakePacket();

  RegisterPartFile(impl->part_path);  // an interrupt removes it (core/interrupt.h)
  err = avio_open(&oc->pb, part.c_str(), AVIO_FLAG_WRITE);
  if (err < 0) {
    return IoError(impl->name, "cannot open for writing (" + AvError(err) + ")",
                   "check that the folder exists and is writable");
  }
  AVDictionary* mux_opts = nullptr;
  av_dict_set(&mux_opts, "movflags", "+faststart", 0);
  err = avformat_write_header(oc, &mux_opts);
  av_dict_free(&mux_opts);
  if (err < 0) return IoError(part, "cannot write the mp4 header (" + AvError(err) + ")");

  std::unique_ptr<Mp4Writer> writer(new Mp4Writer());
  writer->final_path_ = final_path;
  Impl* p = impl.get();
  impl->thread = std::thread([p] { p->Run(); });
  writer->impl_ = std::move(impl);
  return writer;
}

Mp4Writer::~Mp4Writer() = default;

Status Mp4Writer::AddFrame(const ImageU8& frame) {
  Impl& m = *impl_;
  if (finished_) return Internal("Mp4Writer::AddFrame called after Finish()");
  if (frame.width != m.opt.width || frame.height != m.opt.height ||
      frame.data.size() != static_cast<size_t>(frame.width) * frame.height * 3) {
    return InvalidInput(m.name,
                        "frame " + std::to_string(frames_added_) + " is " +
                            std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                            ", the video is " + std::to_string(m.opt.width) + "x" +
                            std::to_string(m.opt.height),
                        "render every frame at the video size");
  }
  HW_ASSIGN_OR_RETURN(Impl::Slot slot, m.TakeSlot());
  // Copy outside the lock: the encoder thread keeps working meanwhile.
  slot.is_yuv = false;
  slot.rgb.width = frame.width;
  slot.rgb.height = frame.height;
  slot.rgb.data = frame.data;
  m.Queue(std::move(slot));
  ++frames_added_;
  return Status::Ok();
}

Status Mp4Writer::AddFrameTiles(std::initializer_list<const Yuv420Frame*> tiles) {
  Impl& m = *impl_;
  if (finished_) return Internal("Mp4Writer::AddFrameTiles called after Finish()");
  int width = 0;
  for (const Yuv420Frame* t : tiles) {
    const size_t luma = static_cast<size_t>(t->width) * t->height;
    if (t->height != m.opt.height || t->width <= 0 || t->width % 2 != 0 || t->y.size() != luma ||
        t->u.size() != luma / 4 || t->v.size() != luma / 4) {
      return InvalidInput(m.name,
                          "frame " + std::to_string(frames_added_) + " has a " +
                              std::to_string(t->width) + "x" + std::to_string(t->height) +
                              " yuv420p tile; the video is " + std::to_string(m.opt.height) +
                              " rows high",
                          "convert frames rendered at the video's height");
    }
    width += t->width;
  }
  if (width != m.opt.width) {
    return InvalidInput(m.name,
                        "frame " + std::to_string(frames_added_) + "'s tiles are " +
                            std::to_string(width) + " pixels wide in all, the video is " +
                            std::to_string(m.opt.width),
                        "give tiles whose widths add up to the video's width");
  }
  HW_ASSIGN_OR_RETURN(Impl::Slot slot, m.TakeSlot());
  if (!slot.yuv) {
    HW_ASSIGN_OR_RETURN(slot.yuv, m.NewYuvFrame());
  }
  // The encoder may still hold a reference to this slot's buffers: copy-on-write.
  const int err = av_frame_make_writable(slot.yuv.get());
  if (err < 0) return Internal("av_frame_make_writable: " + AvError(err));
  AVFrame* f = slot.yuv.get();
  int x0 = 0;  // luma column of the tile
  for (const Yuv420Frame* t : tiles) {
    for (int plane = 0; plane < 3; ++plane) {
      const int shift = plane == 0 ? 0 : 1;
      const int w = t->width >> shift, h = t->height >> shift;
      const uint8_t* src = plane == 0 ? t->y.data() : plane == 1 ? t->u.data() : t->v.data();
      for (int row = 0; row < h; ++row) {
        std::memcpy(
            f->data[plane] + static_cast<ptrdiff_t>(row) * f->linesize[plane] + (x0 >> shift),
            src + static_cast<size_t>(row) * w, static_cast<size_t>(w));
      }
    }
    x0 += t->width;
  }
  slot.is_yuv = true;
  m.Queue(std::move(slot));
  ++frames_added_;
  return Status::Ok();
}

Status Mp4Writer::Finish() {
  if (finished_) return Internal("Mp4Writer::Finish called twice");
  finished_ = true;
  Impl& m = *impl_;
  m.StopThread(/*abort_now=*/false);  // encodes what is queued, then returns
  if (m.failed) return m.error;
  if (frames_added_ == 0) {
    return InvalidInput(m.name, "no frames were added", "add at least one frame before Finish()");
  }
  HW_RETURN_IF_ERROR(m.EncodeVideo(nullptr));
  HW_RETURN_IF_ERROR(m.WriteAudioUpTo(m.AudioSamplesFor(m.video_encoded), /*final=*/true));
  int err = av_write_trailer(m.oc.get());
  if (err < 0) {
    return IoError(m.name, "finishing the mp4 failed (" + AvError(err) + ")",
                   "check free disk space");
  }
  err = avio_closep(&m.oc->pb);
  if (err < 0) return IoError(m.name, "closing the file failed (" + AvError(err) + ")");
  std::error_code ec;
  std::filesystem::rename(m.part_path, final_path_, ec);
  if (ec) {
    return IoError(m.name, "cannot rename " + m.part_path.string() + ": " + ec.message(),
                   "check permissions of the output directory");
  }
  m.committed = true;
  return Status::Ok();
}

}  // namespace headwarp::media
