#include "synth/features/framing.h"

#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "core/clock.h"

namespace headwarp::features {
namespace {

TEST(FramingTest, FrameCountsAtTheEdges) {
  const FrameGeometry g = DefaultFrameGeometry();
  EXPECT_EQ(NumFeatureFrames(0, g), 0);
  EXPECT_EQ(NumFeatureFrames(1, g), 0);
  EXPECT_EQ(NumFeatureFrames(399, g), 0);
  EXPECT_EQ(NumFeatureFrames(400, g), 3);  // frames at 0, 10, 20 ms cover 25 ms
  EXPECT_EQ(NumFeatureFrames(401, g), 3);
  EXPECT_EQ(NumFeatureFrames(480, g), 3);
  EXPECT_EQ(NumFeatureFrames(481, g), 4);
}

TEST(FramingTest, LongInputsAgreeWithTheProjectClock) {
  const FrameGeometry g = DefaultFrameGeometry();
  for (int64_t n : {16000LL, 16001LL, 160LL * 60000LL, 9600000LL + 17LL}) {
    const double duration_s = static_cast<double>(n) / g.sample_rate_hz;
    EXPECT_EQ(NumFeatureFrames(n, g), NumFrames(duration_s, 100.0)) << n;
  }
}

TEST(FramingTest, FrameIIsCentredAtITimesTenMs) {
  const FrameGeometry g = DefaultFrameGeometry();
  EXPECT_DOUBLE_EQ(g.frame_rate_hz(), 100.0);
  for (int64_t i : {0, 1, 7, 1234}) {
    EXPECT_EQ(CentreSampleOfFrame(i, g), i * 160);
    EXPECT_EQ(FirstSampleOfFrame(i, g), i * 160 - 200);
    // The centre of the window [first, first + 400) is first + 200 = i * 160.
    EXPECT_DOUBLE_EQ(static_cast<double>(CentreSampleOfFrame(i, g)) / g.sample_rate_hz,
                     FrameTime(i, 100.0));
  }
}

TEST(FramingTest, EdgesAreMirrored) {
  EXPECT_EQ(MirrorIndex(-1, 10), 0);
  EXPECT_EQ(MirrorIndex(-2, 10), 1);
  EXPECT_EQ(MirrorIndex(9, 10), 9);
  EXPECT_EQ(MirrorIndex(10, 10), 9);
  EXPECT_EQ(MirrorIndex(11, 10), 8);
  EXPECT_EQ(MirrorIndex(5, 1), 0);
  std::vector<float> x(401);
  std::iota(x.begin(), x.end(), 0.0f);
  const FrameGeometry g = DefaultFrameGeometry();
  std::vector<float> frame(400);
  CopyFrame(x, 0, g, frame);
  EXPECT_EQ(frame[0], 199.0f);  // sample -200 mirrors to 199
  EXPECT_EQ(frame[199], 0.0f);  // sample -1 mirrors to 0
  EXPECT_EQ(frame[200], 0.0f);  // the centre is sample 0
  EXPECT_EQ(frame[399], 199.0f);
  CopyFrame(x, 2, g, frame);  // samples 120 .. 519; 401.. mirror back
  EXPECT_EQ(frame[0], 120.0f);
  EXPECT_EQ(frame[280], 400.0f);
  EXPECT_EQ(frame[281], 400.0f);  // sample 401 mirrors to 400
  EXPECT_EQ(frame[399], 282.0f);  // sample 519 mirrors to 282
}

}  // namespace
}  // namespace headwarp::features
