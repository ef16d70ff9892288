#include "study/study_spec.h"

#include <gtest/gtest.h>

#include "tests/common/test_support.h"
#include "tests/study/study_test_util.h"

namespace headwarp::study {
namespace {

using headwarp::testing::TempDir;
using testing::kThreeSystems;
using testing::WriteStories;

std::string PaperStudy(const std::string& stories, const std::string& extra = "",
                       int comparisons = 10) {
  return std::string("{\"name\":\"t\",\"seed\":3,\"design\":\"paper\",\"participants\":4,") +
         "\"comparisons_per_participant\":" + std::to_string(comparisons) +
         ",\"systems\":" + kThreeSystems + ",\"stories\":" + stories + extra + "}";
}

TEST(StudySpecTest, ParsesPaperStudyAndResolvesPaths) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  auto spec = ParseStudySpec(PaperStudy(stories), "study.json", dir.path());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->design, Design::kPaper);
  EXPECT_EQ(spec->participants, 4);
  ASSERT_EQ(spec->systems.size(), 3u);
  EXPECT_EQ(spec->systems[0].source, "mocap");
  EXPECT_EQ(spec->systems[1].source, "template");
  EXPECT_EQ(spec->systems[2].label, "Frame-wise");
  ASSERT_EQ(spec->stories.size(), 4u);
  EXPECT_EQ(spec->stories[1].audio, dir.path() / "s1.wav");
  EXPECT_EQ(spec->stories[1].segment_starts_s, (std::vector<double>{0, 60, 120}));
  EXPECT_EQ(spec->paper_extra_pair, (std::vector<std::string>{"natural", "template"}));
}

TEST(StudySpecTest, UnknownKeyIsNamedWithTheKnownOnes) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  auto spec = ParseStudySpec(PaperStudy(stories, ",\"participant\":3"), "study.json", dir.path());
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("unknown key 'participant'"), std::string::npos)
      << spec.status().message();
  EXPECT_NE(spec.status().message().find("participants"), std::string::npos);
  // Inside a story too.
  auto bad_story = ParseStudySpec(
      PaperStudy("[{\"id\":\"a\",\"audio\":\"s0.wav\",\"mocap\":\"s0.bvh\",\"start\":3}]"),
      "study.json", dir.path());
  ASSERT_FALSE(bad_story.ok());
  EXPECT_NE(bad_story.status().message().find("unknown key 'start' in stories[0]"),
            std::string::npos)
      << bad_story.status().message();
}

TEST(StudySpecTest, MissingStoryFileIsNotFound) {
  TempDir dir;
  std::string stories = WriteStories(dir.path(), 4, 3);
  std::filesystem::remove(dir / "s2.wav");
  auto spec = ParseStudySpec(PaperStudy(stories), "study.json", dir.path());
  ASSERT_FALSE(spec.ok());
  EXPECT_EQ(spec.status().code(), StatusCode::kNotFound);
  EXPECT_NE(spec.status().message().find("story 's2'"), std::string::npos)
      << spec.status().message();
}

TEST(StudySpecTest, NaturalSystemNeedsMocapForEveryStory) {
  TempDir dir;
  headwarp::testing::WriteText(dir / "a.wav", "x");
  auto spec = ParseStudySpec(PaperStudy("[{\"id\":\"a\",\"audio\":\"a.wav\",\"duration_s\":900}]"),
                             "study.json", dir.path());
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("no \"mocap\""), std::string::npos)
      << spec.status().message();
}

TEST(StudySpecTest, ImpossibleBalanceIsRejectedBeforePlanning) {
  TempDir dir;
  // 10 comparisons but only 2 stories x 3 segments = 6 segments.
  auto few = ParseStudySpec(PaperStudy(WriteStories(dir.path(), 2, 3)), "study.json", dir.path());
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("impossible balance"), std::string::npos);
  EXPECT_NE(few.status().message().find("6 distinct segments"), std::string::npos)
      << few.status().message();
  // Even with repeats allowed, more comparisons than distinct (segment, ordered pair) stimuli.
  const std::string one = WriteStories(dir.path(), 1, 1);
  auto too_many = ParseStudySpec(
      std::string("{\"design\":\"all_pairs\",\"participants\":6,\"allow_repeat_segments\":true,"
                  "\"comparisons_per_participant\":7,\"systems\":") +
          kThreeSystems + ",\"stories\":" + one + "}",
      "study.json", dir.path());
  ASSERT_FALSE(too_many.ok());
  EXPECT_NE(too_many.status().message().find("6 distinct (segment, ordered pairing)"),
            std::string::npos)
      << too_many.status().message();
  // Paper design: 3k+1 comparisons, even number of participants.
  const std::string many = WriteStories(dir.path(), 5, 4);
  auto nine = ParseStudySpec(PaperStudy(many, "", 9), "study.json", dir.path());
  ASSERT_FALSE(nine.ok());
  EXPECT_NE(nine.status().message().find("3k+1"), std::string::npos) << nine.status().message();
  auto odd = ParseStudySpec(std::string("{\"design\":\"paper\",\"participants\":5,\"systems\":") +
                                kThreeSystems + ",\"stories\":" + many + "}",
                            "study.json", dir.path());
  ASSERT_FALSE(odd.ok());
  EXPECT_NE(odd.status().message().find("odd"), std::string::npos) << odd.status().message();
  auto odd_relaxed = ParseStudySpec(
      std::string("{\"design\":\"paper\",\"participants\":5,\"strict_balance\":false,"
                  "\"systems\":") +
          kThreeSystems + ",\"stories\":" + many + "}",
      "study.json", dir.path());
  EXPECT_TRUE(odd_relaxed.ok()) << odd_relaxed.status().ToString();
  // all_pairs: 5 participants x 4 comparisons = 20 trials, not a multiple of 6 orders.
  auto ap = ParseStudySpec(std::string("{\"design\":\"all_pairs\",\"participants\":5,"
                                       "\"comparisons_per_participant\":4,\"systems\":") +
                               kThreeSystems + ",\"stories\":" + many + "}",
                           "study.json", dir.path());
  ASSERT_FALSE(ap.ok());
  EXPECT_NE(ap.status().message().find("multiple of 3 participants"), std::string::npos)
      << ap.status().message();
}

TEST(StudySpecTest, TypeErrorsNameTheKey) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  auto spec = ParseStudySpec(std::string("{\"participants\":\"ten\",\"systems\":") + kThreeSystems +
                                 ",\"stories\":" + stories + "}",
                             "study.json", dir.path());
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("study.participants must be a non-negative integer"),
            std::string::npos)
      << spec.status().message();
  auto not_json = ParseStudySpec("{", "study.json", dir.path());
  ASSERT_FALSE(not_json.ok());
  EXPECT_NE(not_json.status().message().find("not valid JSON"), std::string::npos);
}

}  // namespace
}  // namespace headwarp::study
