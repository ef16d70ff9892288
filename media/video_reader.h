// Reading media back: stream descriptions and decoded video frames. Used to check what
// Mp4Writer wrote (tests, render-compare self-checks) and to inspect any file FFmpeg reads.
//
//   HW_ASSIGN_OR_RETURN(MediaInfo info, media::ProbeMedia("a.mp4"));
//   const StreamInfo* v = info.FirstOf(StreamType::kVideo);
//   HW_RETURN_IF_ERROR(media::ReadVideoFrames("a.mp4", [](int i, const ImageU8& f) {...}));
//
// ProbeMedia demuxes the whole file and counts the packets of each stream (for video, one
// packet is one frame). ReadVideoFrames decodes the first video stream and converts every
// frame to sRGB 8-bit RGB with swscale, using the matrix the stream is tagged with (BT.709
// when tagged so, BT.601 otherwise), in presentation order. The audio of a media file is
// read with media::DecodeAudio (audio.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/status.h"

namespace headwarp::media {

enum class StreamType { kVideo, kAudio, kOther };

struct StreamInfo {
  StreamType type = StreamType::kOther;
  int index = -1;               // stream index in the container
  std::string codec;            // e.g. "h264", "aac"
  std::string pixel_format;     // video: e.g. "yuv420p"
  std::string color_space;      // video: matrix tag, e.g. "bt709", "unknown"
  int width = 0;                // video, pixels
  int height = 0;               // video, pixels
  double frame_rate_hz = 0.0;   // video: average frame rate
  int64_t frame_count = 0;      // packets demuxed (video: frames; audio: coded frames)
  double start_s = 0.0;         // the stream's start time
  double duration_s = 0.0;      // the stream's duration as the container reports it
  double sample_rate_hz = 0.0;  // audio
  int channels = 0;             // audio
  int64_t bit_rate = 0;         // bits per second, when known
};

struct MediaInfo {
  std::string path;
  std::string container;    // libavformat's name
  double duration_s = 0.0;  // of the whole file
  bool faststart = false;   // mp4: the moov index precedes the media data
  std::vector<StreamInfo> streams;

  // The first stream of `type`, or null.
  const StreamInfo* FirstOf(StreamType type) const;
};

Result<MediaInfo> ProbeMedia(const std::filesystem::path& path);

// Calls fn(index, frame) for each decoded frame of the first video stream, index from 0;
// stops at and returns the first non-ok Status fn returns.
Status ReadVideoFrames(const std::filesystem::path& path,
                       const std::function<Status(int index, const ImageU8& frame)>& fn);

}  // namespace headwarp::media
