#include "core/image.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

namespace headwarp {

float LinearToSrgb(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

float SrgbToLinear(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

namespace {

// Encoding by table: 4096 linear steps, each mapped through the exact curve; the steep toe
// near black is evaluated exactly. The result is deterministic and within one code value of
// the direct formula.
struct SrgbTable {
  static constexpr int kSize = 4096;
  std::array<uint8_t, kSize + 1> code{};
  SrgbTable() {
    for (int i = 0; i <= kSize; ++i) {
      const float v = LinearToSrgb(static_cast<float>(i) / kSize);
      code[i] = static_cast<uint8_t>(std::lround(v * 255.0f));
    }
  }
};

uint8_t Encode(float v, const SrgbTable& t) {
  if (!(v > 0.0f)) return 0;  // also NaN -> 0
  if (v >= 1.0f) return 255;
  if (v < 0.0031308f * 4) {  // steep toe: evaluate exactly
    return static_cast<uint8_t>(std::lround(LinearToSrgb(v) * 255.0f));
  }
  return t.code[static_cast<int>(v * SrgbTable::kSize + 0.5f)];
}

}  // namespace

ImageU8 ToSrgb8(const ImageF& linear) {
  static const SrgbTable table;
  ImageU8 out(linear.width, linear.height);
  for (size_t i = 0; i < linear.data.size(); ++i) out.data[i] = Encode(linear.data[i], table);
  return out;
}

ImageF ToLinear(const ImageU8& srgb) {
  ImageF out(srgb.width, srgb.height);
  for (size_t i = 0; i < srgb.data.size(); ++i) {
    out.data[i] = SrgbToLinear(static_cast<float>(srgb.data[i]) / 255.0f);
  }
  return out;
}

void Blit(const ImageU8& src, int x0, int y0, ImageU8& dst) {
  HW_CHECK(x0 >= 0 && y0 >= 0 && x0 + src.width <= dst.width && y0 + src.height <= dst.height)
      << "blit of " << src.width << "x" << src.height << " at " << x0 << "," << y0 << " into "
      << dst.width << "x" << dst.height;
  for (int y = 0; y < src.height; ++y) {
    std::memcpy(dst.at(x0, y0 + y), src.at(0, y), size_t(src.width) * 3);
  }
}

}  // namespace headwarp
