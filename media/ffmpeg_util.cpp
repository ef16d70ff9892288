#include "media/ffmpeg_util.h"

#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <system_error>

#include "core/log.h"

namespace headwarp::media::internal {

std::string AvError(int errnum) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  if (av_strerror(errnum, buf, sizeof(buf)) < 0) {
    std::snprintf(buf, sizeof(buf), "FFmpeg error %d", errnum);
  }
  return buf;
}

namespace {
void LogCallback(void* /*avcl*/, int level, const char* fmt, va_list args) {
  if (level > AV_LOG_WARNING || GetLogLevel() > LogLevel::kDebug) return;
  char line[1024];
  std::vsnprintf(line, sizeof(line), fmt, args);
  std::string message = std::string("ffmpeg: ") + line;
  while (!message.empty() && message.back() == '\n') message.pop_back();
  LogDebug(message);
}
}  // namespace

void InitFfmpegLogging() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(LogCallback); });
}

FramePtr MakeFrame() {
  FramePtr f(av_frame_alloc());
  HW_CHECK(f != nullptr) << "av_frame_alloc: out of memory";
  return f;
}

PacketPtr MakePacket() {
  PacketPtr p(av_packet_alloc());
  HW_CHECK(p != nullptr) << "av_packet_alloc: out of memory";
  return p;
}

Result<InputFormatPtr> OpenInput(const std::filesystem::path& path) {
  InitFfmpegLogging();
  const std::string name = path.string();
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) {
    return NotFound(name, "no such file", "check the path");
  }
  if (std::filesystem::is_directory(st)) {
    return InvalidInput(name, "is a directory, not a media file", "give the path of a file");
  }
  if (!std::filesystem::is_regular_file(st)) {
    return InvalidInput(name, "is not a regular file", "give the path of a media file");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return IoError(name, "cannot read the file size: " + ec.message());
  if (size == 0) {
    return InvalidInput(name, "is empty (0 bytes)", "re-export or re-copy the file");
  }
  AVFormatContext* raw = nullptr;
  int err = avformat_open_input(&raw, name.c_str(), nullptr, nullptr);
  if (err < 0) {
    if (err == AVERROR(EACCES)) return IoError(name, "permission denied", "check permissions");
    return InvalidInput(name, "not a media file FFmpeg can read (" + AvError(err) + ")",
                        "check that it is an audio/video file and not truncated");
  }
  InputFormatPtr fmt(raw);
  err = avformat_find_stream_info(fmt.get(), nullptr);
  if (err < 0) {
    return InvalidInput(name, "cannot read the stream information (" + AvError(err) + ")",
                        "the file may be truncated or corrupt");
  }
  return fmt;
}

Result<CodecContextPtr> OpenDecoder(const std::filesystem::path& path, AVFormatContext* fmt,
                                    int stream_index) {
  const std::string name = path.string();
  const AVCodecParameters* par = fmt->streams[stream_index]->codecpar;
  const AVCodec* codec = avcodec_find_decoder(par->codec_id);
  if (codec == nullptr) {
    return Unsupported(name,
                       std::string("no decoder for codec '") + avcodec_get_name(par->codec_id) +
                           "' in this FFmpeg build",
                       "convert the file to WAV or FLAC with ffmpeg");
  }
  CodecContextPtr ctx(avcodec_alloc_context3(codec));
  if (!ctx) return Internal("avcodec_alloc_context3 failed");
  int err = avcodec_parameters_to_context(ctx.get(), par);
  if (err < 0) return Internal("avcodec_parameters_to_context: " + AvError(err));
  ctx->pkt_timebase = fmt->streams[stream_index]->time_base;
  err = avcodec_open2(ctx.get(), codec, nullptr);
  if (err < 0) {
    return InvalidInput(
        name, std::string("cannot open the ") + codec->name + " decoder (" + AvError(err) + ")",
        "the stream parameters may be corrupt");
  }
  return ctx;
}

SwsPtr MakeRgbToYuv420(int width, int height) {
  SwsPtr sws(sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P,
                            SWS_BICUBIC, nullptr, nullptr, nullptr));
  if (!sws) return sws;
  // inv_table describes the (unused) source YUV space; table the output: BT.709, limited range.
  sws_setColorspaceDetails(sws.get(), sws_getCoefficients(SWS_CS_DEFAULT), 1,
                           sws_getCoefficients(SWS_CS_ITU709), 0, 0, 1 << 16, 1 << 16);
  return sws;
}

}  // namespace headwarp::media::internal
