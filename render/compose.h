// Compositing of rendered frames: two frames side by side (the A-B stimulus layout) and
// text labels drawn with a small built-in 5x7 bitmap font (upper-case letters, digits and
// common punctuation; lower case is drawn as upper case).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "core/image.h"

namespace headwarp::render {

// `left` and `right` next to each other; heights must match (checked).
ImageU8 SideBySide(const ImageU8& left, const ImageU8& right);

struct LabelStyle {
  int scale = 3;  // pixels per font dot
  std::array<uint8_t, 3> color{255, 255, 255};
  std::array<uint8_t, 3> shadow{0, 0, 0};  // one-dot drop shadow for legibility
  bool draw_shadow = true;
};

// Draws `text` with its top-left corner at (x0, y0); clipped to the image.
void DrawLabel(ImageU8& image, std::string_view text, int x0, int y0, const LabelStyle& style = {});
// Width and height in pixels that DrawLabel would use.
int LabelWidthPx(std::string_view text, const LabelStyle& style = {});
int LabelHeightPx(const LabelStyle& style = {});

}  // namespace headwarp::render
