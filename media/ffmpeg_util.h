// Private to media/: RAII holders for FFmpeg handles and helpers shared by the media files.
// The only header (with the .cpp files of media/) that includes FFmpeg headers.
#pragma once

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/avutil.h>
#include <libavutil/channel_layout.h>
#include <libavutil/opt.h>
#include <libavutil/pixdesc.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}

#include <filesystem>
#include <memory>
#include <string>

#include "core/status.h"

namespace headwarp::media::internal {

struct InputFormatDeleter {
  void operator()(AVFormatContext* c) const { avformat_close_input(&c); }
};
struct OutputFormatDeleter {
  void operator()(AVFormatContext* c) const {
    if (c->pb && !(c->oformat->flags & AVFMT_NOFILE)) avio_closep(&c->pb);
    avformat_free_context(c);
  }
};
struct CodecContextDeleter {
  void operator()(AVCodecContext* c) const { avcodec_free_context(&c); }
};
struct FrameDeleter {
  void operator()(AVFrame* f) const { av_frame_free(&f); }
};
struct PacketDeleter {
  void operator()(AVPacket* p) const { av_packet_free(&p); }
};
struct SwrDeleter {
  void operator()(SwrContext* s) const { swr_free(&s); }
};
struct SwsDeleter {
  void operator()(SwsContext* s) const { sws_freeContext(s); }
};

using InputFormatPtr = std::unique_ptr<AVFormatContext, InputFormatDeleter>;
using OutputFormatPtr = std::unique_ptr<AVFormatContext, OutputFormatDeleter>;
using CodecContextPtr = std::unique_ptr<AVCodecContext, CodecContextDeleter>;
using FramePtr = std::unique_ptr<AVFrame, FrameDeleter>;
using PacketPtr = std::unique_ptr<AVPacket, PacketDeleter>;
using SwrPtr = std::unique_ptr<SwrContext, SwrDeleter>;
using SwsPtr = std::unique_ptr<SwsContext, SwsDeleter>;

// av_strerror as a std::string (av_err2str does not compile in C++).
std::string AvError(int errnum);

// Routes FFmpeg's own log lines to headwarp's debug log (libraries never print); call before
// any FFmpeg use. Idempotent and thread-safe.
void InitFfmpegLogging();

FramePtr MakeFrame();
PacketPtr MakePacket();

// The one sRGB -> video conversion (Mp4Writer and YuvConverter): RGB24 width x height ->
// yuv420p of the same size, bicubic chroma filter, BT.709 matrix, limited range. Null when
// swscale refuses the size.
SwsPtr MakeRgbToYuv420(int width, int height);

// Checks that `path` is a non-empty regular file, then opens it with libavformat and reads
// its stream information. NotFound / InvalidInput naming the file otherwise.
Result<InputFormatPtr> OpenInput(const std::filesystem::path& path);

// A decoder opened for stream `stream_index` of `fmt`.
Result<CodecContextPtr> OpenDecoder(const std::filesystem::path& path, AVFormatContext* fmt,
                                    int stream_index);

}  // namespace headwarp::media::internal
