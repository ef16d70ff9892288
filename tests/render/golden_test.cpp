// Golden images of the default head at fixed poses (neutral, yaw +-20 deg, pitch -10 deg
// (a rotation of -10 deg about +X turns the face up),
// roll +10 deg) at 160x180, default quality, compared through OpenImageIO with explicit
// tolerances:
//   - a pixel fails when some channel differs by more than kPixelThreshold (8.5/255: the
//     half-LSB offset avoids the k/255 ambiguity of 1-LSB differences, docs/references.md §4.6);
//   - the image fails when more than kFailFraction of its pixels fail, or when ANY pixel
//     differs by more than kHardBound (a real change, not rounding across CPUs).
// On failure the actual image and an amplified difference image are written next to the
// build and their paths printed. HEADWARP_UPDATE_GOLDEN=1 rewrites the references instead.
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "render/image_io.h"
#include "render/renderer.h"
#include "render/scene_config.h"
#include "tests/common/test_support.h"

namespace headwarp::render {
namespace {

using headwarp::testing::BinDir;
using headwarp::testing::SourceDir;

constexpr float kPixelThreshold = 8.5f / 255.0f;
constexpr double kFailFraction = 0.005;
constexpr float kHardBound = 96.5f / 255.0f;

struct GoldenPose {
  const char* name;
  Vec3 rotvec_deg;
};

class GoldenTest : public ::testing::TestWithParam<GoldenPose> {};

OIIO::ImageBuf ToBuf(const ImageU8& img) {
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, img.data.data());
  return buf;
}

TEST_P(GoldenTest, MatchesReference) {
  const GoldenPose& gp = GetParam();
  auto config = LoadSceneConfig(SourceDir() / "scenes" / "default.json");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  RenderOptions o;
  o.width_px = 160;
  o.height_px = 180;
  o.threads = 2;
  o.quality = Quality::kDefault;
  auto r = Renderer::Create(*config, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const Vec3 pose(DegToRad(gp.rotvec_deg.x()), DegToRad(gp.rotvec_deg.y()),
                  DegToRad(gp.rotvec_deg.z()));
  ImageU8 actual;
  ASSERT_TRUE((*r)->Render(pose, &actual).ok());
  const auto ref_path =
      SourceDir() / "tests" / "render" / "golden" / (std::string(gp.name) + ".png");
  if (std::getenv("HEADWARP_UPDATE_GOLDEN") != nullptr) {
    ASSERT_TRUE(WriteImage(ref_path, actual).ok());
    GTEST_SKIP() << "HEADWARP_UPDATE_GOLDEN is set: rewrote " << ref_path;
  }
  auto ref = ReadImage(ref_path);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString() << " (regenerate with HEADWARP_UPDATE_GOLDEN=1)";
  ASSERT_EQ(ref->width, actual.width);
  ASSERT_EQ(ref->height, actual.height);
  OIIO::ImageBuf a = ToBuf(actual), b = ToBuf(*ref);
  const OIIO::ImageBufAlgo::CompareResults cmp =
      OIIO::ImageBufAlgo::compare(a, b, kPixelThreshold, kHardBound);
  const double npx = double(actual.width) * actual.height;
  const double failing = static_cast<double>(cmp.nfail) / npx;
  const bool ok = failing <= kFailFraction && cmp.maxerror <= kHardBound;
  if (!ok) {
    const auto out_dir = BinDir() / "golden_failures";
    std::filesystem::create_directories(out_dir);
    const auto actual_path = out_dir / (std::string(gp.name) + ".actual.png");
    const auto diff_path = out_dir / (std::string(gp.name) + ".diff.png");
    EXPECT_TRUE(WriteImage(actual_path, actual).ok());
    ImageU8 diff(actual.width, actual.height);
    for (size_t i = 0; i < diff.data.size(); ++i) {
      diff.data[i] = static_cast<uint8_t>(
          std::min(255, 8 * std::abs(int(actual.data[i]) - int(ref->data[i]))));
    }
    EXPECT_TRUE(WriteImage(diff_path, diff).ok());
    ADD_FAILURE() << gp.name << ": " << cmp.nfail << " pixels (" << 100 * failing << " %, allowed "
                  << 100 * kFailFraction << " %) differ by more than " << kPixelThreshold * 255
                  << "/255; max difference " << cmp.maxerror * 255 << "/255 (hard bound "
                  << kHardBound * 255 << "/255).\n  actual: " << actual_path
                  << "\n  diff (x8): " << diff_path << "\n  reference: " << ref_path
                  << "\n  If the change is intended: HEADWARP_UPDATE_GOLDEN=1";
  }
}

INSTANTIATE_TEST_SUITE_P(DefaultHead, GoldenTest,
                         ::testing::Values(GoldenPose{"neutral", Vec3(0, 0, 0)},
                                           GoldenPose{"yaw_left_20", Vec3(0, 20, 0)},
                                           GoldenPose{"yaw_right_20", Vec3(0, -20, 0)},
                                           GoldenPose{"pitch_minus_10_chin_up", Vec3(-10, 0, 0)},
                                           GoldenPose{"roll_10", Vec3(0, 0, 10)}),
                         [](const ::testing::TestParamInfo<GoldenPose>& p) {
                           return std::string(p.param.name);
                         });

// The comparator itself: a one-pixel change above the hard bound must fail; 1-LSB noise on
// every pixel must pass the per-pixel threshold.
TEST(GoldenComparator, ToleratesRoundingAndCatchesRealChanges) {
  ImageU8 x(20, 20, 100), y = x;
  for (auto& v : y.data) v = 101;
  auto c1 = OIIO::ImageBufAlgo::compare(ToBuf(x), ToBuf(y), kPixelThreshold, kHardBound);
  EXPECT_EQ(c1.nfail, 0u);
  ImageU8 z = x;
  z.at(3, 4)[1] = 250;
  auto c2 = OIIO::ImageBufAlgo::compare(ToBuf(x), ToBuf(z), kPixelThreshold, kHardBound);
  EXPECT_EQ(c2.nfail, 1u);
  EXPECT_GT(c2.maxerror, kHardBound);
}

}  // namespace
}  // namespace headwarp::render
