// ProbeMedia / ReadVideoFrames (media/video_reader.h).
#include "media/video_reader.h"

#include <cstdio>
#include <fstream>

#include "media/ffmpeg_util.h"

namespace headwarp::media {
namespace {

using internal::AvError;

double Seconds(int64_t ts, AVRational tb) {
  return ts == AV_NOPTS_VALUE ? 0.0 : static_cast<double>(ts) * av_q2d(tb);
}

// True when an ISO-BMFF file's top-level "moov" box precedes its "mdat" box.
bool MoovBeforeMdat(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  uint64_t offset = 0;
  for (int box = 0; box < 64 && in; ++box) {
    unsigned char h[16];
    in.seekg(static_cast<std::streamoff>(offset));
    if (!in.read(reinterpret_cast<char*>(h), 8)) return false;
    uint64_t size = (uint64_t{h[0]} << 24) | (uint64_t{h[1]} << 16) | (uint64_t{h[2]} << 8) | h[3];
    const std::string type(reinterpret_cast<char*>(h + 4), 4);
    if (type == "moov") return true;
    if (type == "mdat") return false;
    if (size == 1) {
      if (!in.read(reinterpret_cast<char*>(h + 8), 8)) return false;
      size = 0;
      for (int i = 8; i < 16; ++i) size = (size << 8) | h[i];
    }
    if (size < 8) return false;
    offset += size;
  }
  return false;
}

}  // namespace

const StreamInfo* MediaInfo::FirstOf(StreamType type) const {
  for (const auto& s : streams) {
    if (s.type == type) return &s;
  }
  return nullptr;
}

Result<MediaInfo> ProbeMedia(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(auto fmt, internal::OpenInput(path));
  MediaInfo info;
  info.path = path.string();
  info.container = fmt->iformat->name;
  info.duration_s =
      fmt->duration == AV_NOPTS_VALUE ? 0.0 : static_cast<double>(fmt->duration) / AV_TIME_BASE;
  info.faststart = MoovBeforeMdat(path);
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    const AVStream* st = fmt->streams[i];
    const AVCodecParameters* par = st->codecpar;
    StreamInfo s;
    s.index = static_cast<int>(i);
    s.codec = avcodec_get_name(par->codec_id);
    s.start_s = Seconds(st->start_time, st->time_base);
    s.duration_s = Seconds(st->duration, st->time_base);
    s.bit_rate = par->bit_rate;
    if (par->codec_type == AVMEDIA_TYPE_VIDEO) {
      s.type = StreamType::kVideo;
      const char* pf = av_get_pix_fmt_name(static_cast<AVPixelFormat>(par->format));
      s.pixel_format = pf ? pf : "unknown";
      const char* cs = av_color_space_name(par->color_space);
      s.color_space = cs ? cs : "unknown";
      s.width = par->width;
      s.height = par->height;
      s.frame_rate_hz = st->avg_frame_rate.den ? av_q2d(st->avg_frame_rate) : 0.0;
    } else if (par->codec_type == AVMEDIA_TYPE_AUDIO) {
      s.type = StreamType::kAudio;
      s.sample_rate_hz = par->sample_rate;
      s.channels = par->ch_layout.nb_channels;
    }
    info.streams.push_back(s);
  }
  auto packet = internal::MakePacket();
  for (;;) {
    const int err = av_read_frame(fmt.get(), packet.get());
    if (err == AVERROR_EOF) break;
    if (err < 0) {
      return InvalidInput(info.path, "demuxing failed (" + AvError(err) + ")",
                          "the file may be truncated");
    }
    if (packet->stream_index >= 0 && packet->stream_index < static_cast<int>(info.streams.size())) {
      ++info.streams[static_cast<size_t>(packet->stream_index)].frame_count;
    }
    av_packet_unref(packet.get());
  }
  return info;
}

Status ReadVideoFrames(const std::filesystem::path& path,
                       const std::function<Status(int index, const ImageU8& frame)>& fn) {
  const std::string name = path.string();
  HW_ASSIGN_OR_RETURN(auto fmt, internal::OpenInput(path));
  const int stream = av_find_best_stream(fmt.get(), AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (stream < 0) return InvalidInput(name, "has no video stream");
  HW_ASSIGN_OR_RETURN(auto dec, internal::OpenDecoder(path, fmt.get(), stream));
  auto packet = internal::MakePacket();
  auto frame = internal::MakeFrame();
  internal::SwsPtr sws;
  int sws_w = 0, sws_h = 0, sws_fmt = -1;
  ImageU8 image;
  int index = 0;
  auto drain = [&]() -> Status {
    for (;;) {
      int err = avcodec_receive_frame(dec.get(), frame.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return Status::Ok();
      if (err < 0)
        return InvalidInput(name, "decoding a video frame failed (" + AvError(err) + ")");
      if (!sws || frame->width != sws_w || frame->height != sws_h || frame->format != sws_fmt) {
        sws_w = frame->width;
        sws_h = frame->height;
        sws_fmt = frame->format;
        sws.reset(sws_getContext(sws_w, sws_h, static_cast<AVPixelFormat>(sws_fmt), sws_w, sws_h,
                                 AV_PIX_FMT_RGB24, SWS_BICUBIC | SWS_ACCURATE_RND, nullptr, nullptr,
                                 nullptr));
        if (!sws) return Unsupported(name, "cannot convert its pixel format to RGB");
        const int cs = frame->colorspace == AVCOL_SPC_BT709 ? SWS_CS_ITU709 : SWS_CS_DEFAULT;
        const int full = frame->color_range == AVCOL_RANGE_JPEG ? 1 : 0;
        sws_setColorspaceDetails(sws.get(), sws_getCoefficients(cs), full,
                                 sws_getCoefficients(SWS_CS_DEFAULT), 1, 0, 1 << 16, 1 << 16);
        image = ImageU8(sws_w, sws_h);
      }
      uint8_t* dst[1] = {image.data.data()};
      const int dst_stride[1] = {3 * sws_w};
      sws_scale(sws.get(), frame->data, frame->linesize, 0, sws_h, dst, dst_stride);
      av_frame_unref(frame.get());
      HW_RETURN_IF_ERROR(fn(index++, image));
    }
  };
  for (;;) {
    const int err = av_read_frame(fmt.get(), packet.get());
    if (err == AVERROR_EOF) break;
    if (err < 0) return InvalidInput(name, "demuxing failed (" + AvError(err) + ")");
    if (packet->stream_index == stream) {
      const int sent = avcodec_send_packet(dec.get(), packet.get());
      av_packet_unref(packet.get());
      if (sent < 0) return InvalidInput(name, "corrupt video packet (" + AvError(sent) + ")");
    } else {
      av_packet_unref(packet.get());
    }
    HW_RETURN_IF_ERROR(drain());
  }
  avcodec_send_packet(dec.get(), nullptr);
  return drain();
}

}  // namespace headwarp::media
