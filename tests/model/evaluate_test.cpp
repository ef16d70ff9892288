#include "synth/model/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/model/model_test_util.h"

namespace headwarp::model {
namespace {

TEST(ConfusionMatrixTest, RecallAndBalancedAccuracy) {
  ConfusionMatrix m;
  // true slow: 8 right, 2 medium; true medium: 1 slow, 3 right; true fast: 1 of 4 right.
  for (int i = 0; i < 8; ++i) m.Add(0, 0);
  for (int i = 0; i < 2; ++i) m.Add(0, 1);
  m.Add(1, 0);
  for (int i = 0; i < 3; ++i) m.Add(1, 1);
  m.Add(2, 2);
  for (int i = 0; i < 3; ++i) m.Add(2, 0);
  EXPECT_DOUBLE_EQ(m.Recall(0), 0.8);
  EXPECT_DOUBLE_EQ(m.Recall(1), 0.75);
  EXPECT_DOUBLE_EQ(m.Recall(2), 0.25);
  EXPECT_DOUBLE_EQ(m.BalancedAccuracy(), (0.8 + 0.75 + 0.25) / 3);
  EXPECT_DOUBLE_EQ(m.Accuracy(), 12.0 / 18.0);
  ConfusionMatrix only_slow;
  only_slow.Add(0, 0);
  EXPECT_TRUE(std::isnan(only_slow.Recall(2)));
  EXPECT_DOUBLE_EQ(only_slow.BalancedAccuracy(), 1.0);
}

TEST(EvaluateTest, LeaveOneClipOutOnKnownProcess) {
  const auto clips = testing::KnownClips(testing::KnownProcess(), 3, 60.0, 31);
  EvaluationOptions o;
  o.training = testing::TestOptions();
  o.threads = 2;
  auto r = EvaluateLeaveOneClipOut(clips, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->clips.size(), 3u);
  int64_t total = 0;
  for (int t = 0; t < 3; ++t) total += r->most_likely.RowTotal(t);
  EXPECT_GT(total, 300);
  // Synthetic motion from a model of this process has the process's frequency distribution:
  // the distance is small against the spread of natural frequencies (Hz).
  bool found = false;
  for (const auto& d : r->distances) {
    if (d.system == "template" && d.angle == 3 && d.measure == "frequency_hz") {
      found = true;
      EXPECT_GT(d.system_count, 100);
      EXPECT_LT(d.wasserstein, 0.5);
      EXPECT_LT(d.jensen_shannon_bits, 0.2);
    }
  }
  EXPECT_TRUE(found);
  // Threads do not change the result.
  o.threads = 1;
  auto r1 = EvaluateLeaveOneClipOut(clips, o);
  ASSERT_TRUE(r1.ok());
  EXPECT_EQ(r1->most_likely.counts, r->most_likely.counts);
  EXPECT_EQ(r1->sampled.counts, r->sampled.counts);
  ASSERT_EQ(r1->distances.size(), r->distances.size());
  for (size_t i = 0; i < r->distances.size(); ++i) {
    EXPECT_EQ(r1->distances[i].wasserstein, r->distances[i].wasserstein);
  }
}

}  // namespace
}  // namespace headwarp::model
