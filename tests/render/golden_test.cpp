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

// The comparator's verdict on an image against its reference (same size).
struct GoldenVerdict {
  uint64_t failing_pixels = 0;  // pixels with a channel off by more than kPixelThreshold
  double failing_fraction = 0;
  double max_error = 0;  // the largest channel difference, in [0, 1]
  bool pass = false;     // failing_fraction <= kFailFraction and max_error <= kHardBound
};

GoldenVerdict CompareToGolden(const ImageU8& actual, const ImageU8& ref) {
  const OIIO::ImageBufAlgo::CompareResults cmp =
      OIIO::ImageBufAlgo::compare(ToBuf(actual), ToBuf(ref), kPixelThreshold, kHardBound);
  GoldenVerdict v;
  v.failing_pixels = cmp.nfail;
  v.failing_fraction = static_cast<double>(cmp.nfail) / (double(actual.width) * actual.height);
  v.max_error = cmp.maxerror;
  v.pass = v.failing_fraction <= kFailFraction && v.max_error <= kHardBound;
  return v;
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
  const GoldenVerdict v = CompareToGolden(actual, *ref);
  if (!v.pass) {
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
    ADD_FAILURE() << gp.name << ": " << v.failing_pixels << " pixels (" << 100 * v.failing_fraction
                  << " %, allowed " << 100 * kFailFraction << " %) differ by more than "
                  << kPixelThreshold * 255 << "/255; max difference " << v.max_error * 255
                  << "/255 (hard bound " << kHardBound * 255 << "/255).\n  actual: " << actual_path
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

// The comparator itself, its pass rule at its edges on a 40 x 40 image (1600 pixels, so
// kFailFraction allows 8 failing pixels): 1-LSB noise on every pixel passes; 8 pixels off
// by 20 levels (above the per-pixel threshold, under the hard bound) pass, 9 fail; one
// pixel off by 150 levels (above the hard bound) fails alone.
TEST(GoldenComparator, PassRuleAtItsEdges) {
  const ImageU8 ref(40, 40, 100);
  ImageU8 noise = ref;
  for (auto& v : noise.data) v = 101;
  const GoldenVerdict lsb = CompareToGolden(noise, ref);
  EXPECT_EQ(lsb.failing_pixels, 0u);
  EXPECT_TRUE(lsb.pass);

  auto with_changed = [&](int pixels, int levels) {
    ImageU8 img = ref;
    for (int i = 0; i < pixels; ++i) img.at(i % 40, i / 40)[1] = uint8_t(100 + levels);
    return img;
  };
  const GoldenVerdict eight = CompareToGolden(with_changed(8, 20), ref);
  EXPECT_EQ(eight.failing_pixels, 8u);
  EXPECT_TRUE(eight.pass) << eight.failing_fraction;
  const GoldenVerdict nine = CompareToGolden(with_changed(9, 20), ref);
  EXPECT_EQ(nine.failing_pixels, 9u);
  EXPECT_FALSE(nine.pass) << nine.failing_fraction;

  const GoldenVerdict spike = CompareToGolden(with_changed(1, 150), ref);
  EXPECT_EQ(spike.failing_pixels, 1u);
  EXPECT_GT(spike.max_error, kHardBound);
  EXPECT_FALSE(spike.pass);
}

}  // namespace
}  // namespace headwarp::render
