#include "synth/model/template_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "synth/motion/motion_io.h"
#include "tests/model/model_test_util.h"

namespace headwarp::model {
namespace {

using testing::GenerateKnownMotion;
using testing::KnownClips;
using testing::KnownProcess;
using testing::SyntheticFeatures;
using testing::TestOptions;

constexpr double kDeg = 0.017453292519943295;

// One model shared by the tests (training takes well under a second).
const TemplateModel& SharedModel() {
  static const TemplateModel* m = [] {
    auto r = TemplateModel::Train(KnownClips(KnownProcess(), 4, 150.0, 5), TestOptions());
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return new TemplateModel(std::move(r).value());
  }();
  return *m;
}

TEST(TemplateModelTest, RecoversStateProportionsAndStatistics) {
  const KnownProcess p;
  const auto clips = KnownClips(p, 4, 150.0, 5);
  // The truth: the generated templates themselves (non-boundary), per state.
  std::array<int64_t, 3> count{};
  std::array<double, 3> sum_log_d{}, sum_log_a{};
  for (int c = 0; c < 4; ++c) {
    const auto g = GenerateKnownMotion(p, 150.0, 5 + 17 * c);
    for (int a = 0; a < 3; ++a) {
      for (size_t i = 1; i + 1 < g.templates[a].size(); ++i) {
        const int s = g.states[a][i];
        ++count[s];
        sum_log_d[s] += std::log(g.templates[a][i].duration_s);
        sum_log_a[s] += std::log(g.templates[a][i].amplitude);
      }
    }
  }
  const TemplateModel& m = SharedModel();
  std::array<int64_t, 3> got{};
  for (int a = 0; a < 3; ++a) {
    for (int s = 0; s < 3; ++s) got[s] += m.angle(a).states[s].samples;
  }
  const double total = count[0] + count[1] + count[2];
  const double got_total = got[0] + got[1] + got[2];
  EXPECT_NEAR(got_total / total, 1.0, 0.03);  // segmentation finds (almost) every template
  for (int s = 0; s < 3; ++s) {
    EXPECT_NEAR(got[s] / got_total, count[s] / total, 0.02) << "state " << s;
    // Mean log duration and amplitude of the state, pooled over angles, from the models.
    double md = 0, ma = 0, w = 0;
    for (int a = 0; a < 3; ++a) {
      const StateModel& sm = m.angle(a).states[s];
      md += sm.samples * sm.duration_model.Mean()[0];
      ma += sm.samples * sm.amplitude_model.Mean()[0];
      w += sm.samples;
    }
    EXPECT_NEAR(md / w, sum_log_d[s] / count[s], 0.06) << "state " << s;
    EXPECT_NEAR(ma / w, sum_log_a[s] / count[s], 0.08) << "state " << s;
  }
}

TEST(TemplateModelTest, SameSeedSameCurveBytes) {
  const TemplateModel& m = SharedModel();
  const auto track = SyntheticFeatures(6000, 9);
  SynthesisOptions so;
  so.seed = 42;
  auto a = m.Synthesize(track, so);
  auto b = m.Synthesize(track, so);
  so.seed = 43;
  auto c = m.Synthesize(track, so);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  const auto ta = motion::FormatMotion(*a, "csv");
  const auto tb = motion::FormatMotion(*b, "csv");
  const auto tc = motion::FormatMotion(*c, "csv");
  ASSERT_TRUE(ta.ok() && tb.ok() && tc.ok());
  EXPECT_EQ(*ta, *tb);
  EXPECT_NE(*ta, *tc);
}

TEST(TemplateModelTest, TrainingDoesNotDependOnThreads) {
  const auto clips = KnownClips(KnownProcess(), 3, 60.0, 8);
  TrainingOptions o = TestOptions();
  o.threads = 1;
  auto m1 = TemplateModel::Train(clips, o);
  o.threads = 2;
  auto m2 = TemplateModel::Train(clips, o);
  ASSERT_TRUE(m1.ok() && m2.ok());
  // The options record no thread count, so the files must be identical byte for byte.
  EXPECT_EQ(m1->ToJson(), m2->ToJson());
  const auto track = SyntheticFeatures(3000, 2);
  SynthesisOptions so;
  so.seed = 7;
  auto c1 = m1->Synthesize(track, so);
  auto c2 = m2->Synthesize(track, so);
  ASSERT_TRUE(c1.ok() && c2.ok());
  EXPECT_EQ(*motion::FormatMotion(*c1, "csv"), *motion::FormatMotion(*c2, "csv"));
}

TEST(TemplateModelTest, ContinuityAtEveryTemplateBoundary) {
  const TemplateModel& m = SharedModel();
  const auto track = SyntheticFeatures(12000, 4);
  SynthesisTrace trace;
  SynthesisOptions so;
  so.seed = 3;
  auto curve = m.Synthesize(track, so, &trace);
  ASSERT_TRUE(curve.ok());
  for (int a = 0; a < 3; ++a) {
    const auto& t = trace.templates[a];
    ASSERT_GT(t.size(), 50u);
    for (size_t i = 1; i < t.size(); ++i) {
      EXPECT_EQ(t[i].start_value, t[i - 1].end_value) << "angle " << a << " template " << i;
      EXPECT_NEAR(t[i].start_s, t[i - 1].start_s + t[i - 1].duration_s, 1e-9);
      EXPECT_EQ(t[i].direction, -t[i - 1].direction);
      EXPECT_GE(t[i].amplitude, 0.0);
      // The curve at the junction frame is within one frame's movement of the junction value.
      const int64_t f = static_cast<int64_t>(std::llround(t[i].start_s * 100.0));
      if (f > 0 && f < curve->size()) {
        EXPECT_NEAR(curve->r[f][a], t[i].start_value, 0.5 * kDeg);
      }
    }
  }
  double max_step = 0;
  for (int64_t i = 1; i < curve->size(); ++i) {
    max_step = std::max(max_step, (curve->r[i] - curve->r[i - 1]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_step, 1.0 * kDeg);  // no jumps: < 100 deg/s at any frame
}

TEST(TemplateModelTest, HourLongSynthesisStaysInNaturalRangeWithoutDrift) {
  const TemplateModel& m = SharedModel();
  const int64_t frames = 360000;  // one hour at 100 Hz
  const auto track = SyntheticFeatures(frames, 77);
  SynthesisOptions so;
  so.seed = 11;
  so.start_pose_rad = Vec3(0.05, -0.1, 0.02);
  auto curve = m.Synthesize(track, so);
  ASSERT_TRUE(curve.ok());
  ASSERT_EQ(curve->size(), frames);
  for (int a = 0; a < 3; ++a) {
    const double lo = so.start_pose_rad[a] + m.angle(a).min_position_rad;
    const double hi = so.start_pose_rad[a] + m.angle(a).max_position_rad;
    double first = 0, last = 0, step = 0;
    const int64_t window = 60000;  // ten minutes
    for (int64_t i = 0; i < frames; ++i) {
      const double v = curve->r[i][a];
      ASSERT_TRUE(std::isfinite(v));
      ASSERT_GE(v, lo - 1e-12) << "angle " << a << " frame " << i;
      ASSERT_LE(v, hi + 1e-12) << "angle " << a << " frame " << i;
      if (i < window) first += v;
      if (i >= frames - window) last += v;
      if (i > 0) step = std::max(step, std::abs(v - curve->r[i - 1][a]));
    }
    // No drift: the mean of the last ten minutes is as close to the first ten's as the
    // natural range allows by chance (well under a quarter of it).
    EXPECT_LT(std::abs(first - last) / window, 0.25 * (hi - lo)) << "angle " << a;
    EXPECT_LT(step, 1.0 * kDeg) << "angle " << a;
  }
}

TEST(TemplateModelTest, AmplitudeScaleScalesMotion) {
  const TemplateModel& m = SharedModel();
  const auto track = SyntheticFeatures(3000, 5);
  SynthesisOptions so;
  so.seed = 5;
  auto one = m.Synthesize(track, so);
  so.amplitude_scale = 0.5;
  auto half = m.Synthesize(track, so);
  ASSERT_TRUE(one.ok() && half.ok());
  for (int64_t i = 0; i < one->size(); i += 97) {
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(half->r[i][a], 0.5 * one->r[i][a], 1e-12);
  }
}

TEST(TemplateModelTest, StatesAreSampledNotMaximised) {
  const TemplateModel& m = SharedModel();
  const auto track = SyntheticFeatures(30000, 6);
  SynthesisTrace sampled, most_likely;
  SynthesisOptions so;
  so.seed = 9;
  ASSERT_TRUE(m.Synthesize(track, so, &sampled).ok());
  so.state_selection = StateSelection::kMostLikely;
  ASSERT_TRUE(m.Synthesize(track, so, &most_likely).ok());
  std::array<int64_t, 3> count{};
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 1; i < sampled.states[a].size(); ++i) {
      ++count[static_cast<int>(sampled.states[a][i])];
    }
  }
  const double total = count[0] + count[1] + count[2];
  // Sampling keeps every state, near the training proportions (0.6 / 0.3 / 0.1).
  EXPECT_NEAR(count[0] / total, 0.6, 0.1);
  EXPECT_NEAR(count[1] / total, 0.3, 0.1);
  EXPECT_NEAR(count[2] / total, 0.1, 0.06);
  EXPECT_NE(sampled.states[0], most_likely.states[0]);
}

TEST(TemplateModelTest, SparseStateIsShrunkNotDropped) {
  KnownProcess p;
  p.state_prob = {0.88, 0.115, 0.005};  // a handful of fast templates
  auto m = TemplateModel::Train(KnownClips(p, 1, 60.0, 21), TestOptions());
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  for (int a = 0; a < 3; ++a) {
    const StateModel& fast = m->angle(a).states[2];
    EXPECT_LT(fast.samples, 10);
    EXPECT_LT(fast.shrinkage_weight, 0.5);
    EXPECT_EQ(fast.amplitude_model.dims(), static_cast<int>(fast.input_model.dims()) + 2);
    EXPECT_TRUE(fast.amplitude_model.Mean().allFinite());
  }
  SynthesisOptions so;
  auto c = m->Synthesize(SyntheticFeatures(2000, 1), so);
  ASSERT_TRUE(c.ok());
}

TEST(TemplateModelTest, SaveLoadGivesSameCurve) {
  const TemplateModel& m = SharedModel();
  const std::string json = m.ToJson();
  auto loaded = TemplateModel::FromJson(json, "test.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->ToJson(), json);
  const auto track = SyntheticFeatures(5000, 12);
  SynthesisOptions so;
  so.seed = 99;
  auto a = m.Synthesize(track, so);
  auto b = loaded->Synthesize(track, so);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*motion::FormatMotion(*a, "csv"), *motion::FormatMotion(*b, "csv"));
}

TEST(TemplateModelTest, InputModelSelectionIsHeldOutAndRecorded) {
  // The default "select": every candidate scored over the training clips, the best one used.
  TrainingOptions o = TestOptions();
  o.input_model = TrainingOptions().input_model;
  o.input_components = TrainingOptions().input_components;
  auto trained = TemplateModel::Train(KnownClips(KnownProcess(), 3, 100.0, 5), o);
  ASSERT_TRUE(trained.ok()) << trained.status().ToString();
  const TemplateModel& m = *trained;
  ASSERT_TRUE(m.options().input_model.is_select());
  for (int s = 0; s < kNumStates; ++s) {
    const InputModelSelection& sel = m.input_selection(s);
    ASSERT_EQ(sel.heldout_log_likelihood.size(), 2u * m.options().input_components) << s;
    double best = -std::numeric_limits<double>::infinity();
    std::string best_name;
    for (const auto& [name, score] : sel.heldout_log_likelihood) {
      EXPECT_TRUE(std::isfinite(score)) << name;
      if (score > best) {
        best = score;
        best_name = name;
      }
    }
    EXPECT_EQ(best_name, std::string(Name(sel.pooling)) + "/" + std::to_string(sel.components))
        << "state " << s;
    // A pooled choice is one model for all three angles.
    const auto& g0 = m.angle(0).states[s].input_model;
    const auto& g1 = m.angle(1).states[s].input_model;
    if (sel.pooling == InputPooling::kPooled) {
      EXPECT_EQ(g0.means()[0], g1.means()[0]) << "state " << s;
    }
    EXPECT_LE(g0.num_components(), sel.components);
  }
  // The record survives a save and load.
  auto loaded = TemplateModel::FromJson(m.ToJson(), "test.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  for (int s = 0; s < kNumStates; ++s) {
    EXPECT_EQ(loaded->input_selection(s).pooling, m.input_selection(s).pooling);
    EXPECT_EQ(loaded->input_selection(s).heldout_log_likelihood,
              m.input_selection(s).heldout_log_likelihood);
  }
}

TEST(TemplateModelTest, FixedInputModelOptions) {
  const auto clips = KnownClips(KnownProcess(), 3, 60.0, 8);
  TrainingOptions o = TestOptions();
  o.input_model = InputPooling::kPooled;
  o.input_components = 1;
  auto pooled = TemplateModel::Train(clips, o);
  o.input_model = InputPooling::kAngle;
  auto per_angle = TemplateModel::Train(clips, o);
  ASSERT_TRUE(pooled.ok() && per_angle.ok());
  for (int s = 0; s < kNumStates; ++s) {
    EXPECT_TRUE(pooled->input_selection(s).heldout_log_likelihood.empty());
    EXPECT_EQ(pooled->input_selection(s).pooling, InputPooling::kPooled);
    EXPECT_EQ(per_angle->input_selection(s).pooling, InputPooling::kAngle);
    const auto& p0 = pooled->angle(0).states[s].input_model;
    const auto& p2 = pooled->angle(2).states[s].input_model;
    EXPECT_EQ(p0.means()[0], p2.means()[0]);
    EXPECT_EQ(p0.covariances()[0], p2.covariances()[0]);
    // Per angle: each angle's own data (the three angles' samples differ).
    EXPECT_NE(per_angle->angle(0).states[s].input_model.means()[0],
              per_angle->angle(2).states[s].input_model.means()[0]);
  }
  EXPECT_FALSE(ParseChoice<InputPooling>("both").ok());
}

TEST(TemplateModelTest, AheadInputsAverageTheNextHalfSecond) {
  // Voiced and loud for the first 100 frames, silent after.
  features::FeatureTrack t = SyntheticFeatures(400, 3);
  for (int64_t i = 0; i < t.size(); ++i) {
    t.voiced[i] = i < 100 ? 1 : 0;
    t.log_energy_smooth[i] = i < 100 ? -2.0 : -8.0;
  }
  const FeatureNormalisation norm = ComputeNormalisation(t);
  std::array<AngleContext, kNumAngles> ctx;
  for (auto& c : ctx) c.current.duration_s = 0.3;
  const auto u = ComputeInputs({"voicing_ahead", "log_energy_ahead"}, 0, ctx, t, norm, 75, 0.005);
  // Frames 75..125: 25 of 51 voiced.
  EXPECT_NEAR(u[0], 25.0 / 51.0, 1e-12);
  const double mean = (25.0 * -2.0 + 26.0 * -8.0) / 51.0;
  EXPECT_NEAR(u[1], (mean - norm.log_energy_mean) / norm.log_energy_sd, 1e-9);
  // At the end of the track the window is cut short, not read past the end.
  const auto end = ComputeInputs({"voicing_ahead"}, 0, ctx, t, norm, 399, 0.005);
  EXPECT_EQ(end[0], 0.0);
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

TEST(TemplateModelTest, LoadRejectsBadFiles) {
  const std::string good = SharedModel().ToJson();
  struct Case {
    std::string text;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {Replace(good, "\"version\": 4", "\"version\": 5"), "version 5"},
      {Replace(good, "\"selected\": \"gmm\"", "\"selected\": \"svm\""),
       "not a known state selector"},
      {Replace(good, "\"logistic\": null", "\"logistic\": {}"), "selector is 'gmm'"},
      {Replace(good, "\"transition\": [", "\"transitions\": ["), "transitions is not a known"},
      {Replace(good, "\"template_shape\"", "\"template_shapes\""), "template_shapes is not a"},
      {Replace(good, "\"typical_log_amplitude\": ", "\"typical_log_duration\": "),
       "typical_log_amplitude is missing"},
      // (a repeated key: the last one counts)
      {Replace(good,
               "\"min_position_rad\": ", "\"min_position_rad\": null, \"max_position_rad\": "),
       "not a number"},
      {Replace(good, "\"weight\": ", "\"weight\": -"), "has weight -"},
      {"{not json", "not valid JSON"},
      // Unknown (misspelt) keys are errors at every level.
      {Replace(good, "\"format\"", "\"colour\": 1, \"format\""), "model.colour is not a known"},
      {Replace(good, "\"samples\": ", "\"sampels\": 1, \"samples\": "),
       "states[0].sampels is not a known"},
      {Replace(good, "\"weight\": ", "\"wieght\": 1, \"weight\": "), "wieght is not a known"},
  };
  for (const Case& c : cases) {
    auto r = TemplateModel::FromJson(c.text, "bad.json");
    ASSERT_FALSE(r.ok()) << c.expect;
    EXPECT_NE(r.status().message().find(c.expect), std::string::npos) << r.status().ToString();
    EXPECT_NE(r.status().message().find("bad.json"), std::string::npos);
  }
  // A non-positive-definite covariance: make the first covariance's first diagonal negative.
  const size_t cov = good.find("\"covariance\"");
  ASSERT_NE(cov, std::string::npos);
  const size_t num = good.find_first_of("-0123456789", good.find("[", good.find("[", cov) + 1));
  std::string bad = good;
  bad.insert(num, "-");
  if (bad[num + 1] == '-') bad.erase(num, 2);  // it was negative: make it positive huge instead
  auto r = TemplateModel::FromJson(bad, "bad.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("positive definite"), std::string::npos)
      << r.status().ToString();
}

TEST(TemplateModelTest, RejectsBadOptionsAndInputs) {
  TrainingOptions o = TestOptions();
  o.inputs = {"log_energy", "shoe_size"};
  EXPECT_FALSE(TemplateModel::Train(KnownClips(KnownProcess(), 1, 20.0, 1), o).ok());
  o = TestOptions();
  EXPECT_FALSE(ParseEnum<ThresholdMethod>("median").ok());
  o = TestOptions();
  EXPECT_FALSE(ParseChoice<Transition>("hmm").ok());
  EXPECT_FALSE(TemplateModel::Train({}, TestOptions()).ok());
  features::FeatureTrack empty;
  EXPECT_FALSE(SharedModel().Synthesize(empty, SynthesisOptions()).ok());
  SynthesisOptions so;
  so.amplitude_scale = -1;
  EXPECT_FALSE(SharedModel().Synthesize(SyntheticFeatures(100, 1), so).ok());
}

// A sticky state process: P(s_new | s_prev) far from the state proportions.
KnownProcess StickyProcess() {
  KnownProcess p;
  p.transition =
      std::array<std::array<double, 3>, 3>{{{0.8, 0.15, 0.05}, {0.3, 0.6, 0.1}, {0.2, 0.2, 0.6}}};
  return p;
}

const std::vector<TrainingClip>& StickyClips() {
  static const auto* clips =
      new std::vector<TrainingClip>(KnownClips(StickyProcess(), 2, 120.0, 31));
  return *clips;
}

// The model of the sticky process with the tests' options (transition "markov").
const TemplateModel& StickyModel() {
  static const TemplateModel* m = [] {
    auto r = TemplateModel::Train(StickyClips(), TestOptions());
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return new TemplateModel(std::move(r).value());
  }();
  return *m;
}

TEST(TemplateModelTest, TransitionMatrixIsRecovered) {
  const KnownProcess p = StickyProcess();
  const TemplateModel* m = &StickyModel();
  EXPECT_EQ(m->transition_weight(), 1.0);
  // The three angles are independent chains: their mean estimate, against the truth. Rows of
  // the rarer states have fewer samples (fast: ~200 over the angles).
  for (int i = 0; i < kNumStates; ++i) {
    for (int j = 0; j < kNumStates; ++j) {
      double mean = 0;
      for (int a = 0; a < kNumAngles; ++a) mean += m->angle(a).transition[i][j] / kNumAngles;
      EXPECT_NEAR(mean, (*p.transition)[i][j], i == 0 ? 0.04 : 0.1) << i << "->" << j;
    }
    for (int a = 0; a < kNumAngles; ++a) {
      const TransitionMatrix& t = m->angle(a).transition;
      EXPECT_NEAR(t[i][0] + t[i][1] + t[i][2], 1.0, 1e-12);
    }
  }
}

// The fraction of consecutive synthetic templates of an angle that share their state.
double SelfTransitionFraction(const TemplateModel& model) {
  SynthesisTrace trace;
  SynthesisOptions so;
  so.seed = 4;
  EXPECT_TRUE(model.Synthesize(SyntheticFeatures(20000, 2), so, &trace).ok());
  double same = 0, total = 0;
  for (int a = 0; a < kNumAngles; ++a) {
    for (size_t i = 2; i < trace.states[a].size(); ++i) {
      same += trace.states[a][i] == trace.states[a][i - 1] ? 1 : 0;
      total += 1;
    }
  }
  return same / total;
}

TEST(TemplateModelTest, TransitionTermEntersTheStateChoice) {
  const TemplateModel* markov = &StickyModel();
  TrainingOptions o = TestOptions();
  o.transition = Transition::kNone;
  auto none = TemplateModel::Train(StickyClips(), o);
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_EQ(none->transition_weight(), 0.0);
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(markov->angle(0).states[0].input_model.dims());
  // Without a known previous state, or with weight 0, the previous state does not matter.
  for (int prev = -1; prev < kNumStates; ++prev) {
    EXPECT_EQ(none->StatePosterior(0, prev, u), none->StatePosterior(0, -1, u));
  }
  // Evidence = log p(u | s) + log(P(s | s_prev) / prior_s) for weight 1.
  const auto ll = markov->StateLogLikelihoods(0, u);
  const auto ev = markov->StateEvidence(0, 2, u);
  const AngleModel& am = markov->angle(0);
  for (int s = 0; s < kNumStates; ++s) {
    EXPECT_NEAR(ev[s], ll[s] + std::log(am.transition[2][s] / am.state_prior[s]), 1e-12);
  }
  // Synthesis follows the chain: with the term, consecutive templates of an angle share
  // their state more often than without it.
  // The stationary chain keeps its state ~70 % of the time, independent draws ~46 %.
  EXPECT_GT(SelfTransitionFraction(*markov), SelfTransitionFraction(*none) + 0.1);
}

TEST(TemplateModelTest, TransitionWeightSelectionIsHeldOutAndRecorded) {
  TrainingOptions o = TestOptions();
  o.transition = Choice<Transition>::Select();
  auto m = TemplateModel::Train(KnownClips(StickyProcess(), 3, 60.0, 41), o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const TransitionSelection& sel = m->transition_selection();
  ASSERT_EQ(sel.heldout_balanced_accuracy.size(), kTransitionWeights.size());
  double best = -1, best_w = -1;
  for (const auto& [w, score] : sel.heldout_balanced_accuracy) {
    EXPECT_GE(score, 0.0);
    EXPECT_LE(score, 1.0);
    if (score > best) {
      best = score;
      best_w = w;
    }
  }
  EXPECT_EQ(sel.weight, best_w);
  // On a sticky chain the previous state is evidence: some weight > 0 beats none.
  EXPECT_GT(sel.weight, 0.0);
  EXPECT_GT(best, sel.heldout_balanced_accuracy[0].second);
  auto loaded = TemplateModel::FromJson(m->ToJson(), "t.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->transition_weight(), sel.weight);
  EXPECT_EQ(loaded->transition_selection().heldout_balanced_accuracy,
            sel.heldout_balanced_accuracy);
  EXPECT_EQ(loaded->ToJson(), m->ToJson());
}

TEST(TemplateModelTest, ThresholdScopeSelectionIsHeldOutAndRecorded) {
  const auto clips = KnownClips(StickyProcess(), 3, 60.0, 43);
  TrainingOptions o = TestOptions();
  o.threshold_scope = ThresholdScope::kAngle;
  o.thresholds = ThresholdMethod::kStableFit;
  auto per_angle = TemplateModel::Train(clips, o);
  ASSERT_TRUE(per_angle.ok()) << per_angle.status().ToString();
  EXPECT_EQ(per_angle->selected_threshold_scope(), ThresholdScope::kAngle);
  EXPECT_TRUE(per_angle->threshold_scope_scores().empty());
  o.threshold_scope = Choice<ThresholdScope>::Select();
  o.transition = Choice<Transition>::Select();
  auto m = TemplateModel::Train(clips, o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->threshold_scope_scores().size(), 2u);
  const auto& sc = m->threshold_scope_scores();
  EXPECT_EQ(sc[0].first, ThresholdScope::kPooled);
  EXPECT_EQ(sc[1].first, ThresholdScope::kAngle);
  EXPECT_EQ(m->selected_threshold_scope(),
            sc[1].second > sc[0].second ? ThresholdScope::kAngle : ThresholdScope::kPooled);
  EXPECT_TRUE(m->options().threshold_scope.is_select());
  // Each scope's score is its best transition weight's held-out balanced accuracy.
  double best = -1;
  for (const auto& [w, ba] : m->transition_selection().heldout_balanced_accuracy) {
    best = std::max(best, ba);
  }
  EXPECT_EQ(best, std::max(sc[0].second, sc[1].second));
  if (m->selected_threshold_scope() == ThresholdScope::kPooled) {
    for (int a = 1; a < kNumAngles; ++a) {
      EXPECT_EQ(m->angle_thresholds()[a].slow_medium_hz, m->thresholds().slow_medium_hz);
    }
  }
  auto loaded = TemplateModel::FromJson(m->ToJson(), "t.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->selected_threshold_scope(), m->selected_threshold_scope());
  EXPECT_EQ(loaded->ToJson(), m->ToJson());
  for (int a = 0; a < kNumAngles; ++a) {
    EXPECT_EQ(loaded->angle_thresholds()[a].medium_fast_hz,
              m->angle_thresholds()[a].medium_fast_hz);
  }
  EXPECT_FALSE(ParseChoice<ThresholdScope>("both").ok());
}

TEST(TemplateModelTest, PerAngleThresholdsDefineEachAngleStates) {
  TrainingOptions o = TestOptions();
  o.thresholds = ThresholdMethod::kStableFit;
  o.threshold_scope = ThresholdScope::kAngle;
  auto m = TemplateModel::Train(StickyClips(), o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  // Every training event's state is its frequency under its own angle's thresholds.
  const ClipEvents ce = ExtractEvents(StickyClips()[0], m->inputs(), m->shape(),
                                      m->options().segmentation, m->angle_thresholds());
  const auto& tl = ce.templates;
  int checked = 0;
  for (int a = 0; a < kNumAngles; ++a) {
    for (size_t i = 1; i < tl[a].size(); ++i) {
      if (tl[a][i].boundary) continue;
      const double f = motion::TemplateFrequencyHz(tl[a][i], m->shape());
      for (const ChangeEvent& e : ce.events) {
        if (e.angle == a && e.time_s == tl[a][i].start_s) {
          EXPECT_EQ(e.state, motion::StateOf(f, m->angle_thresholds()[a]));
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(TemplateModelTest, MostLikelyStateIsTheBalancedAccuracyDecision) {
  const TemplateModel& m = StickyModel();
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(m.angle(1).states[0].input_model.dims());
  const auto post = m.StatePosterior(1, 0, u);
  const auto pooled = m.PooledStatePrior();
  int best = 0;
  for (int s = 1; s < kNumStates; ++s) {
    if (post[s] / pooled[s] > post[best] / pooled[best]) best = s;
  }
  EXPECT_EQ(static_cast<int>(m.MostLikelyState(1, 0, u)), best);
  const auto d = m.DecisionScores(1, 0, u);
  for (int s = 0; s < kNumStates; ++s) {
    EXPECT_NEAR(d[s] - d[0], std::log(post[s] / pooled[s]) - std::log(post[0] / pooled[0]), 1e-9);
  }
}

TEST(TemplateModelTest, VersionTwoFilesLoadWithoutTransitions) {
  // A version-2 file has no transition fields; the extra ones of versions 3 and 4 are not
  // read.
  std::string v2 = Replace(SharedModel().ToJson(), "\"version\": 4", "\"version\": 2");
  auto m = TemplateModel::FromJson(v2, "old.json");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(m->options().transition.is(Transition::kNone));
  EXPECT_EQ(m->transition_weight(), 0.0);
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(m->angle(1).states[0].input_model.dims());
  EXPECT_EQ(m->StatePosterior(1, 0, u), m->StatePosterior(1, -1, u));
}

// A process whose state the previous state predicts (sticky chain): the logistic selector
// must learn it from the previous-state one-hot.
TrainingOptions LogisticOptionsForTest() {
  TrainingOptions o = TestOptions();
  o.state_selector = StateSelectorKind::kLogistic;
  return o;
}

const TemplateModel& LogisticModel() {
  static const TemplateModel* m = [] {
    auto r = TemplateModel::Train(StickyClips(), LogisticOptionsForTest());
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return new TemplateModel(std::move(r).value());
  }();
  return *m;
}

TEST(TemplateModelTest, LogisticSelectorDecidesAndSamplesFromItsPosterior) {
  const TemplateModel& m = LogisticModel();
  EXPECT_EQ(m.selected_state_selector(), StateSelectorKind::kLogistic);
  ASSERT_NE(m.logistic_selector(), nullptr);
  EXPECT_TRUE(m.state_selector_selection().heldout_balanced_accuracy.empty());
  const int u_dims = m.angle(0).states[0].input_model.dims();
  EXPECT_EQ(m.logistic_selector()->dims(), u_dims + 6);
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(u_dims);
  const auto pooled = m.PooledStatePrior();
  for (int prev = -1; prev < kNumStates; ++prev) {
    const Eigen::VectorXd lp = m.logistic_selector()->LogPosterior(SelectorFeatures(1, prev, u));
    const auto d = m.DecisionScores(1, prev, u);
    const auto post = m.StatePosterior(1, prev, u);
    double z = 0;
    for (int s = 0; s < kNumStates; ++s) z += std::exp(lp[s]) * pooled[s];
    for (int s = 0; s < kNumStates; ++s) {
      EXPECT_DOUBLE_EQ(d[s], lp[s]);
      EXPECT_NEAR(post[s], std::exp(lp[s]) * pooled[s] / z, 1e-12);
    }
  }
  // The sticky chain: the previous state raises the score of the same next state.
  for (int s = 0; s < kNumStates; ++s) {
    const int other = (s + 1) % kNumStates;
    EXPECT_GT(m.DecisionScores(0, s, u)[s] - m.DecisionScores(0, other, u)[s], 0.3) << s;
  }
  // Synthesis follows the chain through the previous-state input: the stationary chain
  // keeps its state ~70 % of the time, independent draws ~46 %.
  EXPECT_GT(SelfTransitionFraction(m), 0.58);
}

TEST(TemplateModelTest, LogisticSelectorSurvivesSaveLoadAndThreads) {
  const TemplateModel& m = LogisticModel();
  auto loaded = TemplateModel::FromJson(m.ToJson(), "t.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->ToJson(), m.ToJson());
  ASSERT_NE(loaded->logistic_selector(), nullptr);
  TrainingOptions o = LogisticOptionsForTest();
  o.threads = 2;
  auto two = TemplateModel::Train(StickyClips(), o);
  ASSERT_TRUE(two.ok()) << two.status().ToString();
  EXPECT_EQ(two->ToJson(), m.ToJson());
  const auto track = SyntheticFeatures(6000, 3);
  SynthesisOptions so;
  so.seed = 9;
  auto c1 = m.Synthesize(track, so);
  auto c2 = loaded->Synthesize(track, so);
  auto c3 = two->Synthesize(track, so);
  ASSERT_TRUE(c1.ok() && c2.ok() && c3.ok());
  const std::string t1 = *motion::FormatMotion(*c1, "csv");
  EXPECT_EQ(t1, *motion::FormatMotion(*c2, "csv"));
  EXPECT_EQ(t1, *motion::FormatMotion(*c3, "csv"));
  // The gmm selector gives another curve from the same seed (the selector is used).
  auto g = StickyModel().Synthesize(track, so);
  ASSERT_TRUE(g.ok());
  EXPECT_NE(t1, *motion::FormatMotion(*g, "csv"));
  // A selected logistic selector without its parameters is a damaged file.
  const std::string text = m.ToJson();
  const size_t at = text.find("\"feature_mean\"");
  ASSERT_NE(at, std::string::npos);
  EXPECT_FALSE(
      TemplateModel::FromJson(Replace(text, "\"feature_mean\"", "\"feature_means\""), "bad.json")
          .ok());
}

TEST(TemplateModelTest, StateSelectorSelectionIsHeldOutAndRecorded) {
  TrainingOptions o = TestOptions();
  o.state_selector = Choice<StateSelectorKind>::Select();
  o.transition = Choice<Transition>::Select();
  auto m = TemplateModel::Train(KnownClips(StickyProcess(), 3, 60.0, 41), o);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const auto& sc = m->state_selector_selection().heldout_balanced_accuracy;
  ASSERT_EQ(sc.size(), 2u);
  EXPECT_EQ(sc[0].first, StateSelectorKind::kGmm);
  EXPECT_EQ(sc[1].first, StateSelectorKind::kLogistic);
  // The gmm candidate's score is its best transition weight's.
  double best = -1;
  for (const auto& [w, ba] : m->transition_selection().heldout_balanced_accuracy) {
    best = std::max(best, ba);
  }
  EXPECT_EQ(sc[0].second, best);
  EXPECT_GT(sc[1].second, 0.4);  // the previous state is evidence: better than chance
  EXPECT_EQ(m->selected_state_selector(),
            sc[1].second > sc[0].second ? StateSelectorKind::kLogistic : StateSelectorKind::kGmm);
  EXPECT_EQ(m->logistic_selector() != nullptr,
            m->selected_state_selector() == StateSelectorKind::kLogistic);
  auto loaded = TemplateModel::FromJson(m->ToJson(), "t.json");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->state_selector_selection().heldout_balanced_accuracy, sc);
  EXPECT_EQ(loaded->ToJson(), m->ToJson());
  EXPECT_FALSE(ParseChoice<StateSelectorKind>("svm").ok());
  o.state_selector = StateSelectorKind::kLogistic;
  o.logistic_l2 = 0;
  EXPECT_FALSE(ValidateTrainingOptions(o).ok());
}

TEST(TemplateModelTest, VersionThreeFilesLoadAsTheGmmSelector) {
  // A version-3 file has no state selector; it loads as the gmm selector it was, even when the
  // text carries version-4 fields (which are then not read).
  const std::string v4 = StickyModel().ToJson();
  std::string v3 = Replace(v4, "\"version\": 4", "\"version\": 3");
  v3 = Replace(v3, "\"state_selector\": \"gmm\",", "");
  auto m = TemplateModel::FromJson(v3, "old.json");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_TRUE(m->options().state_selector.is(StateSelectorKind::kGmm));
  EXPECT_EQ(m->selected_state_selector(), StateSelectorKind::kGmm);
  EXPECT_EQ(m->logistic_selector(), nullptr);
  EXPECT_EQ(m->transition_weight(), StickyModel().transition_weight());
  const Eigen::VectorXd u = Eigen::VectorXd::Zero(m->angle(1).states[0].input_model.dims());
  EXPECT_EQ(m->StatePosterior(1, 0, u), StickyModel().StatePosterior(1, 0, u));
  // Saved again, it is a version-4 file equal to the original.
  EXPECT_EQ(m->ToJson(), v4);
  EXPECT_FALSE(
      TemplateModel::FromJson(Replace(v4, "\"version\": 4", "\"version\": 5"), "new.json").ok());
}

}  // namespace
}  // namespace headwarp::model
