#include <gtest/gtest.h>

#include <cmath>

#include "core/clock.h"
#include "pipeline/render_compare.h"

namespace headwarp::pipeline {
namespace {

TEST(PlanSegmentsTest, FirstSegmentAndLaterFullOnesOnSampleBoundaries) {
  // 150 s at 44.1 kHz, 60 s segments: two full segments, the last 30 s dropped.
  auto s = PlanSegments(150 * 44100, 44100, 0.0, 60.0, 25.0);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].first_sample, 0);
  EXPECT_EQ(s[0].num_samples, 60 * 44100);
  EXPECT_EQ(s[1].first_sample, 60 * 44100);
  EXPECT_EQ(s[0].num_frames, 1500);
  EXPECT_EQ(s[1].name, "segment_001");
  // Shorter than one segment: the first is shortened.
  s = PlanSegments(16000 * 5 + 7, 16000, 0.0, 60.0, 25.0);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].num_samples, 16000 * 5 + 7);
  EXPECT_EQ(s[0].num_frames, NumFrames((16000 * 5 + 7) / 16000.0, 25.0));
  // A start offset; boundaries round to samples.
  s = PlanSegments(22050 * 100, 22050, 10.00001, 30.0, 25.0);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].first_sample, std::llround(10.00001 * 22050));
  EXPECT_EQ(s[1].first_sample, std::llround(40.00001 * 22050));
  EXPECT_EQ(s[0].first_sample + s[0].num_samples, s[1].first_sample);
  EXPECT_TRUE(PlanSegments(1000, 16000, 1.0, 60.0, 25.0).empty());
  EXPECT_TRUE(PlanSegments(0, 16000, 0.0, 60.0, 25.0).empty());
}

// A segment length or start of 1e20 s overflowed the sample boundary's cast (it wrapped
// negative) and planned segments until memory ran out.
TEST(PlanSegmentsTest, LengthsAndStartsFarBeyondTheStoryAreBounded) {
  auto s = PlanSegments(16000 * 3, 16000, 0.0, 1e20, 5.0);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].first_sample, 0);
  EXPECT_EQ(s[0].num_samples, 16000 * 3);
  EXPECT_TRUE(PlanSegments(16000 * 3, 16000, 1e20, 60.0, 5.0).empty());
  EXPECT_TRUE(PlanSegments(16000 * 3, 16000, 1e308, 1e308, 5.0).empty());
}

TEST(ParseSystemListTest, AcceptsKnownSystemsOnce) {
  auto s = ParseSystemList("template,framewise,natural");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->size(), 3u);
  EXPECT_FALSE(ParseSystemList("template,template").ok());
  EXPECT_FALSE(ParseSystemList("template,magic").ok());
  EXPECT_FALSE(ParseSystemList("").ok());
  EXPECT_FALSE(ParseSystemList("files").ok()) << "files systems come from --motion";
  EXPECT_EQ((*s)[2].name, "natural");
  EXPECT_EQ((*s)[2].source, SystemSource::kNatural);
}

TEST(ParseMotionSystemTest, NamesAFilesSystem) {
  auto s = ParseMotionSystem("mysys=stories/s01_mysys.bvh");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->name, "mysys");
  EXPECT_EQ(s->source, SystemSource::kFiles);
  EXPECT_EQ(s->motion, "stories/s01_mysys.bvh");
  EXPECT_FALSE(ParseMotionSystem("mysys").ok());
  EXPECT_FALSE(ParseMotionSystem("=x.bvh").ok());
  EXPECT_FALSE(ParseMotionSystem("mysys=").ok());
  EXPECT_FALSE(ParseMotionSystem("my sys=x.bvh").ok());
  const auto builtin = ParseMotionSystem("natural=x.bvh");
  ASSERT_FALSE(builtin.ok());
  EXPECT_NE(builtin.status().message().find("built-in"), std::string::npos)
      << builtin.status().message();
}

}  // namespace
}  // namespace headwarp::pipeline
