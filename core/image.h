// Images: linear-light float RGB (what the renderer accumulates) and sRGB 8-bit RGB (what
// encoders and PNG files take). Row-major, top row first, 3 interleaved channels, no padding.
#pragma once

#include <cstdint>
#include <vector>

#include "core/check.h"

namespace headwarp {

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;  // width * height * 3

  Image() = default;
  Image(int w, int h, T fill = T{}) : width(w), height(h), data(size_t(w) * h * 3, fill) {
    HW_CHECK(w >= 0 && h >= 0) << w << "x" << h;
  }
  T* at(int x, int y) { return &data[(size_t(y) * width + x) * 3]; }
  const T* at(int x, int y) const { return &data[(size_t(y) * width + x) * 3]; }
  bool empty() const { return data.empty(); }
};

using ImageF = Image<float>;     // linear light, nominally [0, 1], may exceed 1
using ImageU8 = Image<uint8_t>;  // sRGB-encoded

// IEC 61966-2-1 transfer functions on [0, 1].
float LinearToSrgb(float linear);
float SrgbToLinear(float srgb);

// Clamps to [0, 1], encodes with the sRGB curve and rounds to nearest.
ImageU8 ToSrgb8(const ImageF& linear);
ImageF ToLinear(const ImageU8& srgb);

// Copies `src` into `dst` with its top-left corner at (x0, y0); must fit.
void Blit(const ImageU8& src, int x0, int y0, ImageU8& dst);

}  // namespace headwarp
