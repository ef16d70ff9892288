#include "core/parallel.h"

#include <gtest/gtest.h>

#include <new>
#include <stdexcept>
#include <string>
#include <vector>

namespace headwarp {
namespace {

TEST(ParallelForTest, EveryIndexOnceWhateverTheThreadCount) {
  for (int threads : {1, 2, 7}) {
    std::vector<int> hits(1000, 0);
    ASSERT_TRUE(ParallelFor(1000, threads, "test", [&](int64_t i) {
                  ++hits[i];
                  return Status::Ok();
                }).ok());
    for (int h : hits) EXPECT_EQ(h, 1) << threads << " threads";
  }
  EXPECT_TRUE(ParallelFor(0, 4, "test", [](int64_t) { return Internal("never run"); }).ok());
}

TEST(ParallelForTest, ReturnsTheLowestFailingIndex) {
  for (int threads : {1, 3}) {
    const Status s = ParallelFor(50, threads, "test", [](int64_t i) {
      return i == 17 || i == 40 ? InvalidInput("", "item " + std::to_string(i)) : Status::Ok();
    });
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("item 17"), std::string::npos) << s.ToString();
  }
}

TEST(ParallelForTest, ExceptionsFromWorkersBecomeStatuses) {
  for (int threads : {1, 2}) {
    const Status alloc = ParallelFor(8, threads, "huge.json", [](int64_t i) -> Status {
      if (i == 3) throw std::bad_alloc();
      return Status::Ok();
    });
    EXPECT_EQ(alloc.code(), StatusCode::kInvalidInput) << alloc.ToString();
    EXPECT_NE(alloc.message().find("huge.json"), std::string::npos) << alloc.ToString();
    const Status length = ParallelFor(8, threads, "huge.json", [](int64_t i) -> Status {
      if (i == 5) throw std::length_error("vector::reserve");
      return Status::Ok();
    });
    EXPECT_EQ(length.code(), StatusCode::kInvalidInput) << length.ToString();
    const Status other =
        ParallelFor(8, threads, "x", [](int64_t) -> Status { throw std::runtime_error("boom"); });
    EXPECT_EQ(other.code(), StatusCode::kInternal) << other.ToString();
  }
}

}  // namespace
}  // namespace headwarp
