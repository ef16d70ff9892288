// YUV 4:2:0 frames: what H.264 encodes. Converting each rendered head once and composing
// side-by-side frames from the planes costs a third of converting every file's RGB frame.
//
//   media::YuvConverter conv;                          // reusable; one per thread
//   media::Yuv420Frame left, right;
//   HW_RETURN_IF_ERROR(conv.Convert(rendered_a, &left));
//   HW_RETURN_IF_ERROR(conv.Convert(rendered_b, &right));
//   HW_RETURN_IF_ERROR(pair_writer->AddFrameTiles({&left, &right}));   // 2w x h video
//
// The conversion is Mp4Writer's own (libswscale, bicubic, BT.709 matrix, limited range,
// chroma sited left), so a single-head video is byte-identical whichever AddFrame it is
// given. Tiles at even offsets share no chroma sample; the side-by-side MP4s of
// render-compare came out byte-identical to converting the joined RGB frame.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/image.h"
#include "core/status.h"

namespace headwarp::media {

// Planar yuv420p, rows without padding: y is width x height, u and v (width/2) x (height/2).
struct Yuv420Frame {
  int width = 0;   // even
  int height = 0;  // even
  std::vector<uint8_t> y, u, v;
};

class YuvConverter {
 public:
  YuvConverter();
  ~YuvConverter();
  YuvConverter(const YuvConverter&) = delete;
  YuvConverter& operator=(const YuvConverter&) = delete;

  // sRGB 8-bit -> yuv420p (BT.709, limited range). `out` is resized as needed. InvalidInput
  // for an odd or empty size or a frame whose data does not match its size.
  Status Convert(const ImageU8& srgb, Yuv420Frame* out);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace headwarp::media
