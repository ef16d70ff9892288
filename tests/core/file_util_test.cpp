#include "core/file_util.h"

#include <gtest/gtest.h>

#include "tests/common/test_support.h"

namespace headwarp {
namespace {

namespace fs = std::filesystem;

TEST(FileUtilTest, AtomicFileAppearsOnlyOnCommit) {
  testing::TempDir dir;
  const fs::path out = dir / "sub/result.csv";
  {
    AtomicFile f(out);
    ASSERT_TRUE(f.Open().ok());
    ASSERT_TRUE(f.Write("partial").ok());
    EXPECT_TRUE(fs::exists(PartPath(out)));
    EXPECT_FALSE(fs::exists(out));
  }  // destroyed without Commit
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(PartPath(out)));

  ASSERT_TRUE(WriteFileAtomic(out, "complete").ok());
  EXPECT_EQ(*ReadFile(out), "complete");
  EXPECT_FALSE(fs::exists(PartPath(out)));
}

TEST(FileUtilTest, AnAbandonedRewriteKeepsTheOldFile) {
  testing::TempDir dir;
  const fs::path out = dir / "keep.txt";
  ASSERT_TRUE(WriteFileAtomic(out, "old").ok());
  {
    AtomicFile f(out);
    ASSERT_TRUE(f.Open().ok());
    ASSERT_TRUE(f.Write("new but unfinished").ok());
  }
  EXPECT_EQ(*ReadFile(out), "old");
}

TEST(FileUtilTest, ReadErrorsSayWhatIsWrong) {
  testing::TempDir dir;
  const auto missing = ReadFile(dir / "nope.wav");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("nope.wav"), std::string::npos);
  const auto directory = ReadFile(dir.path());
  ASSERT_FALSE(directory.ok());
  EXPECT_NE(directory.status().message().find("is a directory"), std::string::npos);
  const Status unwritable = WriteFileAtomic("/proc/headwarp-cannot-write/x", "x");
  EXPECT_EQ(unwritable.code(), StatusCode::kIo);
}

TEST(FileUtilTest, Sha256MatchesKnownDigests) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  testing::TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "abc", "abc").ok());
  EXPECT_EQ(*Sha256File(dir / "abc"), Sha256Hex("abc"));
}

}  // namespace
}  // namespace headwarp
