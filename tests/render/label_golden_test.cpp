// The attention-check overlay fits any frame width: FitLabel's layout at the two stimulus
// sizes in use (640x720, one head of the default layout; 320x240, a preview-sized frame),
// drawn on a flat background and compared pixel for pixel with committed PNGs (the font is a
// bitmap, so the drawing is exact). HEADWARP_UPDATE_GOLDEN=1 rewrites them; on a mismatch the
// actual image is written under the build folder.
#include <gtest/gtest.h>

#include <cstdlib>

#include "render/compose.h"
#include "render/image_io.h"
#include "tests/common/test_support.h"

namespace headwarp::render {
namespace {

using headwarp::testing::BinDir;
using headwarp::testing::SourceDir;

constexpr const char* kCheck = "Attention check: please choose this video";

// Pixels of the text colour in `img`.
int64_t TextPixels(const ImageU8& img, const LabelStyle& st) {
  int64_t n = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const uint8_t* p = img.at(x, y);
      n += p[0] == st.color[0] && p[1] == st.color[1] && p[2] == st.color[2];
    }
  }
  return n;
}

struct Size {
  int width, height;
};

class LabelGoldenTest : public ::testing::TestWithParam<Size> {};

TEST_P(LabelGoldenTest, AttentionCheckFitsTheFrame) {
  const Size size = GetParam();
  const LabelStyle style;  // the renderer's (scale 3)
  ImageU8 img(size.width, size.height, 0);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      uint8_t* p = img.at(x, y);
      p[0] = 70, p[1] = 80, p[2] = 100;
    }
  }
  const LabelLayout layout = DrawFittedLabel(img, kCheck, LabelHeightPx(style), style);
  ASSERT_FALSE(layout.lines.empty());
  EXPECT_LE(layout.width_px, size.width - 4 * style.scale);
  // Nothing clipped: as many text pixels as the same lines drawn on a canvas wide enough.
  std::string joined;
  for (const std::string& line : layout.lines) joined += (joined.empty() ? "" : " ") + line;
  EXPECT_EQ(joined, "Attention check: please choose this video") << "no word lost or broken";
  LabelStyle at = style;
  at.scale = layout.scale;
  int64_t expected = 0;
  for (const std::string& line : layout.lines) {
    ImageU8 wide(LabelWidthPx(line, at) + 4 * at.scale, LabelHeightPx(at) + 4 * at.scale, 0);
    DrawLabel(wide, line, at.scale, at.scale, at);
    expected += TextPixels(wide, at);
  }
  EXPECT_EQ(TextPixels(img, style), expected);

  const std::string name =
      "attention_check_" + std::to_string(size.width) + "x" + std::to_string(size.height);
  const auto ref_path = SourceDir() / "tests" / "render" / "golden" / (name + ".png");
  if (std::getenv("HEADWARP_UPDATE_GOLDEN") != nullptr) {
    ASSERT_TRUE(WriteImage(ref_path, img).ok());
    GTEST_SKIP() << "HEADWARP_UPDATE_GOLDEN is set: rewrote " << ref_path;
  }
  auto ref = ReadImage(ref_path);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString() << " (regenerate with HEADWARP_UPDATE_GOLDEN=1)";
  if (ref->width != img.width || ref->height != img.height || ref->data != img.data) {
    const auto out_dir = BinDir() / "golden_failures";
    std::filesystem::create_directories(out_dir);
    const auto actual_path = out_dir / (name + ".actual.png");
    EXPECT_TRUE(WriteImage(actual_path, img).ok());
    ADD_FAILURE() << name << " differs from " << ref_path << "; actual: " << actual_path
                  << "\n  If the change is intended: HEADWARP_UPDATE_GOLDEN=1";
  }
}

INSTANTIATE_TEST_SUITE_P(StimulusSizes, LabelGoldenTest,
                         ::testing::Values(Size{640, 720}, Size{320, 240}),
                         [](const ::testing::TestParamInfo<Size>& p) {
                           return std::to_string(p.param.width) + "x" +
                                  std::to_string(p.param.height);
                         });

// The scale drops only when a word does not fit, and a word wider than the frame is broken.
TEST(FitLabelTest, WrapsFirstThenScalesThenBreaks) {
  const LabelStyle st;  // scale 3: 18 px per character
  const LabelLayout wide = FitLabel("AB CD", 1000, st);
  EXPECT_EQ(wide.scale, 3);
  ASSERT_EQ(wide.lines.size(), 1u);
  const LabelLayout wrapped = FitLabel("AB CD", 3 * 18, st);  // "AB CD" is 87 px at scale 3
  EXPECT_EQ(wrapped.scale, 3);
  EXPECT_EQ(wrapped.lines, (std::vector<std::string>{"AB", "CD"}));
  const LabelLayout smaller = FitLabel("ABCDEF", 60, st);  // 105 px at 3, 70 at 2, 35 at 1
  EXPECT_EQ(smaller.scale, 1);
  ASSERT_EQ(smaller.lines.size(), 1u);
  const LabelLayout broken = FitLabel("ABCDEFGHIJ", 20, st);  // 3 characters per line at 1
  EXPECT_EQ(broken.scale, 1);
  EXPECT_EQ(broken.lines, (std::vector<std::string>{"ABC", "DEF", "GHI", "J"}));
  EXPECT_EQ(broken.height_px, 4 * 7 + 3 * 3);
}

}  // namespace
}  // namespace headwarp::render
