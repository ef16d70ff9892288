// The golden-image comparison of the render tests, through OpenImageIO with explicit
// tolerances:
//   - a pixel fails when some channel differs by more than kPixelThreshold (8.5/255: the
//     half-LSB offset avoids the k/255 ambiguity of 1-LSB differences, docs/references.md §4.6);
//   - the image fails when more than kFailFraction of its pixels fail, or when ANY pixel
//     differs by more than kHardBound (a real change, not rounding across CPUs).
// On failure the actual image and an amplified difference image are written next to the
// build and their paths printed. HEADWARP_UPDATE_GOLDEN=1 rewrites the reference instead.
#pragma once

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/image.h"
#include "render/image_io.h"
#include "tests/common/test_support.h"

namespace headwarp::render::testing {

constexpr float kPixelThreshold = 8.5f / 255.0f;
constexpr double kFailFraction = 0.005;
constexpr float kHardBound = 96.5f / 255.0f;

inline OIIO::ImageBuf ToBuf(const ImageU8& img) {
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, img.data.data());
  return buf;
}

// The comparator's verdict on an image against its reference (same size).
struct GoldenVerdict {
  uint64_t failing_pixels = 0;  // pixels with a channel off by more than kPixelThreshold
  double failing_fraction = 0;
  double max_error = 0;  // the largest channel difference, in [0, 1]
  bool pass = false;     // failing_fraction <= kFailFraction and max_error <= kHardBound
};

inline GoldenVerdict CompareToGolden(const ImageU8& actual, const ImageU8& ref) {
  const OIIO::ImageBufAlgo::CompareResults cmp =
      OIIO::ImageBufAlgo::compare(ToBuf(actual), ToBuf(ref), kPixelThreshold, kHardBound);
  GoldenVerdict v;
  v.failing_pixels = cmp.nfail;
  v.failing_fraction = static_cast<double>(cmp.nfail) / (double(actual.width) * actual.height);
  v.max_error = cmp.maxerror;
  v.pass = v.failing_fraction <= kFailFraction && v.max_error <= kHardBound;
  return v;
}

// Compares `actual` with the reference PNG `ref_path` (named `name` in messages), or
// rewrites the reference when HEADWARP_UPDATE_GOLDEN is set (and skips).
inline void ExpectMatchesGolden(const std::string& name, const ImageU8& actual,
                                const std::filesystem::path& ref_path) {
  if (std::getenv("HEADWARP_UPDATE_GOLDEN") != nullptr) {
    ASSERT_TRUE(WriteImage(ref_path, actual).ok());
    GTEST_SKIP() << "HEADWARP_UPDATE_GOLDEN is set: rewrote " << ref_path;
  }
  auto ref = ReadImage(ref_path);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString() << " (regenerate with HEADWARP_UPDATE_GOLDEN=1)";
  ASSERT_EQ(ref->width, actual.width);
  ASSERT_EQ(ref->height, actual.height);
  const GoldenVerdict v = CompareToGolden(actual, *ref);
  if (v.pass) return;
  const auto out_dir = headwarp::testing::BinDir() / "golden_failures";
  std::filesystem::create_directories(out_dir);
  const auto actual_path = out_dir / (name + ".actual.png");
  const auto diff_path = out_dir / (name + ".diff.png");
  EXPECT_TRUE(WriteImage(actual_path, actual).ok());
  ImageU8 diff(actual.width, actual.height);
  for (size_t i = 0; i < diff.data.size(); ++i) {
    diff.data[i] =
        static_cast<uint8_t>(std::min(255, 8 * std::abs(int(actual.data[i]) - int(ref->data[i]))));
  }
  EXPECT_TRUE(WriteImage(diff_path, diff).ok());
  ADD_FAILURE() << name << ": " << v.failing_pixels << " pixels (" << 100 * v.failing_fraction
                << " %, allowed " << 100 * kFailFraction << " %) differ by more than "
                << kPixelThreshold * 255 << "/255; max difference " << v.max_error * 255
                << "/255 (hard bound " << kHardBound * 255 << "/255).\n  actual: " << actual_path
                << "\n  diff (x8): " << diff_path << "\n  reference: " << ref_path
                << "\n  If the change is intended: HEADWARP_UPDATE_GOLDEN=1";
}

}  // namespace headwarp::render::testing
