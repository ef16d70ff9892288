#include "study/study_spec.h"

#include <gtest/gtest.h>

#include <map>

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
  EXPECT_EQ(spec->systems[0].source, SystemSource::kNatural);  // "mocap" in the file
  EXPECT_EQ(spec->systems[1].source, SystemSource::kTemplate);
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

// A study whose template system names a model file: checked when the study is read.
std::string ModelStudy(const std::string& stories, const std::string& template_system,
                       const std::string& extra = "") {
  return "{\"name\":\"t\",\"design\":\"paper\",\"participants\":4" + extra +
         ",\"systems\":[{\"id\":\"natural\",\"source\":\"mocap\"}," + template_system +
         ",{\"id\":\"framewise\"}],\"stories\":" + stories + "}";
}

TEST(StudySpecTest, SystemModelIsResolvedAndChecked) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  headwarp::testing::WriteText(dir / "models" / "mine.json",
                               "{\"format\":\"headwarp-template-model\",\"version\":1}");
  headwarp::testing::WriteText(dir / "models" / "fw.json",
                               "{\"format\":\"headwarp-framewise-model\",\"version\":1}");
  headwarp::testing::WriteText(dir / "models" / "broken.json", "{\"format\":");
  auto ok =
      ParseStudySpec(ModelStudy(stories, "{\"id\":\"template\",\"model\":\"models/mine.json\"}"),
                     "study.json", dir.path());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->systems[1].model, dir.path() / "models" / "mine.json");
  EXPECT_TRUE(ok->systems[0].model.empty());

  const auto error = [&](const std::string& system, const std::string& extra = "") {
    auto spec = ParseStudySpec(ModelStudy(stories, system, extra), "study.json", dir.path());
    EXPECT_FALSE(spec.ok()) << system;
    return spec.ok() ? std::string() : spec.status().ToString();
  };
  const std::string missing = error("{\"id\":\"template\",\"model\":\"models/nope.json\"}");
  EXPECT_NE(
      missing.find("study.json: system 'template': model file " +
                   (dir.path() / "models" / "nope.json").string() + " is missing or unreadable"),
      std::string::npos)
      << missing;
  EXPECT_NE(missing.find("\"model\" path"), std::string::npos) << missing;
  const std::string wrong_kind = error("{\"id\":\"template\",\"model\":\"models/fw.json\"}");
  EXPECT_NE(wrong_kind.find("is not a template model (format 'headwarp-framewise-model', "
                            "expected 'headwarp-template-model')"),
            std::string::npos)
      << wrong_kind;
  EXPECT_NE(error("{\"id\":\"template\",\"model\":\"models/broken.json\"}").find("is not JSON"),
            std::string::npos);
  // Natural motion has no model.
  auto natural = ParseStudySpec(
      "{\"name\":\"t\",\"design\":\"paper\",\"participants\":4,\"systems\":[{\"id\":"
      "\"natural\",\"source\":\"mocap\",\"model\":\"models/mine.json\"},{\"id\":\"template\"},"
      "{\"id\":\"framewise\"}],\"stories\":" +
          stories + "}",
      "study.json", dir.path());
  ASSERT_FALSE(natural.ok());
  EXPECT_NE(natural.status().message().find("source \"natural\" and a \"model\""),
            std::string::npos)
      << natural.status().message();
}

// The renderer keeps one model per system (not per source), so a composite may show two
// template systems with different models.
TEST(StudySpecTest, SideBySideMayPairTwoSystemsOfOneSource) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  headwarp::testing::WriteText(dir / "b.json", "{\"format\":\"headwarp-template-model\"}");
  const std::string body =
      "{\"name\":\"t\",\"design\":\"all_pairs\",\"participants\":3,"
      "\"comparisons_per_participant\":2,\"systems\":[{\"id\":\"a\",\"source\":\"template\"},"
      "{\"id\":\"b\",\"source\":\"template\",\"model\":\"b.json\"},{\"id\":\"framewise\"}],"
      "\"stories\":" +
      stories;
  EXPECT_TRUE(ParseStudySpec(body + "}", "study.json", dir.path()).ok());
  auto spec = ParseStudySpec(body + ",\"layout\":\"side_by_side\"}", "study.json", dir.path());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->layout, Layout::kSideBySide);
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

TEST(StudySpecTest, StoryDurationIsCheckedBeforeItsSegmentsAreMade) {
  // A story's duration_s makes duration_s / segment_duration_s segments: huge or negative
  // values were cast to int (undefined behaviour) or made a segment list without bound.
  TempDir dir;
  WriteStories(dir.path(), 1, 1);
  auto parse = [&](const std::string& duration, const std::string& segment_s) {
    return ParseStudySpec(
        R"({"design":"all_pairs","participants":6,"comparisons_per_participant":1,)"
        R"("segment_duration_s":)" +
            segment_s + R"(,"systems":)" + kThreeSystems +
            R"(,"stories":[{"id":"s0","audio":"s0.wav","mocap":"s0.bvh","duration_s":)" + duration +
            "}]}",
        "study.json", dir.path());
  };
  struct Case {
    std::string duration, segment_s, needle;
  };
  for (const Case& c : std::vector<Case>{
           {"4.6e22", "60", "stories[0].duration_s (s) is 4.6e+22; the limit is 86400"},
           {"-1e30", "60", "stories[0].duration_s is -1e+30"},
           {"86400", "0.0001",
            "stories[0]'s segments (duration_s / segment_duration_s) is "
            "864000000; the limit is 200000"}}) {
    auto spec = parse(c.duration, c.segment_s);
    ASSERT_FALSE(spec.ok()) << c.duration;
    EXPECT_EQ(spec.status().code(), StatusCode::kInvalidInput) << spec.status().ToString();
    EXPECT_NE(spec.status().message().find(c.needle), std::string::npos)
        << spec.status().ToString();
  }
  auto day = parse("86400", "60");
  ASSERT_TRUE(day.ok()) << day.status().ToString();
  EXPECT_EQ(day->stories[0].segment_starts_s.size(), 1440u);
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

// "motion_read" reaches the spec as name -> text: strings as they are, numbers as their
// shortest text, booleans, name lists comma-joined; other shapes are refused.
TEST(StudySpecTest, MotionReadOptionsAreKeptAsText) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 4, 3);
  auto spec =
      ParseStudySpec(PaperStudy(stories,
                                ",\"motion_read\":{\"head_joint\":\"Kopf\",\"lowpass\":true,"
                                "\"lowpass_hz\":6.5,\"head_markers\":[\"a\",\"b\",\"c\"]}"),
                     "study.json", dir.path());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  EXPECT_EQ(spec->motion_read, (std::map<std::string, std::string>{{"head_joint", "Kopf"},
                                                                   {"lowpass", "true"},
                                                                   {"lowpass_hz", "6.5"},
                                                                   {"head_markers", "a,b,c"}}));
  for (const std::string bad : {"[1]", "{\"head_joint\":{}}", "{\"head_markers\":[1,2,3]}",
                                "{\"head_markers\":[\"a,b\"]}"}) {
    auto refused =
        ParseStudySpec(PaperStudy(stories, ",\"motion_read\":" + bad), "study.json", dir.path());
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_NE(refused.status().message().find("motion_read"), std::string::npos)
        << refused.status().message();
  }
}

// Systems with source "files": one motion file per story, named in the story's "motion".
std::string FilesStudy(const std::string& motion_of_s0, const std::string& system = "mysys") {
  return std::string("{\"name\":\"f\",\"design\":\"all_pairs\",\"participants\":1,") +
         "\"comparisons_per_participant\":2,\"systems\":[{\"id\":\"natural\"},{\"id\":\"" + system +
         "\",\"source\":\"files\"}],\"stories\":[{\"id\":\"s0\",\"audio\":\"s0.wav\"," +
         "\"mocap\":\"s0.bvh\",\"duration_s\":120" + motion_of_s0 + "}]}";
}

TEST(StudySpecTest, FilesSystemsNeedOneMotionFilePerStory) {
  TempDir dir;
  WriteStories(dir.path(), 1, 2);
  headwarp::testing::WriteText(dir / "s0_mysys.bvh", "HIERARCHY");
  auto ok = ParseStudySpec(FilesStudy(",\"motion\":{\"mysys\":\"s0_mysys.bvh\"}"), "study.json",
                           dir.path());
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(ok->systems[1].source, SystemSource::kFiles);
  EXPECT_EQ(ok->stories[0].motion.at("mysys"), dir / "s0_mysys.bvh");

  auto none = ParseStudySpec(FilesStudy(""), "study.json", dir.path());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("story 's0' has no motion file for system 'mysys'"),
            std::string::npos)
      << none.status().message();
  auto missing =
      ParseStudySpec(FilesStudy(",\"motion\":{\"mysys\":\"gone.bvh\"}"), "study.json", dir.path());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("gone.bvh"), std::string::npos);
  auto stray = ParseStudySpec(
      FilesStudy(",\"motion\":{\"mysys\":\"s0_mysys.bvh\",\"other\":\"s0_mysys.bvh\"}"),
      "study.json", dir.path());
  ASSERT_FALSE(stray.ok());
  EXPECT_NE(stray.status().message().find("'other', which is no system with source \"files\""),
            std::string::npos)
      << stray.status().message();
  auto builtin_name =
      ParseStudySpec(FilesStudy(",\"motion\":{\"template\":\"s0_mysys.bvh\"}", "template"),
                     "study.json", dir.path());
  ASSERT_FALSE(builtin_name.ok());
  EXPECT_NE(builtin_name.status().message().find("built-in"), std::string::npos)
      << builtin_name.status().message();
}

}  // namespace
}  // namespace headwarp::study
