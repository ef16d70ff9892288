# headwarp::media: audio decoding/resampling and MP4 writing/reading. The only module that
# includes FFmpeg headers (linked PRIVATE); see media/audio.h, mp4_writer.h, video_reader.h.
headwarp_add_library(media
  SOURCES ffmpeg_util.cpp audio.cpp mp4_writer.cpp video_reader.cpp yuv.cpp
  PUBLIC_DEPS headwarp::core
  PRIVATE_DEPS PkgConfig::LIBAV Threads::Threads)
