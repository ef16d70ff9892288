#include "study/analysis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "core/random.h"
#include "tests/common/test_support.h"
#include "tests/study/study_test_util.h"

namespace headwarp::study {
namespace {

using headwarp::testing::TempDir;
using testing::kThreeSystems;
using testing::WriteStories;

StudyPlan MakeTestPlan(const TempDir& dir, int participants, int attention_checks,
                       bool allow_equal = false) {
  const std::string json =
      "{\"design\":\"paper\",\"seed\":5,\"participants\":" + std::to_string(participants) +
      ",\"attention_checks\":" + std::to_string(attention_checks) +
      ",\"allow_equal\":" + (allow_equal ? "true" : "false") + ",\"systems\":" + kThreeSystems +
      ",\"stories\":" + WriteStories(dir.path(), 4, 3) + "}";
  auto spec = ParseStudySpec(json, "study.json", dir.path());
  EXPECT_TRUE(spec.ok()) << spec.status().ToString();
  auto plan = MakePlan(*spec);
  EXPECT_TRUE(plan.ok());
  return *plan;
}

StudyKey KeyOf(const StudyPlan& plan) {
  StudyKey key;
  key.study = plan.spec.name;
  key.systems = plan.spec.systems;
  key.allow_equal = plan.spec.allow_equal;
  key.max_failed_attention_checks = plan.spec.max_failed_attention_checks;
  for (const auto& p : plan.participants) {
    for (const auto& t : p.trials) key.trials.push_back(t);
  }
  return key;
}

// P(system a preferred to b) in the simulation.
using Truth = std::map<std::pair<std::string, std::string>, double>;

std::vector<Answer> Simulate(const StudyPlan& plan, const Truth& truth, uint64_t seed,
                             double left_bias = 0.0) {
  SplitMixRng rng(seed);
  std::vector<Answer> answers;
  for (const auto& p : plan.participants) {
    for (const auto& t : p.trials) {
      Answer a;
      a.participant = p.id;
      a.trial_id = t.trial_id;
      a.where = "sim:" + t.trial_id;
      if (!t.attention_check.empty()) {
        a.answer = t.expected_answer;
      } else if (rng.Uniform() < left_bias) {
        a.answer = "left";
      } else {
        auto it = truth.find({t.left_system, t.right_system});
        const double p_left =
            it != truth.end() ? it->second : 1.0 - truth.at({t.right_system, t.left_system});
        a.answer = rng.Uniform() < p_left ? "left" : "right";
      }
      answers.push_back(a);
    }
  }
  return answers;
}

const PairingResult& Find(const AnalysisResult& r, const std::string& a, const std::string& b) {
  for (const auto& p : r.pairings) {
    if (p.system_a == a && p.system_b == b) return p;
  }
  ADD_FAILURE() << "no pairing " << a << " vs " << b;
  return r.pairings.front();
}

TEST(AnalysisTest, RecoversAKnownPreference) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 300, 0);
  const Truth truth = {{{"natural", "template"}, 0.55},
                       {{"natural", "framewise"}, 0.85},
                       {{"template", "framewise"}, 0.80}};
  auto res = Analyze(KeyOf(plan), Simulate(plan, truth, 17), {.bootstrap_samples = 500});
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  ASSERT_EQ(res->pairings.size(), 3u);
  for (const auto& [pair, p] : truth) {
    const PairingResult& r = Find(*res, pair.first, pair.second);
    EXPECT_EQ(r.wins_a + r.wins_b,
              pair == std::make_pair(std::string("natural"), std::string("template")) ? 1200 : 900);
    EXPECT_NEAR(r.proportion_a, p, 0.04) << pair.first << " vs " << pair.second;
    EXPECT_LT(r.wilson.lo, p);
    EXPECT_GT(r.wilson.hi, p);
    EXPECT_LT(r.bootstrap.lo, r.proportion_a);
    EXPECT_GT(r.bootstrap.hi, r.proportion_a);
    EXPECT_EQ(r.a_on_left * 2, r.wins_a + r.wins_b) << "sides balanced";
  }
  EXPECT_LT(Find(*res, "template", "framewise").p_value, 1e-10);
  // Bradley–Terry ranks natural > template > framewise.
  ASSERT_TRUE(res->have_bradley_terry);
  EXPECT_GT(res->bradley_terry.log_strength[0], res->bradley_terry.log_strength[1]);
  EXPECT_GT(res->bradley_terry.log_strength[1], res->bradley_terry.log_strength[2]);
  // No side bias simulated: the left proportion is near one half.
  EXPECT_NEAR(res->side_bias.proportion_left, 0.5, 0.03);
  EXPECT_EQ(res->included_participants, 300);
}

TEST(AnalysisTest, DetectsSideBias) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 40, 0);
  const Truth none = {{{"natural", "template"}, 0.5},
                      {{"natural", "framewise"}, 0.5},
                      {{"template", "framewise"}, 0.5}};
  auto res = Analyze(KeyOf(plan), Simulate(plan, none, 3, /*left_bias=*/0.4), {});
  ASSERT_TRUE(res.ok());
  EXPECT_GT(res->side_bias.proportion_left, 0.6);
  EXPECT_LT(res->side_bias.p_value, 1e-6);
  // Because sides are counterbalanced, the bias does not leak into the pairings much.
  for (const auto& p : res->pairings) EXPECT_NEAR(p.proportion_a, 0.5, 0.12);
}

TEST(AnalysisTest, BootstrapWidensForCorrelatedParticipants) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 40, 0);
  // Half the participants always prefer template over framewise, half never: the pooled
  // proportion is 1/2 but the answers are perfectly correlated within a person.
  std::vector<Answer> answers;
  for (size_t i = 0; i < plan.participants.size(); ++i) {
    const auto& p = plan.participants[i];
    for (const auto& t : p.trials) {
      const bool likes_template = i < plan.participants.size() / 2;
      const bool template_left = t.left_system == "template";
      const bool template_shown = template_left || t.right_system == "template";
      std::string ans = "left";
      if (template_shown) ans = (likes_template == template_left) ? "left" : "right";
      answers.push_back({p.id, t.trial_id, ans, "", "", "", "sim"});
    }
  }
  auto res = Analyze(KeyOf(plan), answers, {.bootstrap_samples = 1000, .seed = 2});
  ASSERT_TRUE(res.ok()) << res.status().ToString();
  const PairingResult& tf = Find(*res, "template", "framewise");
  EXPECT_NEAR(tf.proportion_a, 0.5, 1e-12);
  const double wilson_width = tf.wilson.hi - tf.wilson.lo;
  const double boot_width = tf.bootstrap.hi - tf.bootstrap.lo;
  EXPECT_GT(boot_width, 1.5 * wilson_width) << wilson_width << " vs " << boot_width;
  // Deterministic from the seed.
  auto again = Analyze(KeyOf(plan), answers, {.bootstrap_samples = 1000, .seed = 2});
  EXPECT_EQ(PairingsCsv(*res), PairingsCsv(*again));
}

TEST(AnalysisTest, AttentionFailuresExcludeParticipants) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 4, 2);
  const Truth truth = {{{"natural", "template"}, 0.5},
                       {{"natural", "framewise"}, 0.9},
                       {{"template", "framewise"}, 0.9}};
  std::vector<Answer> answers = Simulate(plan, truth, 9);
  int flipped = 0;
  for (auto& a : answers) {
    for (const auto& t : plan.participants[1].trials) {
      if (t.trial_id == a.trial_id && !t.attention_check.empty() && flipped == 0) {
        a.answer = t.expected_answer == "left" ? "right" : "left";
        ++flipped;
      }
    }
  }
  ASSERT_EQ(flipped, 1);
  auto res = Analyze(KeyOf(plan), answers, {});
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res->included_participants, 3);
  EXPECT_TRUE(res->participants[1].excluded);
  EXPECT_EQ(res->participants[1].attention_failed, 1);
  EXPECT_EQ(res->judgements, 30);  // 3 participants x 10 comparisons
  // Allowing one failure keeps everybody.
  auto lenient = Analyze(KeyOf(plan), answers, {.max_failed_attention_checks = 1});
  ASSERT_TRUE(lenient.ok());
  EXPECT_EQ(lenient->included_participants, 4);
  EXPECT_EQ(lenient->judgements, 40);
}

TEST(AnalysisTest, TiesAreCountedButExcludedFromTheTest) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 2, 0, /*allow_equal=*/true);
  std::vector<Answer> answers;
  for (const auto& p : plan.participants) {
    for (const auto& t : p.trials) {
      // natural always wins against template; everything else is a tie.
      std::string ans = "equal";
      if (t.left_system == "natural" && t.right_system == "template") ans = "left";
      if (t.left_system == "template" && t.right_system == "natural") ans = "right";
      answers.push_back({p.id, t.trial_id, ans, "", "", "", "sim"});
    }
  }
  auto res = Analyze(KeyOf(plan), answers, {});
  ASSERT_TRUE(res.ok());
  const PairingResult& nt = Find(*res, "natural", "template");
  EXPECT_EQ(nt.wins_a, 8);
  EXPECT_EQ(nt.wins_b, 0);
  EXPECT_EQ(nt.ties, 0);
  EXPECT_DOUBLE_EQ(nt.p_value, 2.0 / 256.0);
  const PairingResult& nf = Find(*res, "natural", "framewise");
  EXPECT_EQ(nf.ties, 6);
  EXPECT_EQ(nf.wins_a + nf.wins_b, 0);
  EXPECT_TRUE(std::isnan(nf.proportion_a));
  EXPECT_EQ(nf.p_value, 1.0);
  EXPECT_EQ(res->side_bias.ties, 12);
}

TEST(AnalysisTest, RowsNotMatchingTheKeyAreNamed) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 2, 0);
  const auto& t0 = plan.participants[0].trials[0];
  const auto& t1 = plan.participants[0].trials[1];
  const auto& t2 = plan.participants[0].trials[2];
  const auto& t3 = plan.participants[0].trials[3];
  headwarp::testing::WriteText(dir / "answers.csv",
                               "participant,trial_id,answer,left_video\n"
                               "P01," +
                                   t0.trial_id + ",left," + t0.left_video +
                                   "\n"
                                   "P01,tdoesnotexist,left,\n"
                                   "P02," +
                                   t1.trial_id +
                                   ",right,\n"
                                   "P01," +
                                   t2.trial_id +
                                   ",maybe,\n"
                                   "P01," +
                                   t0.trial_id +
                                   ",right,\n"
                                   "P01," +
                                   t3.trial_id +
                                   ",equal,\n"
                                   "P01," +
                                   t2.trial_id + ",left,vdeadbeef.mp4\n");
  auto answers = ReadAnswers({dir / "answers.csv"});
  ASSERT_TRUE(answers.ok()) << answers.status().ToString();
  auto res = Analyze(KeyOf(plan), *answers, {});
  ASSERT_FALSE(res.ok());
  const std::string& m = res.status().message();
  EXPECT_NE(m.find("6 answer row(s) do not match"), std::string::npos) << m;
  EXPECT_NE(m.find("answers.csv:3: trial 'tdoesnotexist' is not in the key"), std::string::npos)
      << m;
  EXPECT_NE(
      m.find("answers.csv:4: trial '" + t1.trial_id + "' belongs to participant P01, not P02"),
      std::string::npos)
      << m;
  EXPECT_NE(m.find("answers.csv:5: answer 'maybe'"), std::string::npos) << m;
  EXPECT_NE(m.find("answers.csv:6: trial '" + t0.trial_id + "' was already answered at"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("answers.csv:7: answer 'equal', but this study does not allow ties"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("answers.csv:8: trial '" + t2.trial_id + "' showed other videos"),
            std::string::npos)
      << m;
  // A file without the required columns.
  headwarp::testing::WriteText(dir / "bad.csv", "who,what\nP01,left\n");
  auto bad = ReadAnswers({dir / "bad.csv"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("participant"), std::string::npos);
}

TEST(AnalysisTest, WritesCsvAndJson) {
  TempDir dir;
  const StudyPlan plan = MakeTestPlan(dir, 4, 1);
  const Truth truth = {{{"natural", "template"}, 0.5},
                       {{"natural", "framewise"}, 0.9},
                       {{"template", "framewise"}, 0.9}};
  auto res = Analyze(KeyOf(plan), Simulate(plan, truth, 1), {});
  ASSERT_TRUE(res.ok());
  ASSERT_TRUE(WriteAnalysis(*res, dir / "out").ok());
  for (const char* f : {"pairings.csv", "participants.csv", "bradley_terry.csv", "summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / f)) << f;
  }
  const std::string csv = PairingsCsv(*res);
  EXPECT_EQ(csv.rfind("system_a,system_b,label_a,label_b,wins_a,wins_b,ties,n,", 0), 0u);
  EXPECT_NE(csv.find("\nnatural,template,Motion capture,Template,"), std::string::npos) << csv;
  EXPECT_NE(SummaryJson(*res).find("\"tie_policy\""), std::string::npos);
}

}  // namespace
}  // namespace headwarp::study
