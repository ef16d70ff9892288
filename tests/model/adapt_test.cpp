#include "synth/model/adapt.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "synth/gmm/map_adapt.h"
#include "synth/model/evaluate.h"
#include "synth/model/folds.h"
#include "tests/common/test_support.h"
#include "tests/model/model_test_util.h"

namespace headwarp::model {
namespace {

constexpr double kDeg = 0.017453292519943295;

double MedianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Median template amplitude (deg) and duration (s) of the synthesis of `track`.
std::pair<double, double> SynthMedians(const TemplateModel& m, const features::FeatureTrack& track,
                                       uint64_t seed) {
  SynthesisOptions so;
  so.seed = seed;
  SynthesisTrace trace;
  auto c = m.Synthesize(track, so, &trace);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  std::vector<double> amp, dur;
  for (int a = 0; a < kNumAngles; ++a) {
    for (const motion::Template& t : trace.templates[a]) {
      if (t.boundary) continue;
      amp.push_back(t.amplitude / kDeg);
      dur.push_back(t.duration_s);
    }
  }
  return {MedianOf(amp), MedianOf(dur)};
}

class AdaptTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = TemplateModel::Train(testing::KnownClips(testing::KnownProcess(), 3, 120.0, 5),
                                  testing::TestOptions());
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = new TemplateModel(std::move(*m));
    // The "new speaker": twice the amplitudes of the training process.
    testing::KnownProcess big;
    for (double& a : big.median_amplitude_deg) a *= 2.0;
    sample_ = new std::vector<TrainingClip>(testing::KnownClips(big, 1, 60.0, 77));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete sample_;
  }
  static std::vector<SampleItem> Items() {
    return {SampleItem{"speaker", "a.wav", "", "a.csv", "", 0.0, 60.0}};
  }
  static TemplateModel* model_;
  static std::vector<TrainingClip>* sample_;
};
TemplateModel* AdaptTest::model_ = nullptr;
std::vector<TrainingClip>* AdaptTest::sample_ = nullptr;

TEST_F(AdaptTest, AmplitudesMoveTowardsTheSpeakerAndTheChoiceIsRecorded) {
  auto adapted = AdaptTemplateModel(*model_, *sample_, Items());
  ASSERT_TRUE(adapted.ok()) << adapted.status().ToString();
  const features::FeatureTrack track = testing::SyntheticFeatures(12000, 9);
  const double before = SynthMedians(*model_, track, 3).first;
  const double after = SynthMedians(*adapted, track, 3).first;
  // The speaker's own templates (natural, segmented like any curve).
  std::vector<double> nat;
  for (const TemplateSample& t :
       CurveTemplates(sample_->front().motion, "natural", "speaker", model_->shape(),
                      model_->options().segmentation, model_->angle_thresholds())) {
    nat.push_back(t.amplitude_deg);
  }
  const double natural = MedianOf(nat);
  // Twice the amplitude: the adapted median moves most of the way (the sample has ~200
  // events per angle, the chosen relevance factor is small against that).
  EXPECT_GT(after / before, 1.4);
  EXPECT_LT(std::abs(after - natural), 0.2 * natural)
      << "before " << before << " after " << after << " natural " << natural;
  EXPECT_GT(std::abs(before - natural), 2 * std::abs(after - natural));
  ASSERT_EQ(adapted->edits().size(), 1u);
  const std::string& rec = adapted->edits().front();
  EXPECT_NE(rec.find("\"kind\":\"adaptation\""), std::string::npos);
  EXPECT_NE(rec.find("\"relevance_factor\""), std::string::npos);
  EXPECT_NE(rec.find("heldout_mean_log_likelihood"), std::string::npos);
  EXPECT_NE(rec.find("\"a.wav\""), std::string::npos);
  EXPECT_TRUE(model_->edits().empty());
}

TEST_F(AdaptTest, AdaptingTwiceGivesTheSameBytesAndTheFileRoundTrips) {
  auto a1 = AdaptTemplateModel(*model_, *sample_, Items());
  auto a2 = AdaptTemplateModel(*model_, *sample_, Items());
  ASSERT_TRUE(a1.ok() && a2.ok());
  EXPECT_EQ(a1->ToJson(), a2->ToJson());
  auto loaded = TemplateModel::FromJson(a1->ToJson(), "adapted");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->ToJson(), a1->ToJson());
  EXPECT_EQ(loaded->edits(), a1->edits());
  EXPECT_EQ(loaded->PooledStatePrior(), a1->PooledStatePrior());
  const features::FeatureTrack track = testing::SyntheticFeatures(3000, 4);
  SynthesisOptions so;
  auto c1 = a1->Synthesize(track, so), c2 = loaded->Synthesize(track, so);
  ASSERT_TRUE(c1.ok() && c2.ok());
  EXPECT_EQ(c1->r, c2->r);
}

TEST_F(AdaptTest, InfiniteRelevanceKeepsEveryParameter) {
  AdaptationOptions o;
  o.relevance_candidates = {gmm::kInfiniteRelevance};
  auto a = AdaptTemplateModel(*model_, *sample_, Items(), o);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  const features::FeatureTrack track = testing::SyntheticFeatures(3000, 4);
  SynthesisOptions so;
  auto c0 = model_->Synthesize(track, so), c1 = a->Synthesize(track, so);
  ASSERT_TRUE(c0.ok() && c1.ok());
  EXPECT_EQ(c0->r, c1->r);
  EXPECT_EQ(a->edits().size(), 1u);  // still recorded
}

TEST_F(AdaptTest, ShortOrMotionlessSamplesAreRefused) {
  const TrainingClip short_clip = SliceClip(sample_->front(), 0, 1500);  // 15 s
  auto a = AdaptTemplateModel(*model_, {short_clip}, Items());
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("fewer than 20 s"), std::string::npos);
  TrainingClip still = sample_->front();
  for (Vec3& r : still.motion.r) r.setZero();
  EXPECT_FALSE(AdaptTemplateModel(*model_, {still}, Items()).ok());
}

TEST_F(AdaptTest, MotionScalesActOnTheDistributions) {
  const features::FeatureTrack track = testing::SyntheticFeatures(12000, 9);
  const auto [amp0, dur0] = SynthMedians(*model_, track, 3);
  auto fast = ScaleMotionLevel(*model_, 2.0, 1.0);
  ASSERT_TRUE(fast.ok());
  const auto [amp_f, dur_f] = SynthMedians(*fast, track, 3);
  EXPECT_NEAR(dur_f / dur0, 0.5, 0.08);
  EXPECT_NEAR(amp_f / amp0, 1.0, 0.15);
  auto small = ScaleMotionLevel(*model_, 1.0, 0.5);
  ASSERT_TRUE(small.ok());
  const auto [amp_s, dur_s] = SynthMedians(*small, track, 3);
  EXPECT_NEAR(amp_s / amp0, 0.5, 0.08);
  EXPECT_NEAR(dur_s / dur0, 1.0, 0.15);
  // Continuous and inside the natural position range, even when scaled up.
  auto big = ScaleMotionLevel(*model_, 1.5, 3.0);
  ASSERT_TRUE(big.ok());
  SynthesisOptions so;
  auto c = big->Synthesize(track, so);
  ASSERT_TRUE(c.ok());
  double max_step = 0;
  for (size_t i = 1; i < c->r.size(); ++i) {
    max_step = std::max(max_step, (c->r[i] - c->r[i - 1]).cwiseAbs().maxCoeff());
    for (int a = 0; a < kNumAngles; ++a) {
      EXPECT_GE(c->r[i][a], model_->angle(a).min_position_rad - 1e-12);
      EXPECT_LE(c->r[i][a], model_->angle(a).max_position_rad + 1e-12);
    }
  }
  EXPECT_LT(max_step, 2.0 * kDeg);  // no jump: at most 2 degrees in 10 ms
  ASSERT_EQ(big->edits().size(), 1u);
  EXPECT_NE(big->edits()[0].find("\"speed_scale\":1.5"), std::string::npos);
  // 1, 1 is no edit; bad scales are errors.
  auto same = ScaleMotionLevel(*model_, 1.0, 1.0);
  ASSERT_TRUE(same.ok());
  EXPECT_TRUE(same->edits().empty());
  EXPECT_FALSE(ScaleMotionLevel(*model_, 0.0, 1.0).ok());
  EXPECT_FALSE(ScaleMotionLevel(*model_, 1.0, std::nan("")).ok());
  // A speed scale of 2^31 shrank templates far below a frame and synthesis ran without bound.
  EXPECT_FALSE(ScaleMotionLevel(*model_, 2147483648.0, 1.0).ok());
  EXPECT_FALSE(ScaleMotionLevel(*model_, 1.0, 1e20).ok());
  EXPECT_TRUE(ScaleMotionLevel(*model_, 100.0, 0.01).ok());
}

TEST(FoldsTest, SpeakerFoldsAndTheAdaptationCut) {
  auto clips = testing::KnownClips(testing::KnownProcess(), 4, 30.0, 3);
  const std::vector<std::string> speakers = {"a", "b", "a", "c"};
  auto by_clip = MakeFolds(clips, speakers, FoldKind::kClip);
  ASSERT_TRUE(by_clip.ok());
  ASSERT_EQ(by_clip->size(), 4u);
  EXPECT_EQ((*by_clip)[2].train, (std::vector<int>{0, 1, 3}));
  auto by_speaker = MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.3);
  ASSERT_TRUE(by_speaker.ok()) << by_speaker.status().ToString();
  ASSERT_EQ(by_speaker->size(), 3u);
  const Fold& a = (*by_speaker)[0];
  EXPECT_EQ(a.name, "a");
  EXPECT_EQ(a.held_out, (std::vector<int>{0, 2}));
  EXPECT_EQ(a.train, (std::vector<int>{1, 3}));
  // 30 % of 60 s = 18 s, cut inside the first clip.
  ASSERT_EQ(a.adaptation.size(), 1u);
  ASSERT_EQ(a.scored.size(), 2u);
  EXPECT_NEAR(a.adaptation_seconds, 18.0, 0.011);
  EXPECT_NEAR(a.scored_seconds, 42.0, 0.011);
  EXPECT_EQ(a.adaptation[0].motion.r.front(), clips[0].motion.r.front());
  EXPECT_EQ(a.scored[0].motion.r.front(), clips[0].motion.r[1800]);
  EXPECT_EQ(a.scored[0].features.f0_hz.front(), clips[0].features.f0_hz[1800]);
  EXPECT_EQ(a.scored[0].id, "clip0[18.00-30.00 s]");
  // Per clip: the first 30 % of each of a's clips (9 s of each), the rest of each scored.
  auto per_clip = MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.3, 0.0, true);
  ASSERT_TRUE(per_clip.ok()) << per_clip.status().ToString();
  const Fold& pa = (*per_clip)[0];
  ASSERT_EQ(pa.adaptation.size(), 2u);
  ASSERT_EQ(pa.scored.size(), 2u);
  EXPECT_NEAR(pa.adaptation_seconds, 18.0, 0.011);
  EXPECT_EQ(pa.adaptation[1].id, "clip2[0.00-9.00 s]");
  EXPECT_EQ(pa.scored[1].id, "clip2[9.00-30.00 s]");
  EXPECT_EQ(pa.scored[1].motion.r.front(), clips[2].motion.r[900]);
  EXPECT_FALSE(MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.0, 20.0, true).ok());
  // A sample of 1e20 s was an out-of-range double -> int64 conversion that cut nothing and
  // scored everything; samples are at most 24 h, and one longer than a speaker's material
  // leaves that fold out (here all but a's, too few to score).
  const auto huge = MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.0, 1e20);
  ASSERT_FALSE(huge.ok());
  EXPECT_NE(huge.status().message().find("--adapt-seconds: 1e+20 s"), std::string::npos)
      << huge.status().message();
  EXPECT_FALSE(MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.0, 86400.5).ok());
  EXPECT_FALSE(MakeFolds(clips, speakers, FoldKind::kSpeaker, 0.0, 86400.0).ok());
  // A missing speaker, one speaker only, a fraction out of range.
  EXPECT_FALSE(MakeFolds(clips, {"a", "", "a", "c"}, FoldKind::kSpeaker).ok());
  EXPECT_FALSE(MakeFolds(clips, {"a", "a", "a", "a"}, FoldKind::kSpeaker).ok());
  EXPECT_FALSE(MakeFolds(clips, speakers, FoldKind::kSpeaker, 1.0).ok());
  EXPECT_FALSE(ParseFoldKind("utterance").ok());
}

TEST(FoldsTest, LeaveOneSpeakerOutTrainsWithoutTheSpeakerAndAdapts) {
  // Speaker "loud" moves with twice the amplitude; with adaptation its held-out part gets
  // larger synthetic amplitudes than without.
  auto clips = testing::KnownClips(testing::KnownProcess(), 2, 80.0, 11);
  testing::KnownProcess big;
  for (double& a : big.median_amplitude_deg) a *= 2.0;
  auto loud = testing::KnownClips(big, 1, 100.0, 12);
  loud[0].id = "loud";
  clips.push_back(loud[0]);
  auto folds = MakeFolds(clips, {"p", "q", "loud"}, FoldKind::kSpeaker, 0.3);
  ASSERT_TRUE(folds.ok());
  EvaluationOptions o;
  o.training = testing::TestOptions();
  o.adaptation = AdaptationOptions{};
  auto r = EvaluateFolds(clips, *folds, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->fold_kind, "speaker");
  ASSERT_EQ(r->folds.size(), 3u);
  ASSERT_EQ(r->curves.size(), 3u);
  ASSERT_EQ(r->adapted_curves.size(), 3u);
  ASSERT_EQ(r->fold_adaptation.size(), 3u);
  std::vector<double> nat, unadapted, adapted;
  for (const TemplateSample& t : r->templates) {
    if (t.clip.rfind("loud", 0) != 0) continue;
    if (t.system == "natural") nat.push_back(t.amplitude_deg);
    if (t.system == "template") unadapted.push_back(t.amplitude_deg);
    if (t.system == "template_adapted") adapted.push_back(t.amplitude_deg);
  }
  ASSERT_FALSE(adapted.empty());
  const double n = MedianOf(nat), u = MedianOf(unadapted), a = MedianOf(adapted);
  EXPECT_LT(std::abs(a - n), std::abs(u - n))
      << "natural " << n << " unadapted " << u << " adapted " << a;
  EXPECT_GT(r->most_likely_adapted.RowTotal(0) + r->most_likely_adapted.RowTotal(1) +
                r->most_likely_adapted.RowTotal(2),
            100);
}

TEST(FoldsTest, AFoldThatCannotBeAdaptedIsScoredUnadaptedAndRecorded) {
  // "short" (30 s: a 9 s sample, under the 20 s floor) and "tiny" (6 s: 1.8 s, shorter than
  // a piece, so no sample at all) cannot be adapted to; the evaluation goes on.
  auto clips = testing::KnownClips(testing::KnownProcess(), 2, 80.0, 11);
  auto short_clip = testing::KnownClips(testing::KnownProcess(), 1, 30.0, 13);
  auto tiny = testing::KnownClips(testing::KnownProcess(), 1, 6.0, 14);
  short_clip[0].id = "short";
  tiny[0].id = "tiny";
  clips.push_back(short_clip[0]);
  clips.push_back(tiny[0]);
  auto folds = MakeFolds(clips, {"p", "q", "short", "tiny"}, FoldKind::kSpeaker, 0.3);
  ASSERT_TRUE(folds.ok()) << folds.status().ToString();
  ASSERT_EQ(folds->size(), 4u);
  EXPECT_TRUE((*folds)[3].adaptation.empty());
  EvaluationOptions o;
  o.training = testing::TestOptions();
  o.adaptation = AdaptationOptions{};
  auto r = EvaluateFolds(clips, *folds, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->fold_not_adapted.size(), 4u);
  EXPECT_TRUE(r->fold_not_adapted[0].empty()) << r->fold_not_adapted[0];
  EXPECT_TRUE(r->fold_not_adapted[1].empty()) << r->fold_not_adapted[1];
  EXPECT_NE(r->fold_not_adapted[2].find("fewer than 20 s"), std::string::npos)
      << r->fold_not_adapted[2];
  EXPECT_NE(r->fold_not_adapted[3].find("no adaptation sample"), std::string::npos);
  // Every scored item has both curves; on the folds not adapted they are the same curve.
  ASSERT_EQ(r->adapted_curves.size(), r->curves.size());
  for (size_t i = 0; i < r->clips.size(); ++i) {
    const int f = r->item_fold[i];
    if (f >= 2) {
      EXPECT_EQ(r->adapted_curves[i].r, r->curves[i].r) << r->clips[i];
    } else {
      EXPECT_NE(r->adapted_curves[i].r, r->curves[i].r) << r->clips[i];
    }
  }
  // Recorded in the report.
  headwarp::testing::TempDir dir;
  ASSERT_TRUE(WriteEvaluation(*r, dir.path(), (dir / "no_plot_script.py").string()).ok());
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["folds_not_adapted"].size(), 2u);
  EXPECT_EQ(j["folds_not_adapted"][0]["held_out"], "short");
  EXPECT_EQ(j["folds_not_adapted"][1]["held_out"], "tiny");
  EXPECT_EQ(j["folds"][2]["adaptation"]["applied"], false);
  EXPECT_EQ(j["folds"][0]["adaptation"]["kind"], "adaptation");
  EXPECT_FALSE(j["folds"][0]["adaptation"].contains("applied"));
}

}  // namespace
}  // namespace headwarp::model
