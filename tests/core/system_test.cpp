#include "core/system.h"

#include <gtest/gtest.h>

#include "core/resources.h"

namespace headwarp {
namespace {

TEST(SystemTest, SourceNamesRoundTripAndMocapMeansNatural) {
  for (SystemSource s : {SystemSource::kTemplate, SystemSource::kFramewise, SystemSource::kNatural,
                         SystemSource::kFiles}) {
    auto parsed = ParseSource(SourceName(s));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, s);
  }
  EXPECT_EQ(SourceName(SystemSource::kNatural), kNaturalSystem);
  auto mocap = ParseSource("mocap");
  ASSERT_TRUE(mocap.ok());
  EXPECT_EQ(*mocap, SystemSource::kNatural);
  EXPECT_FALSE(ParseSource("Template").ok());
  EXPECT_FALSE(ParseSource("").ok());
  EXPECT_TRUE(SynthesisesFromModel(SystemSource::kTemplate));
  EXPECT_TRUE(SynthesisesFromModel(SystemSource::kFramewise));
  EXPECT_FALSE(SynthesisesFromModel(SystemSource::kNatural));
  EXPECT_FALSE(SynthesisesFromModel(SystemSource::kFiles));
  EXPECT_EQ(BuiltinSystem(SystemSource::kFramewise).name, "framewise");
}

TEST(SystemTest, FilesSystemNamesAreIdsThatNameNoSource) {
  EXPECT_TRUE(CheckFilesSystemName("mysys").ok());
  EXPECT_TRUE(CheckFilesSystemName("genea_SA-3").ok());
  EXPECT_FALSE(CheckFilesSystemName("natural").ok());
  EXPECT_FALSE(CheckFilesSystemName("mocap").ok());
  EXPECT_FALSE(CheckFilesSystemName("files").ok());
  EXPECT_FALSE(CheckFilesSystemName("my sys").ok());
  EXPECT_FALSE(CheckFilesSystemName("").ok());
  EXPECT_FALSE(CheckFilesSystemName(std::string(65, 'a')).ok());
}

TEST(ResourcesTest, HeadwarpHomeWinsAndDefaultsLiveUnderTheRoot) {
  const char* old = std::getenv("HEADWARP_HOME");
  const std::string saved = old ? old : "";
  ::setenv("HEADWARP_HOME", "/opt/hw", 1);
  EXPECT_EQ(ResourceRoot(), "/opt/hw");
  EXPECT_EQ(DefaultModelPath(SystemSource::kTemplate), "/opt/hw/models/default.json");
  EXPECT_EQ(DefaultModelPath(SystemSource::kFramewise), "/opt/hw/models/framewise.json");
  EXPECT_TRUE(DefaultModelPath(SystemSource::kFiles).empty());
  EXPECT_EQ(DefaultScenePath(), "/opt/hw/scenes/default.json");
  ::unsetenv("HEADWARP_HOME");
  // A test binary in a build tree: the source tree, which holds the shipped files.
  EXPECT_TRUE(std::filesystem::exists(DefaultModelPath(SystemSource::kTemplate)))
      << DefaultModelPath(SystemSource::kTemplate);
  EXPECT_TRUE(std::filesystem::exists(DefaultScenePath()));
  EXPECT_FALSE(CurrentExecutable().empty());
  if (!saved.empty()) ::setenv("HEADWARP_HOME", saved.c_str(), 1);
}

}  // namespace
}  // namespace headwarp
