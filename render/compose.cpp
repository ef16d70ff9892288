#include "render/compose.h"

#include <algorithm>
#include <cctype>
#include <cstring>

#include "core/check.h"

namespace headwarp::render {
namespace {

// A 5x7 font drawn for this project: each glyph is 7 rows of 5 bits (bit 4 = left column).
struct Glyph {
  char c;
  uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {' ', {0, 0, 0, 0, 0, 0, 0}},
    {'A', {0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001}},
    {'B', {0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110}},
    {'C', {0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110}},
    {'D', {0b11110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11110}},
    {'E', {0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111}},
    {'F', {0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000}},
    {'G', {0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111}},
    {'H', {0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001}},
    {'I', {0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110}},
    {'J', {0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100}},
    {'K', {0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001}},
    {'L', {0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111}},
    {'M', {0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001}},
    {'N', {0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001}},
    {'O', {0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110}},
    {'P', {0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000}},
    {'Q', {0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101}},
    {'R', {0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001}},
    {'S', {0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110}},
    {'T', {0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100}},
    {'U', {0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110}},
    {'V', {0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100}},
    {'W', {0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010}},
    {'X', {0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001}},
    {'Y', {0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100, 0b00100}},
    {'Z', {0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111}},
    {'0', {0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110}},
    {'1', {0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110}},
    {'2', {0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111}},
    {'3', {0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110}},
    {'4', {0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010}},
    {'5', {0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110}},
    {'6', {0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110}},
    {'7', {0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000}},
    {'8', {0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110}},
    {'9', {0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100}},
    {'.', {0, 0, 0, 0, 0, 0b01100, 0b01100}},
    {',', {0, 0, 0, 0, 0b01100, 0b00100, 0b01000}},
    {':', {0, 0b01100, 0b01100, 0, 0b01100, 0b01100, 0}},
    {'-', {0, 0, 0, 0b11111, 0, 0, 0}},
    {'_', {0, 0, 0, 0, 0, 0, 0b11111}},
    {'+', {0, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0}},
    {'=', {0, 0, 0b11111, 0, 0b11111, 0, 0}},
    {'/', {0b00001, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b10000}},
    {'(', {0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010}},
    {')', {0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000}},
    {'%', {0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011}},
    {'?', {0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0, 0b00100}},
    {'!', {0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0, 0b00100}},
    {'\'', {0b00100, 0b00100, 0b01000, 0, 0, 0, 0}},
    {'#', {0b01010, 0b01010, 0b11111, 0b01010, 0b11111, 0b01010, 0b01010}},
};

const uint8_t* GlyphRows(char c) {
  const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  for (const Glyph& g : kFont)
    if (g.c == u) return g.rows;
  return kFont[48].rows;  // '?' for anything unknown
}

void FillDot(ImageU8& img, int x0, int y0, int s, const std::array<uint8_t, 3>& c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y0 + s); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x0 + s); ++x)
      std::memcpy(img.at(x, y), c.data(), 3);
}

}  // namespace

ImageU8 SideBySide(const ImageU8& left, const ImageU8& right) {
  HW_CHECK_EQ(left.height, right.height);
  ImageU8 out(left.width + right.width, left.height);
  Blit(left, 0, 0, out);
  Blit(right, left.width, 0, out);
  return out;
}

int LabelWidthPx(std::string_view text, const LabelStyle& style) {
  if (text.empty()) return 0;
  return static_cast<int>(text.size()) * 6 * style.scale - style.scale;
}
int LabelHeightPx(const LabelStyle& style) { return 7 * style.scale; }

void DrawLabel(ImageU8& image, std::string_view text, int x0, int y0, const LabelStyle& style) {
  const int s = std::max(1, style.scale);
  for (int pass = style.draw_shadow ? 0 : 1; pass < 2; ++pass) {
    const int off = pass == 0 ? s : 0;
    const auto& col = pass == 0 ? style.shadow : style.color;
    for (size_t i = 0; i < text.size(); ++i) {
      const uint8_t* rows = GlyphRows(text[i]);
      for (int r = 0; r < 7; ++r)
        for (int b = 0; b < 5; ++b)
          if (rows[r] & (1 << (4 - b)))
            FillDot(image, x0 + int(i) * 6 * s + b * s + off, y0 + r * s + off, s, col);
    }
  }
}

namespace {

// Greedy word wrap at `scale`; false when some word alone is wider than `max_width_px`
// (unless `break_words`, which then splits it).
bool WrapAt(std::string_view text, int max_width_px, int scale, bool break_words,
            std::vector<std::string>* lines) {
  LabelStyle st;
  st.scale = scale;
  const auto fits = [&](const std::string& line) {
    return LabelWidthPx(line, st) + scale <= max_width_px;  // + the shadow's offset
  };
  lines->clear();
  std::string line;
  size_t pos = 0;
  while (pos < text.size()) {
    while (pos < text.size() && text[pos] == ' ') ++pos;
    if (pos >= text.size()) break;
    size_t end = text.find(' ', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string word(text.substr(pos, end - pos));
    pos = end;
    const std::string joined = line.empty() ? word : line + " " + word;
    if (fits(joined)) {
      line = joined;
      continue;
    }
    if (!line.empty()) lines->push_back(line);
    line.clear();
    while (!fits(word)) {
      if (!break_words) return false;
      size_t n = 1;
      while (n + 1 < word.size() && fits(word.substr(0, n + 1))) ++n;
      lines->push_back(word.substr(0, n));
      word = word.substr(n);
    }
    line = word;
  }
  if (!line.empty()) lines->push_back(line);
  return true;
}

}  // namespace

LabelLayout FitLabel(std::string_view text, int max_width_px, const LabelStyle& style) {
  LabelLayout layout;
  const int start = std::max(1, style.scale);
  for (int scale = start; scale >= 1; --scale) {
    if (WrapAt(text, max_width_px, scale, /*break_words=*/scale == 1, &layout.lines)) {
      layout.scale = scale;
      break;
    }
  }
  LabelStyle st = style;
  st.scale = layout.scale;
  for (const std::string& line : layout.lines) {
    layout.width_px = std::max(layout.width_px, LabelWidthPx(line, st) + layout.scale);
  }
  const int n = static_cast<int>(layout.lines.size());
  layout.height_px = n == 0 ? 0 : n * LabelHeightPx(st) + (n - 1) * 3 * layout.scale;
  return layout;
}

LabelLayout DrawFittedLabel(ImageU8& image, std::string_view text, int y0,
                            const LabelStyle& style) {
  const int margin = 2 * std::max(1, style.scale);
  const LabelLayout layout = FitLabel(text, image.width - 2 * margin, style);
  LabelStyle st = style;
  st.scale = layout.scale;
  int y = y0;
  for (const std::string& line : layout.lines) {
    DrawLabel(image, line, (image.width - LabelWidthPx(line, st)) / 2, y, st);
    y += LabelHeightPx(st) + 3 * layout.scale;
  }
  return layout;
}

}  // namespace headwarp::render
