#include "core/status.h"

#include <gtest/gtest.h>

#include "core/log.h"

namespace headwarp {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return InvalidInput("numbers.txt", std::to_string(x) + " is odd", "use even");
  return x / 2;
}

Result<int> Quarter(int x) {
  HW_ASSIGN_OR_RETURN(int h, Half(x));
  HW_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

TEST(StatusTest, MessagesNameFileProblemAndFix) {
  const Status s = InvalidInput("story.wav", "header is truncated", "re-export it");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_EQ(s.message(), "story.wav: header is truncated; re-export it");
  EXPECT_EQ(s.ToString(), "invalid input: story.wav: header is truncated; re-export it");
  EXPECT_EQ(s.WithContext("corpus item 2").message(),
            "corpus item 2: story.wav: header is truncated; re-export it");
  EXPECT_TRUE(Status::Ok().ok());
  EXPECT_EQ(NotFound("a", "b").code(), StatusCode::kNotFound);
  EXPECT_EQ(Unsupported("a", "b").code(), StatusCode::kUnsupported);
  EXPECT_EQ(IoError("a", "b").code(), StatusCode::kIo);
  EXPECT_EQ(Internal("b").code(), StatusCode::kInternal);
}

TEST(StatusTest, ResultPropagatesThroughMacros) {
  EXPECT_EQ(*Quarter(8), 2);
  const auto bad = Quarter(6);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("3 is odd"), std::string::npos);
}

TEST(StatusDeathTest, ValueOfAnErrorIsACheckFailure) {
  const auto bad = Half(3);
  EXPECT_DEATH((void)bad.value(), "3 is odd");
}

TEST(StatusDeathTest, CheckOpPrintsBothSides) {
  const int a = 3, b = 4;
  EXPECT_DEATH(HW_CHECK_EQ(a, b) << "context", "a == b \\(3 vs 4\\) context");
}

TEST(LogTest, CaptureRecordsWarnings) {
  ScopedLogCapture capture;
  LogWarning("no voiced frames in story.wav");
  EXPECT_TRUE(capture.Contains(LogLevel::kWarning, "no voiced frames"));
  EXPECT_FALSE(capture.Contains(LogLevel::kError, "no voiced frames"));
}

}  // namespace
}  // namespace headwarp
