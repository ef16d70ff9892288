#include "core/image.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/progress.h"

namespace headwarp {
namespace {

TEST(ImageTest, SrgbCurveMatchesTheStandard) {
  EXPECT_FLOAT_EQ(LinearToSrgb(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(LinearToSrgb(1.0f), 1.0f);
  EXPECT_NEAR(LinearToSrgb(0.18f), 0.4614f, 1e-4);    // mid grey
  EXPECT_NEAR(LinearToSrgb(0.002f), 0.02584f, 1e-5);  // linear toe
  for (int i = 0; i <= 100; ++i) {
    const float v = i / 100.0f;
    EXPECT_NEAR(SrgbToLinear(LinearToSrgb(v)), v, 1e-6);
  }
}

TEST(ImageTest, ToSrgb8IsWithinOneCodeOfTheFormulaAndClamps) {
  ImageF img(1024, 1);
  for (int x = 0; x < 1024; ++x) img.at(x, 0)[0] = img.at(x, 0)[1] = img.at(x, 0)[2] = x / 1023.0f;
  const ImageU8 out = ToSrgb8(img);
  for (int x = 0; x < 1024; ++x) {
    const int exact = static_cast<int>(std::lround(LinearToSrgb(x / 1023.0f) * 255.0f));
    EXPECT_LE(std::abs(out.at(x, 0)[0] - exact), 1) << x;
  }
  ImageF odd(3, 1);
  odd.data = {-1.0f, 2.0f, std::nanf(""), 0, 0, 0, 1, 1, 1};
  const ImageU8 o = ToSrgb8(odd);
  EXPECT_EQ(o.data[0], 0);
  EXPECT_EQ(o.data[1], 255);
  EXPECT_EQ(o.data[2], 0);
}

TEST(ImageTest, BlitPlacesPixels) {
  ImageU8 dst(4, 2, 0), src(2, 2, 7);
  Blit(src, 2, 0, dst);
  EXPECT_EQ(dst.at(1, 1)[0], 0);
  EXPECT_EQ(dst.at(2, 1)[2], 7);
  EXPECT_EQ(dst.at(3, 0)[1], 7);
}

TEST(ProgressTest, LineShowsCountRateAndEta) {
  ProgressReporter p("rendering", 100, "frames");
  p.set_enabled(false);
  p.Add(10);
  const std::string line = p.Line();
  EXPECT_NE(line.find("rendering: 10/100 frames"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA"), std::string::npos);
  EXPECT_EQ(FormatDuration(3723), "1:02:03");
  EXPECT_EQ(FormatDuration(83), "1:23");
}

}  // namespace
}  // namespace headwarp
