#include "synth/model/corpus.h"

#include <gtest/gtest.h>

#include "tests/common/test_support.h"

namespace headwarp::model {
namespace {

using headwarp::testing::TempDir;
using headwarp::testing::WriteText;

TEST(CorpusTest, ParsesAndResolvesRelativePaths) {
  TempDir dir;
  WriteText(dir / "data/a.wav", "x");
  WriteText(dir / "data/a.csv", "x");
  WriteText(dir / "corpora/c.json", R"({"format": "headwarp-corpus", "version": 1,
    "name": "t", "items": [{"id": "a", "audio": "../data/a.wav", "motion": "../data/a.csv",
    "speaker": "s1", "motion_options": {"euler_order": "ZYX", "lowpass": true}}]})");
  auto c = LoadCorpus(dir / "corpora/c.json");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ(c->items.size(), 1u);
  EXPECT_EQ(c->items[0].audio, (dir.path() / "data/a.wav").lexically_normal());
  EXPECT_EQ(c->items[0].audio_as_written, "../data/a.wav");
  EXPECT_EQ(c->items[0].motion_options.euler_order, "ZYX");
  EXPECT_TRUE(c->items[0].motion_options.lowpass);
  EXPECT_EQ(c->items[0].speaker, "s1");
  EXPECT_EQ(c->items[0].split, "train");
}

TEST(CorpusTest, RejectsBadCorpora) {
  TempDir dir;
  WriteText(dir / "a.wav", "x");
  WriteText(dir / "a.csv", "x");
  const std::string head = R"({"format": "headwarp-corpus", "version": 1, "items": )";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {head + R"([{"id": "a", "audio": "a.wav", "motion": "missing.csv"}]})", "missing.csv"},
      {head + R"([{"id": "a", "audio": "a.wav", "motion": "a.csv", "colour": "red"}]})",
       "unknown key 'colour'"},
      {head + R"([{"id": "a", "audio": "a.wav", "motion": "a.csv"},
                  {"id": "a", "audio": "a.wav", "motion": "a.csv"}]})",
       "used twice"},
      {head + R"([{"id": "a", "audio": "a.wav"}]})", "needs"},
      {head + R"([{"id": "a", "audio": "a.wav", "motion": "a.csv",
                   "motion_options": {"lowpas": true}}]})",
       "unknown key 'lowpas'"},
      {head + "[]}", "non-empty"},
      {R"({"format": "headwarp-corpus", "version": 7, "items": []})", "version"},
  };
  for (const auto& [text, expect] : cases) {
    auto c = ParseCorpus(text, dir / "c.json");
    ASSERT_FALSE(c.ok()) << expect;
    EXPECT_NE(c.status().ToString().find(expect), std::string::npos) << c.status().ToString();
  }
}

}  // namespace
}  // namespace headwarp::model
