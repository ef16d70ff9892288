// YuvConverter (media/yuv.h): swscale RGB24 -> yuv420p into tightly packed planes.
#include "media/yuv.h"

#include <string>

#include "media/ffmpeg_util.h"

namespace headwarp::media {

struct YuvConverter::Impl {
  internal::SwsPtr sws;
  int width = 0, height = 0;  // of `sws`
};

YuvConverter::YuvConverter() : impl_(std::make_unique<Impl>()) {}
YuvConverter::~YuvConverter() = default;

Status YuvConverter::Convert(const ImageU8& srgb, Yuv420Frame* out) {
  const int w = srgb.width, h = srgb.height;
  if (w <= 0 || h <= 0 || w % 2 != 0 || h % 2 != 0) {
    return InvalidInput("",
                        "frame of " + std::to_string(w) + "x" + std::to_string(h) +
                            " cannot be converted to yuv420p",
                        "render at a positive even width and height");
  }
  if (srgb.data.size() != static_cast<size_t>(w) * h * 3) {
    return InvalidInput(
        "", "frame data does not match its size " + std::to_string(w) + "x" + std::to_string(h));
  }
  if (!impl_->sws || impl_->width != w || impl_->height != h) {
    impl_->sws = internal::MakeRgbToYuv420(w, h);
    if (!impl_->sws)
      return Internal("sws_getContext failed for " + std::to_string(w) + "x" + std::to_string(h));
    impl_->width = w;
    impl_->height = h;
  }
  out->width = w;
  out->height = h;
  out->y.resize(static_cast<size_t>(w) * h);
  out->u.resize(static_cast<size_t>(w / 2) * (h / 2));
  out->v.resize(out->u.size());
  const uint8_t* src[1] = {srgb.data.data()};
  const int src_stride[1] = {3 * w};
  uint8_t* dst[3] = {out->y.data(), out->u.data(), out->v.data()};
  const int dst_stride[3] = {w, w / 2, w / 2};
  sws_scale(impl_->sws.get(), src, src_stride, 0, h, dst, dst_stride);
  return Status::Ok();
}

}  // namespace headwarp::media
