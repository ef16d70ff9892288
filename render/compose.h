// Compositing of rendered frames: two frames side by side (the A-B stimulus layout) and
// text labels drawn with a small built-in 5x7 bitmap font (upper-case letters, digits and
// common punctuation; lower case is drawn as upper case), on one line or wrapped to fit.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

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

// Text that must be readable at any frame width (attention checks). FitLabel breaks `text`
// into lines at spaces so that every line fits `max_width_px` at style.scale; when a word
// does not fit on a line at that scale, the scale is lowered (down to 1 dot per pixel), and
// a word wider than the width even then is broken. Lines are 3 dots apart.
struct LabelLayout {
  int scale = 1;
  std::vector<std::string> lines;
  int width_px = 0;  // the widest line, with its shadow
  int height_px = 0;
};
LabelLayout FitLabel(std::string_view text, int max_width_px, const LabelStyle& style = {});
// Draws FitLabel(text, image width minus a margin of 2 dots per side) with each line centred
// horizontally and the first line's top at y0; returns the layout drawn.
LabelLayout DrawFittedLabel(ImageU8& image, std::string_view text, int y0,
                            const LabelStyle& style = {});

}  // namespace headwarp::render
