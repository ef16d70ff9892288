#include "synth/baseline/framewise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <tuple>

#include "core/log.h"
#include "synth/baseline/framewise_train.h"
#include "tests/common/test_support.h"

namespace headwarp::baseline {
namespace {

// Speech-like features: 0.4 s syllable bursts (voiced, rising then falling F0) with pauses,
// and head motion that nods with loudness and sways slowly.
TrainingClip SyntheticClip(int frames, double phase) {
  TrainingClip clip;
  clip.name = "synthetic" + std::to_string(phase);
  features::FeatureTrack& tr = clip.track;
  clip.motion.rate_hz = 100.0;
  for (int i = 0; i < frames; ++i) {
    const double t = i / 100.0;
    const double env = std::max(0.0, std::sin(2 * kPi * 1.3 * t + phase));
    const bool voiced = env > 0.2;
    tr.f0_hz.push_back(voiced ? 120.0 + 40.0 * std::sin(2 * kPi * 0.7 * t) : 0.0);
    tr.loudness.push_back(0.05 + env);
    tr.loudness_smooth.push_back(0.05 + env);
    clip.motion.r.push_back(Vec3(0.05 * env + 0.02 * std::sin(2 * kPi * 0.3 * t),
                                 0.12 * std::sin(2 * kPi * 0.25 * t + phase),
                                 0.03 * std::sin(2 * kPi * 0.6 * t)));
  }
  return clip;
}

FramewiseTrainOptions FastOptions(FramewiseVariant variant) {
  FramewiseTrainOptions o;
  o.variant = variant;
  o.candidate_components = {1, 2, 3};
  o.fit.max_iterations = 60;
  o.fit.restarts = 1;
  return o;
}

const FramewiseModel& JointModel() {
  static const FramewiseModel* m = [] {
    ScopedLogCapture quiet;
    auto r = TrainFramewise({SyntheticClip(1500, 0.0), SyntheticClip(1200, 1.0)},
                            FastOptions(FramewiseVariant::kJoint));
    HW_CHECK(r.ok()) << r.status().ToString();
    return new FramewiseModel(std::move(r).value());
  }();
  return *m;
}

const FramewiseModel& LeModel() {
  static const FramewiseModel* m = [] {
    ScopedLogCapture quiet;
    auto r = TrainFramewise({SyntheticClip(1500, 0.0), SyntheticClip(1200, 1.0)},
                            FastOptions(FramewiseVariant::kLe2012));
    HW_CHECK(r.ok()) << r.status().ToString();
    return new FramewiseModel(std::move(r).value());
  }();
  return *m;
}

TEST(FramewiseTrainTest, RecordsSelectionAndLimits) {
  const FramewiseModel& m = JointModel();
  ASSERT_EQ(m.voiced_terms.size(), 1u);
  ASSERT_EQ(m.unvoiced_terms.size(), 1u);
  const FramewiseTerm& t = m.voiced_terms[0];
  EXPECT_EQ(t.gmm.dims(), 7);
  EXPECT_EQ(t.candidates.size(), t.heldout_mean_loglik.size());
  ASSERT_FALSE(t.candidates.empty());
  // The chosen count is the candidate with the best held-out score.
  size_t best = 0;
  for (size_t i = 0; i < t.candidates.size(); ++i) {
    if (t.heldout_mean_loglik[i] > t.heldout_mean_loglik[best]) best = i;
  }
  EXPECT_EQ(t.gmm.num_components(), t.candidates[best]);
  EXPECT_GT(t.train_frames, 3 * t.heldout_frames);
  // Yaw spans about +-0.12 rad around the clip mean; limits are that widened by 10 %.
  EXPECT_LT(m.lower_rad[1], -0.11);
  EXPECT_GT(m.upper_rad[1], 0.11);
  EXPECT_GT(m.lower_rad[1], -0.16);
  const FramewiseModel& le = LeModel();
  ASSERT_EQ(le.voiced_terms.size(), 5u);
  EXPECT_DOUBLE_EQ(le.voiced_terms[3].weight, 1.0 / 8.0);
  EXPECT_DOUBLE_EQ(le.voiced_terms[4].weight, 1.0 / 16.0);
  EXPECT_EQ(le.voiced_terms[0].gmm.dims(), 3);
}

TEST(FramewiseTrainTest, RefitOptionsKeepTheStructureWithoutSelection) {
  ScopedLogCapture quiet;
  const FramewiseModel& le = LeModel();
  const FramewiseTrainOptions o = RefitOptions(le);
  EXPECT_EQ(o.variant, FramewiseVariant::kLe2012);
  ASSERT_EQ(o.fixed_voiced_components.size(), 5u);
  ASSERT_EQ(o.fixed_unvoiced_components.size(), 5u);
  // Refit on one clip only: the same component counts, no selection record.
  auto refit = TrainFramewise({SyntheticClip(900, 2.0)}, o);
  ASSERT_TRUE(refit.ok()) << refit.status().ToString();
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(refit->voiced_terms[i].gmm.num_components(), le.voiced_terms[i].gmm.num_components());
    EXPECT_EQ(refit->unvoiced_terms[i].gmm.num_components(),
              le.unvoiced_terms[i].gmm.num_components());
    EXPECT_TRUE(refit->voiced_terms[i].candidates.empty());
  }
  // A fixed count that differs from every candidate is used as given.
  FramewiseTrainOptions four = FastOptions(FramewiseVariant::kJoint);
  four.fixed_voiced_components = {4};
  auto m4 = TrainFramewise({SyntheticClip(900, 2.0)}, four);
  ASSERT_TRUE(m4.ok()) << m4.status().ToString();
  EXPECT_EQ(m4->voiced_terms[0].gmm.num_components(), 4);
  EXPECT_FALSE(m4->unvoiced_terms[0].candidates.empty());  // selected as before
  // The list must match the variant's GMMs.
  four.fixed_voiced_components = {4, 4};
  const auto bad = TrainFramewise({SyntheticClip(900, 2.0)}, four);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("2 fixed component counts for 1 GMMs"), std::string::npos)
      << bad.status().ToString();
}

void ExpectGradientMatchesFiniteDifferences(const FramewiseModel& m, bool voiced) {
  FrameObjective obj(m, voiced);
  const Vec3 r1(0.01, -0.03, 0.005), r2(0.008, -0.031, 0.004);
  for (const std::array<double, 2>& f :
       {std::array<double, 2>{0.3, 1.1}, std::array<double, 2>{-1.2, -0.4}}) {
    obj.SetFrame(r1, r2, f);
    for (const Vec3& r :
         {Vec3(0.02, -0.02, 0.0), Vec3(0.012, -0.029, 0.006), Vec3(-0.05, 0.08, 0.02)}) {
      Vec3 g;
      const double j = obj(r, &g);
      ASSERT_TRUE(std::isfinite(j));
      for (int i = 0; i < 3; ++i) {
        const double h = 1e-7;
        Vec3 rp = r, rm = r;
        rp[i] += h;
        rm[i] -= h;
        const double fd = (obj(rp, nullptr) - obj(rm, nullptr)) / (2 * h);
        EXPECT_NEAR(g[i], fd, 1e-5 * std::max(1.0, std::abs(fd)))
            << "voiced " << voiced << " dim " << i << " at " << r.transpose();
      }
      // Hessian against central differences of the analytic gradient.
      Vec3 g2;
      Mat3 h;
      EXPECT_DOUBLE_EQ(obj.Evaluate(r, &g2, &h), j);
      EXPECT_EQ(g2, g);
      for (int i = 0; i < 3; ++i) {
        const double step = 1e-7;
        Vec3 rp = r, rm = r, gp, gm;
        rp[i] += step;
        rm[i] -= step;
        obj(rp, &gp);
        obj(rm, &gm);
        const Vec3 fd = (gp - gm) / (2 * step);
        for (int k = 0; k < 3; ++k) {
          EXPECT_NEAR(h(k, i), fd[k], 1e-4 * std::max(1.0, std::abs(fd[k])))
              << "voiced " << voiced << " H(" << k << "," << i << ") at " << r.transpose();
        }
      }
    }
  }
}

TEST(FrameObjectiveTest, AnalyticGradientMatchesFiniteDifferences) {
  ExpectGradientMatchesFiniteDifferences(JointModel(), true);
  ExpectGradientMatchesFiniteDifferences(JointModel(), false);
  ExpectGradientMatchesFiniteDifferences(LeModel(), true);
  ExpectGradientMatchesFiniteDifferences(LeModel(), false);
}

TEST(FrameObjectiveTest, SynthesisReachesALocalMaximum) {
  // After Synthesize, each voiced frame's pose is a constrained stationary point: a small
  // step in any direction inside the box does not lower the objective.
  const FramewiseModel& m = JointModel();
  const TrainingClip clip = SyntheticClip(300, 0.5);
  FramewiseSynthStats stats;
  auto curve = m.Synthesize(clip.track, {}, &stats);
  ASSERT_TRUE(curve.ok()) << curve.status().ToString();
  auto af = MakeAcousticFrames(clip.track, m.features, "t");
  ASSERT_TRUE(af.ok());
  FrameObjective obj(m, true);
  int checked = 0;
  for (int t = 2; t < 300; t += 7) {
    if (!af->voiced[static_cast<size_t>(t)]) continue;
    obj.SetFrame(curve->r[t - 1], curve->r[t - 2], af->f[static_cast<size_t>(t)]);
    const Vec3 r = curve->r[t];
    const double j = obj(r, nullptr);
    for (int i = 0; i < 3; ++i) {
      for (double s : {-1e-4, 1e-4}) {
        Vec3 q = r;
        q[i] = std::clamp(q[i] + s, m.lower_rad[i], m.upper_rad[i]);
        EXPECT_GE(obj(q, nullptr), j - 1e-6)
            << "frame " << t << " dim " << i << " step " << s << " r " << r.transpose() << " r1 "
            << curve->r[t - 1].transpose();
        if (obj(q, nullptr) < j - 1e-6) {
          const BoxResult<3> res =
              MinimizeBoxNewton<3>(obj, curve->r[t - 1], m.lower_rad, m.upper_rad);
          ADD_FAILURE() << "rerun: x " << res.x.transpose() << " f " << res.value << " it "
                        << res.iterations << " ev " << res.evaluations << " conv " << res.converged
                        << " g " << res.gradient.transpose();
        }
      }
    }
    ++checked;
  }
  EXPECT_GT(checked, 10);
  EXPECT_EQ(stats.frames, 300);
  EXPECT_GT(stats.optimiser_iterations, 0);
}

features::FeatureTrack TrackFrom(std::vector<double> f0, std::vector<double> loud) {
  features::FeatureTrack t;
  t.f0_hz = std::move(f0);
  t.loudness_smooth = loud;
  t.loudness = std::move(loud);
  return t;
}

void ExpectFiniteDeterministicFullLength(const FramewiseModel& m,
                                         const features::FeatureTrack& track) {
  ScopedLogCapture quiet;
  auto a = m.Synthesize(track);
  auto b = m.Synthesize(track);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(a->size(), track.size());
  EXPECT_TRUE(ValidateCurve(*a, "framewise").ok());
  EXPECT_EQ(0, std::memcmp(a->r.data(), b->r.data(), sizeof(Vec3) * a->r.size()));
  for (const Vec3& r : a->r) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_GE(r[i], m.lower_rad[i]);
      EXPECT_LE(r[i], m.upper_rad[i]);
    }
  }
}

TEST(FramewiseSynthTest, SilenceNoiseAndClippedFeaturesGiveFiniteDeterministicCurves) {
  const int n = 800;
  // Silence: unvoiced, loudness 0 everywhere.
  const features::FeatureTrack silence =
      TrackFrom(std::vector<double>(n, 0.0), std::vector<double>(n, 0.0));
  // Noise: random loudness, scattered spurious voicing with wild F0.
  std::vector<double> f0(n), loud(n);
  uint64_t s = 12345;
  for (int i = 0; i < n; ++i) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    const double u = static_cast<double>(s >> 11) * 0x1.0p-53;
    loud[i] = 2.0 * u;
    f0[i] = u > 0.9 ? 60.0 + 4000.0 * (u - 0.9) : 0.0;
  }
  const features::FeatureTrack noise = TrackFrom(f0, loud);
  // Clipped speech: loudness saturated at a constant ceiling while voiced.
  std::vector<double> cf0(n), cl(n);
  for (int i = 0; i < n; ++i) {
    const bool v = (i / 40) % 2 == 0;
    cf0[i] = v ? 110.0 + i % 30 : 0.0;
    cl[i] = v ? 9.5 : 0.3;
  }
  const features::FeatureTrack clipped = TrackFrom(cf0, cl);
  for (const FramewiseModel* m : {&JointModel(), &LeModel()}) {
    ExpectFiniteDeterministicFullLength(*m, silence);
    ExpectFiniteDeterministicFullLength(*m, noise);
    ExpectFiniteDeterministicFullLength(*m, clipped);
  }
  // Hold: unvoiced frames repeat the previous pose exactly.
  FramewiseSynthOptions hold;
  hold.force_hold_unvoiced = true;
  auto c = JointModel().Synthesize(clipped, hold);
  ASSERT_TRUE(c.ok());
  for (int i = 1; i < n; ++i) {
    if (cf0[static_cast<size_t>(i)] == 0.0) {
      EXPECT_EQ(c->r[i], c->r[i - 1]) << i;
    }
  }
  // Empty input: empty curve.
  auto e = JointModel().Synthesize(features::FeatureTrack{});
  ASSERT_TRUE(e.ok());
  EXPECT_TRUE(e->empty());
}

TEST(FramewiseSynthTest, RejectsBadTracks) {
  features::FeatureTrack t = TrackFrom({100, 0, 110}, {1, 2});
  EXPECT_FALSE(JointModel().Synthesize(t).ok());
  t = TrackFrom({100, NAN, 110}, {1, 2, 3});
  EXPECT_FALSE(JointModel().Synthesize(t).ok());
  t = TrackFrom({100, 0, 110}, {1, 2, 3});
  t.rate_hz = 50;
  EXPECT_FALSE(JointModel().Synthesize(t).ok());
}

TEST(FramewiseIoTest, SavedAndLoadedModelGivesTheSameCurve) {
  testing::TempDir dir;
  const TrainingClip clip = SyntheticClip(600, 2.0);
  for (const FramewiseModel* m : {&JointModel(), &LeModel()}) {
    ASSERT_TRUE(m->Save(dir / "m.json").ok());
    auto loaded = FramewiseModel::Load(dir / "m.json");
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    const std::string a_json = m->ToJson(), b_json = loaded->ToJson();
    size_t at = 0;
    while (at < a_json.size() && at < b_json.size() && a_json[at] == b_json[at]) ++at;
    EXPECT_EQ(a_json.size(), b_json.size());
    EXPECT_EQ(at, a_json.size()) << "first difference: ..."
                                 << a_json.substr(at > 80 ? at - 80 : 0, 260) << "\nvs\n"
                                 << b_json.substr(at > 80 ? at - 80 : 0, 260);
    auto a = m->Synthesize(clip.track);
    auto b = loaded->Synthesize(clip.track);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->size(), b->size());
    EXPECT_EQ(0, std::memcmp(a->r.data(), b->r.data(), sizeof(Vec3) * a->r.size()));
  }
}

TEST(FramewiseIoTest, CommittedModelsLoadAndSynthesiseDeterministically) {
  // models/framewise.json (the paper's joint GMM) and models/le2012.json, as shipped.
  const TrainingClip clip = SyntheticClip(1000, 0.5);
  for (const auto& [file, variant, terms] :
       {std::tuple{"framewise.json", FramewiseVariant::kJoint, size_t{1}},
        std::tuple{"le2012.json", FramewiseVariant::kLe2012, size_t{5}}}) {
    auto m = FramewiseModel::Load(testing::SourceDir() / "models" / file);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_EQ(m->variant, variant) << file;
    EXPECT_EQ(m->voiced_terms.size(), terms) << file;
    EXPECT_EQ(m->provenance.items.size(), 11u) << file;  // models/corpus_shared.json
    for (const FramewiseTerm& t : m->voiced_terms) {
      // The component count is the held-out choice recorded with it.
      ASSERT_FALSE(t.candidates.empty()) << file << " " << t.name;
      size_t best = 0;
      for (size_t i = 0; i < t.candidates.size(); ++i) {
        if (t.heldout_mean_loglik[i] > t.heldout_mean_loglik[best]) best = i;
      }
      EXPECT_EQ(t.gmm.num_components(), t.candidates[best]) << file << " " << t.name;
    }
    ExpectFiniteDeterministicFullLength(*m, clip.track);
  }
}

TEST(FramewiseIoTest, LoadRejectsBrokenFiles) {
  const std::string good = JointModel().ToJson();
  auto expect_error = [](const std::string& text, const std::string& needle) {
    auto r = FramewiseModel::FromJson(text, "m.json");
    ASSERT_FALSE(r.ok()) << needle;
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().ToString();
    EXPECT_NE(r.status().message().find("m.json"), std::string::npos);
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t p = s.find(from);
    HW_CHECK(p != std::string::npos) << from;
    return s.replace(p, from.size(), to);
  };
  expect_error("{not json", "not valid JSON");
  expect_error(replace("\"version\": 2", "\"version\": 7"), "version 7");
  expect_error(replace("\"rate_hz\"", "\"rate_hz_typo\""), "rate_hz_typo");
  expect_error(replace("\"variant\": \"joint\"", "\"variant\": \"other\""), "other");
  // A mixture weight that is not a number (the first "weight" is the first component's).
  std::string text_weight = good;
  const size_t w = text_weight.find("\"weight\": ") + 10;
  text_weight.replace(w, text_weight.find_first_of(",\n", w) - w, "\"x\"");
  expect_error(text_weight, "components[0].weight is not a number");
  // A covariance that is not positive definite: a huge off-diagonal entry.
  const size_t cov = good.find("\"covariance\"");
  ASSERT_NE(cov, std::string::npos);
  std::string bad = good;
  const size_t first_row = bad.find("[", bad.find("[", cov) + 1);
  const size_t comma = bad.find(",", first_row);
  bad.replace(comma + 1, bad.find(",", comma + 1) - comma - 1, "1e6");
  EXPECT_FALSE(FramewiseModel::FromJson(bad, "m.json").ok());
}

}  // namespace
}  // namespace headwarp::baseline

namespace headwarp::baseline {
namespace {

// The joint baseline on two synthetic clips, with or without global variance.
std::vector<TrainingClip> GvClips() { return {SyntheticClip(1500, 0.0), SyntheticClip(1200, 1.0)}; }
Result<FramewiseModel> TrainGv(bool global_variance) {
  FramewiseTrainOptions o = FastOptions(FramewiseVariant::kJoint);
  o.global_variance = global_variance;
  return TrainFramewise(GvClips(), o);
}

// The statistics the GV targets are made of, against values worked out by hand.
TEST(FramewiseGvTest, MediansOfDeltasAndTemplateAmplitudes) {
  EXPECT_EQ(Median({}), 0.0);
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_EQ(MedianAbsDelta({0.0, 1.0, 3.0, 2.0, 2.5}), 1.0);  // |deltas| 1, 2, 1, 0.5
  // A triangle wave of nine swings, +2, -4, +2, -4, ... degrees (1 s each at 100 Hz): one
  // template per swing; without the first and last (boundary, both 2 degrees) four of 4 and
  // three of 2 degrees remain, median 4.
  std::vector<double> x;
  double v = 0;
  for (int k = 0; k < 9; ++k) {
    const double swing = DegToRad(k % 2 == 0 ? 2.0 : 4.0) * (k % 2 == 0 ? 1 : -1);
    for (int i = 0; i < 100; ++i) x.push_back(v += swing / 100);
  }
  EXPECT_NEAR(RadToDeg(MedianTemplateAmplitude(x, 100.0)), 4.0, 1e-9);
  RotationCurve c;
  for (double e : x) c.r.emplace_back(e, 2 * e, 0.0);
  const GvStatistics g = MeasureGvStatistics({c, c});
  EXPECT_NEAR(RadToDeg(g.amplitude_rad[0]), 4.0, 1e-9);
  EXPECT_NEAR(RadToDeg(g.amplitude_rad[1]), 8.0, 1e-9);
  EXPECT_EQ(g.amplitude_rad[2], 0.0) << "no template in a still angle";
  EXPECT_NEAR(g.abs_delta_rad[0], MedianAbsDelta(x), 1e-15);
  EXPECT_EQ(g.abs_delta_rad[2], 0.0);
  // Frame speeds |r_{t+1} - r_t| are sqrt(5) |delta| here: 499 deltas of 0.02 degrees (the
  // rising swings) and 400 of 0.04 (the falling ones), so p50 (h = 449) is 0.02 and p95
  // (h = 853.1) 0.04 degrees: ratio 2.
  EXPECT_NEAR(g.speed_p95_over_p50, 2.0, 1e-9);
  EXPECT_NEAR(RadToDeg(g.speed_p50_rad), std::sqrt(5.0) * 0.02, 1e-12);
  // Pooled templates: 2, 2, 2, 4, 4, 4, 4 (pitch) and 4, 4, 4, 8, 8, 8, 8 degrees (yaw), the
  // middle two of the fourteen both 4 degrees.
  EXPECT_NEAR(RadToDeg(g.amplitude_pooled_rad), 4.0, 1e-9);
  const GvStatistics still =
      MeasureGvStatistics({RotationCurve{100.0, std::vector<Vec3>(50, Vec3::Zero())}});
  EXPECT_EQ(still.speed_p95_over_p50, 0.0) << "no speed, no ratio";
}

TEST(FramewiseGvTest, QuantilesAndFrameSpeedsByHand) {
  EXPECT_EQ(Quantile({}, 0.95), 0.0);
  EXPECT_EQ(Quantile({5.0}, 0.3), 5.0);
  EXPECT_EQ(Quantile({4.0, 1.0, 3.0, 2.0}, 0.0), 1.0);
  EXPECT_EQ(Quantile({4.0, 1.0, 3.0, 2.0}, 1.0), 4.0);
  EXPECT_NEAR(Quantile({4.0, 1.0, 3.0, 2.0}, 0.95), 3.85, 1e-12);  // h = 2.85
  EXPECT_NEAR(Quantile({10.0, 0.0}, 0.25), 2.5, 1e-12);
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), Quantile({4.0, 1.0, 3.0, 2.0}, 0.5));
  const std::vector<double> sp =
      FrameSpeeds({std::vector<double>{0.0, 3.0, 3.0}, std::vector<double>{0.0, 4.0, 4.0},
                   std::vector<double>{0.0, 0.0, -2.0}});
  ASSERT_EQ(sp.size(), 2u);
  EXPECT_EQ(sp[0], 5.0);
  EXPECT_EQ(sp[1], 2.0);
  EXPECT_TRUE(FrameSpeeds({std::vector<double>{1.0}, {2.0}, {3.0}}).empty());
}

// Three angles of smoothed white noise (light-tailed speed: p95 about twice the median).
std::array<std::vector<double>, 3> SmoothedNoise(size_t n, uint64_t seed) {
  std::array<std::vector<double>, 3> x;
  for (std::vector<double>& a : x) {
    a.resize(n);
    double y = 0.0;
    for (double& e : a) {
      seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
      y = 0.9 * y + 0.1 * (static_cast<double>(seed >> 11) * 0x1.0p-53 - 0.5);
      e = y;
    }
  }
  return x;
}

TEST(FramewiseGvTest, SpeedTailsAreExpandedToTheTargetRatioKeepingTheMedian) {
  // 3002 frames: 3001 speeds, so p50 and p95 fall on order statistics (h = 1500, 2850).
  const std::array<std::vector<double>, 3> noise = SmoothedNoise(3002, 99);
  const std::vector<double> s0 = FrameSpeeds(noise);
  const double s50 = Quantile(s0, 0.5), ratio0 = Quantile(s0, 0.95) / s50;
  ASSERT_LT(ratio0, 2.5) << "the input's tails are light";
  // Without drift removal the speed map is exact: median kept, p95 = R x median, the
  // exponent ln R / ln(ratio0), and every frame's speed s50 (s / s50)^q in its direction.
  std::array<std::vector<double>, 3> x = noise;
  const double q = ExpandSpeedTails(x, 3.6, 0.0, 100.0);
  EXPECT_NEAR(q, std::log(3.6) / std::log(ratio0), 1e-12);
  const std::vector<double> s1 = FrameSpeeds(x);
  EXPECT_NEAR(Quantile(s1, 0.5) / s50, 1.0, 1e-9);
  EXPECT_NEAR(Quantile(s1, 0.95) / Quantile(s1, 0.5), 3.6, 1e-9);
  for (size_t t : {size_t{0}, size_t{17}, size_t{2998}}) {
    EXPECT_NEAR(s1[t], s50 * std::pow(s0[t] / s50, q), 1e-12 * s50) << t;
    const double d0 = noise[1][t + 1] - noise[1][t], d1 = x[1][t + 1] - x[1][t];
    EXPECT_GT(d0 * d1, 0.0) << "direction kept, frame " << t;
  }
  EXPECT_EQ(x[2][0], noise[2][0]) << "summed from the first pose";
  // With drift removal (the default 2 s): still close to both targets, no jump (no frame
  // faster than the mapped fastest frame, plus the small drift correction) and no drift: over
  // each quarter of the curve its mean stays within two standard deviations of the input's,
  // where the velocities summed without the removal drift 5 to 35 standard deviations away.
  std::array<std::vector<double>, 3> y = noise;
  EXPECT_EQ(ExpandSpeedTails(y, 3.6, kGvDriftTimeConstantS, 100.0), q);
  const std::vector<double> s2 = FrameSpeeds(y);
  EXPECT_NEAR(Quantile(s2, 0.5) / s50, 1.0, 0.05);
  EXPECT_NEAR(Quantile(s2, 0.95) / Quantile(s2, 0.5), 3.6, 0.2);
  const double s_max = *std::max_element(s0.begin(), s0.end());
  EXPECT_LT(*std::max_element(s2.begin(), s2.end()), 1.05 * s50 * std::pow(s_max / s50, q));
  for (size_t a = 0; a < 3; ++a) {
    const auto mean = [](const std::vector<double>& v, size_t b, size_t e) {
      double m = 0.0;
      for (size_t t = b; t < e; ++t) m += v[t];
      return m / static_cast<double>(e - b);
    };
    const size_t n = noise[a].size();
    const double m = mean(noise[a], 0, n);
    double var = 0.0;
    for (double e : noise[a]) var += (e - m) * (e - m);
    const double sd = std::sqrt(var / static_cast<double>(n));
    for (size_t k = 0; k < 4; ++k) {
      const size_t b = k * n / 4, e = (k + 1) * n / 4;
      const double removed = std::abs(mean(y[a], b, e) - mean(noise[a], b, e));
      const double summed = std::abs(mean(x[a], b, e) - mean(noise[a], b, e));
      EXPECT_LT(removed, 2.0 * sd) << a << " " << k;
      EXPECT_LT(removed, 0.2 * summed) << a << " " << k;
    }
  }
  // The exponent stays in its range.
  std::array<std::vector<double>, 3> z = noise;
  EXPECT_EQ(ExpandSpeedTails(z, 1e6, 0.0, 100.0), kMaxGvExponent);
  // Unchanged (exponent 1, bit-identical): a still utterance, a two-frame one (one speed, no
  // spread), an empty one, and a target ratio that is not above 1.
  std::array<std::vector<double>, 3> still{std::vector<double>(500, 0.25),
                                           std::vector<double>(500, -0.1),
                                           std::vector<double>(500, 0.0)};
  const auto still0 = still;
  EXPECT_EQ(ExpandSpeedTails(still, 3.6, kGvDriftTimeConstantS, 100.0), 1.0);
  EXPECT_EQ(still, still0);
  std::array<std::vector<double>, 3> two{
      std::vector<double>{0.0, 0.1}, std::vector<double>{0.0, 0.2}, std::vector<double>{0.0, 0.0}};
  const auto two0 = two;
  EXPECT_EQ(ExpandSpeedTails(two, 3.6, kGvDriftTimeConstantS, 100.0), 1.0);
  EXPECT_EQ(two, two0);
  std::array<std::vector<double>, 3> empty;
  EXPECT_EQ(ExpandSpeedTails(empty, 3.6, kGvDriftTimeConstantS, 100.0), 1.0);
  std::array<std::vector<double>, 3> flat = noise;
  EXPECT_EQ(ExpandSpeedTails(flat, 1.0, kGvDriftTimeConstantS, 100.0), 1.0);
  EXPECT_EQ(flat, noise);
}

TEST(FramewiseGvTest, LevelScaleMakesSpeedAndAmplitudeMissTheirTargetsEqually) {
  // Smoothed noise scaled to degrees of motion (many templates above the 0.3 degree
  // hysteresis).
  std::array<std::vector<double>, 3> x = SmoothedNoise(4000, 7);
  for (std::vector<double>& a : x) {
    for (double& e : a) e *= 0.3;
  }
  const std::array<std::vector<double>, 3> x0 = x;
  const double s50 = Quantile(FrameSpeeds(x), 0.5);
  const double a50 = PooledMedianTemplateAmplitude(x, 100.0);
  ASSERT_GT(a50, DegToRad(0.5));
  // Targets 1.6x the speed and 0.9x the amplitude: k = sqrt(1.6 x 0.9) = 1.2, so the speed
  // lands at 1.2 / 1.6 = 0.75 of its target and the amplitude at 1.2 / 0.9 = 1.33 of its.
  const double k = BalanceMotionLevel(x, 1.6 * s50, 0.9 * a50, 100.0);
  EXPECT_NEAR(k, 1.2, 1e-12);
  EXPECT_NEAR(Quantile(FrameSpeeds(x), 0.5) / s50, 1.2, 1e-9);
  EXPECT_NEAR(PooledMedianTemplateAmplitude(x, 100.0) / a50, 1.2, 0.06);
  for (size_t a = 0; a < 3; ++a) {
    double m0 = 0.0, m1 = 0.0;
    for (size_t t = 0; t < x[a].size(); ++t) {
      m0 += x0[a][t];
      m1 += x[a][t];
    }
    EXPECT_NEAR(m1, m0, 1e-9) << "scaled about the mean, angle " << a;
  }
  // Clamped to its range; unchanged without speed, without templates or without targets.
  std::array<std::vector<double>, 3> y = x0;
  EXPECT_EQ(BalanceMotionLevel(y, 1e6 * s50, 1e6 * a50, 100.0), kMaxGvLevelScale);
  std::array<std::vector<double>, 3> still{
      std::vector<double>(300, 0.1), std::vector<double>(300, 0.0), std::vector<double>(300, 0.0)};
  const auto still0 = still;
  EXPECT_EQ(BalanceMotionLevel(still, s50, a50, 100.0), 1.0);
  EXPECT_EQ(still, still0);
  std::array<std::vector<double>, 3> tiny = x0;
  for (std::vector<double>& a : tiny) {
    for (double& e : a) e *= 1e-3;  // moves, but under the hysteresis: no template
  }
  const auto tiny0 = tiny;
  EXPECT_EQ(BalanceMotionLevel(tiny, s50, a50, 100.0), 1.0);
  EXPECT_EQ(tiny, tiny0);
  std::array<std::vector<double>, 3> z = x0;
  EXPECT_EQ(BalanceMotionLevel(z, 0.0, a50, 100.0), 1.0);
  EXPECT_EQ(z, x0);
}

TEST(FramewiseGvTest, MedianSpeedTemplateAmplitudeAndSpeedTailArePulledToTheTraining) {
  ScopedLogCapture quiet;
  const std::vector<TrainingClip> clips = GvClips();
  auto gv = TrainGv(true);
  ASSERT_TRUE(gv.ok()) << gv.status().ToString();
  EXPECT_EQ(gv->VariantLabel(), "joint_gv");
  EXPECT_EQ(RefitOptions(*gv).global_variance, true);
  // The targets: per angle the medians pooled over the clips' frames and templates.
  std::vector<RotationCurve> motion;
  for (const TrainingClip& c : clips) motion.push_back(c.motion);
  const GvStatistics expect = MeasureGvStatistics(motion);
  EXPECT_EQ(gv->global_variance.target_amplitude_rad, expect.amplitude_rad);
  EXPECT_EQ(gv->global_variance.target_abs_delta_rad, expect.abs_delta_rad);
  EXPECT_EQ(gv->global_variance.target_speed_p95_over_p50, expect.speed_p95_over_p50);
  EXPECT_EQ(gv->global_variance.target_speed_p50_rad, expect.speed_p50_rad);
  EXPECT_EQ(gv->global_variance.target_amplitude_pooled_p50_rad, expect.amplitude_pooled_rad);
  EXPECT_GT(expect.speed_p95_over_p50, 1.0);
  for (int ax = 0; ax < 3; ++ax) {
    std::vector<double> all;
    for (const TrainingClip& c : clips) {
      for (size_t t = 0; t + 1 < c.motion.r.size(); ++t) {
        all.push_back(std::abs(c.motion.r[t + 1][ax] - c.motion.r[t][ax]));
      }
    }
    EXPECT_EQ(gv->global_variance.target_abs_delta_rad[ax], Median(all)) << ax;
    EXPECT_GT(gv->global_variance.target_amplitude_rad[ax], 0.0) << ax;
  }
  // Same GMMs as without GV (the same fit), so the plain curve is the GV curve before stage 5.
  auto plain = TrainGv(false);
  ASSERT_TRUE(plain.ok());
  const TrainingClip test = SyntheticClip(800, 2.0);
  FramewiseSynthStats st;
  auto a = plain->Synthesize(test.track);
  auto b = gv->Synthesize(test.track, {}, &st);
  ASSERT_TRUE(a.ok() && b.ok());
  // The GV curve is the plain curve through steps a, b, a' (a with corrected amplitude
  // targets), b, c and the limits.
  const GlobalVariance& G = gv->global_variance;
  std::array<std::vector<double>, 3> plain_x, steps;
  for (int ax = 0; ax < 3; ++ax) {
    for (const Vec3& r : a->r) plain_x[static_cast<size_t>(ax)].push_back(r[ax]);
  }
  Vec3 smoothing = Vec3::Zero();
  double q = 1.0;
  const auto ab = [&](const Vec3& amp) {
    steps = plain_x;
    for (int ax = 0; ax < 3; ++ax) {
      std::vector<double>& xa = steps[static_cast<size_t>(ax)];
      const GvResult g = CompensateGlobalVariance(xa, amp[ax], G.target_abs_delta_rad[ax], 100.0);
      smoothing[ax] = g.smoothing;
      // Step a: the median speed is the training's exactly; the median template amplitude
      // is at or above its target at the chosen lambda, the upper end of the bisection
      // (below it only at the largest lambda). The 8 s curve has a few templates only, whose
      // median jumps with lambda; how close the amplitude lands is checked on white noise.
      // No template at all (amplitude 0) counts as smoother than any target.
      EXPECT_NEAR(MedianAbsDelta(xa) / G.target_abs_delta_rad[ax], 1.0, 1e-9) << ax;
      const double got = MedianTemplateAmplitude(xa, 100.0);
      if (g.smoothing < kMaxGvSmoothing) {
        if (got > 0) {
          EXPECT_GE(got, amp[ax] * (1 - 1e-9)) << ax;
        }
      } else {
        EXPECT_LT(got, amp[ax]) << ax;
      }
    }
    q = ExpandSpeedTails(steps, G.target_speed_p95_over_p50, kGvDriftTimeConstantS, 100.0);
  };
  ab(G.target_amplitude_rad);
  Vec3 corrected = G.target_amplitude_rad;
  for (int ax = 0; ax < 3; ++ax) {
    const double f =
        MedianTemplateAmplitude(steps[static_cast<size_t>(ax)], 100.0) / G.target_amplitude_rad[ax];
    EXPECT_EQ(f, st.gv_amplitude_factor[ax]) << ax;
    corrected[ax] /= f;
  }
  ab(corrected);
  EXPECT_EQ(smoothing, st.gv_smoothing);
  EXPECT_GT(smoothing.maxCoeff(), 0.0) << "the wobble makes the plain movements short";
  EXPECT_EQ(q, st.gv_tail_exponent);
  EXPECT_GT(q, 1.0) << "step a leaves lighter tails than the training's";
  const std::vector<double> sp_b = FrameSpeeds(steps);
  const double k =
      BalanceMotionLevel(steps, G.target_speed_p50_rad, G.target_amplitude_pooled_p50_rad, 100.0);
  EXPECT_EQ(k, st.gv_level_scale);
  bool clamped = false;
  for (size_t t = 0; t < b->r.size(); ++t) {
    for (int ax = 0; ax < 3; ++ax) {
      const double e = steps[static_cast<size_t>(ax)][t];
      clamped |= e <= gv->lower_rad[ax] || e >= gv->upper_rad[ax];
      ASSERT_EQ(b->r[t][ax], std::clamp(e, gv->lower_rad[ax], gv->upper_rad[ax])) << t;
    }
  }
  if (!clamped) {
    // Step c is linear, so it keeps step b's speed spread.
    const std::vector<double> sp = FrameSpeeds(steps);
    EXPECT_NEAR(Quantile(sp, 0.95) / Quantile(sp, 0.5), Quantile(sp_b, 0.95) / Quantile(sp_b, 0.5),
                1e-9);
  }
  // A very short utterance (3 and 2 frames) gives finite poses, one per frame.
  for (int frames : {3, 2}) {
    const TrainingClip tiny = SyntheticClip(frames, 0.5);
    auto t = gv->Synthesize(tiny.track);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_EQ(t->r.size(), static_cast<size_t>(frames));
    for (const Vec3& r : t->r) EXPECT_TRUE(r.allFinite());
  }
  // CompensateGlobalVariance alone: white noise (templates one or two frames long) is smoothed
  // into movements of the target amplitude at the target median speed.
  std::vector<double> noise(4000);
  uint64_t state = 12345;
  for (double& e : noise) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    e = static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  }
  const double amp = DegToRad(2.0), speed = DegToRad(0.1);
  const GvResult g = CompensateGlobalVariance(noise, amp, speed, 100.0);
  EXPECT_GT(g.smoothing, 0.5);
  EXPECT_LT(g.smoothing, kMaxGvSmoothing);
  EXPECT_NEAR(MedianAbsDelta(noise) / speed, 1.0, 1e-12);
  EXPECT_NEAR(MedianTemplateAmplitude(noise, 100.0) / amp, 1.0, 0.05);
  // The file keeps it, and a GV model saved and loaded gives the same curve.
  auto loaded = FramewiseModel::FromJson(gv->ToJson(), "gv");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_TRUE(loaded->global_variance.enabled);
  EXPECT_EQ(loaded->ToJson(), gv->ToJson());
  auto c = loaded->Synthesize(test.track);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->r, b->r);
  EXPECT_EQ(plain->ToJson().find("global_variance"), std::string::npos);
  // A tail target that is not a positive ratio is rejected, naming the field.
  std::string broken = gv->ToJson();
  const size_t key = broken.find("\"target_speed_p95_over_p50\"");
  ASSERT_NE(key, std::string::npos);
  const size_t colon = broken.find(':', key), end = broken.find_first_of(",\n}", colon);
  broken.replace(colon + 1, end - colon - 1, " -1");
  auto bad = FramewiseModel::FromJson(broken, "gv");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("target_speed_p95_over_p50"), std::string::npos);
  auto parsed = ParseVariantAndGv("le2012_gv");
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed->first, FramewiseVariant::kLe2012);
  EXPECT_TRUE(parsed->second);
  EXPECT_FALSE(ParseVariantAndGv("joint_gvx").ok());
}

TEST(FramewiseGvTest, AdaptationSetsTheSpeakersTargetsAndIsRecorded) {
  ScopedLogCapture quiet;
  auto gv = TrainGv(true);
  ASSERT_TRUE(gv.ok()) << gv.status().ToString();
  // The speaker: two clips moving with 1.5x and 2x the training motion, 25 s in all.
  std::vector<RotationCurve> sample;
  std::vector<ProvenanceItem> items;
  for (const double k : {1.5, 2.0}) {
    RotationCurve c = SyntheticClip(1250, k).motion;
    for (Vec3& r : c.r) r *= k;
    sample.push_back(c);
    items.push_back({"speaker" + std::to_string(k), "a.wav", "", "a.csv", "", 1250});
  }
  auto a = AdaptGlobalVariance(*gv, sample, items);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  // The targets: the sample's statistics, pooled over its clips.
  const GvStatistics expect = MeasureGvStatistics(sample);
  EXPECT_EQ(a->global_variance.target_amplitude_rad, expect.amplitude_rad);
  EXPECT_EQ(a->global_variance.target_abs_delta_rad, expect.abs_delta_rad);
  for (int ax = 0; ax < 3; ++ax) {
    EXPECT_GT(a->global_variance.target_abs_delta_rad[ax],
              1.4 * gv->global_variance.target_abs_delta_rad[ax]);
  }
  EXPECT_EQ(a->global_variance.trained_amplitude_rad, gv->global_variance.target_amplitude_rad);
  EXPECT_EQ(a->global_variance.trained_abs_delta_rad, gv->global_variance.target_abs_delta_rad);
  EXPECT_EQ(a->global_variance.target_speed_p95_over_p50, expect.speed_p95_over_p50);
  EXPECT_EQ(a->global_variance.target_speed_p50_rad, expect.speed_p50_rad);
  EXPECT_EQ(a->global_variance.target_amplitude_pooled_p50_rad, expect.amplitude_pooled_rad);
  EXPECT_EQ(a->global_variance.trained_speed_p50_rad, gv->global_variance.target_speed_p50_rad);
  EXPECT_EQ(a->global_variance.trained_amplitude_pooled_p50_rad,
            gv->global_variance.target_amplitude_pooled_p50_rad);
  EXPECT_EQ(a->global_variance.trained_speed_p95_over_p50,
            gv->global_variance.target_speed_p95_over_p50);
  EXPECT_NEAR(a->global_variance.adapted_seconds, 25.0, 1e-12);
  // The GMMs are kept; the synthesised curve is scaled to the new targets.
  EXPECT_EQ(a->voiced_terms.size(), gv->voiced_terms.size());
  const TrainingClip test = SyntheticClip(800, 2.0);
  FramewiseSynthStats st0, st1;
  auto c0 = gv->Synthesize(test.track, {}, &st0), c1 = a->Synthesize(test.track, {}, &st1);
  ASSERT_TRUE(c0.ok() && c1.ok());
  // (The synthetic speaker's targets take the curve to the pose limits, so compare the scale
  // the GV stage applied: it follows the median speed target.)
  EXPECT_NE(c1->r, c0->r);
  for (int ax = 0; ax < 3; ++ax) EXPECT_GT(st1.gv_scale[ax], 1.4 * st0.gv_scale[ax]) << ax;
  // Recorded, byte-identical when adapted twice, and round-trips.
  const std::string text = a->ToJson();
  EXPECT_NE(text.find("\"adaptation\""), std::string::npos);
  EXPECT_NE(text.find("\"speaker2.000000\""), std::string::npos);
  EXPECT_NE(text.find("\"trained_target_speed_p95_over_p50\""), std::string::npos);
  auto again = AdaptGlobalVariance(*gv, sample, items);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->ToJson(), text);
  auto loaded = FramewiseModel::FromJson(text, "adapted");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->ToJson(), text);
  // Adapting the adapted model keeps the training targets as the "trained" ones.
  auto twice = AdaptGlobalVariance(*a, {sample[0], sample[1]}, items);
  ASSERT_TRUE(twice.ok());
  EXPECT_EQ(twice->global_variance.trained_amplitude_rad, gv->global_variance.target_amplitude_rad);
  EXPECT_EQ(twice->global_variance.trained_speed_p95_over_p50,
            gv->global_variance.target_speed_p95_over_p50);
  // Refusals: no GV, a short sample, a sample that does not move.
  auto plain = TrainGv(false);
  ASSERT_TRUE(plain.ok());
  auto no_gv = AdaptGlobalVariance(*plain, sample, items);
  ASSERT_FALSE(no_gv.ok());
  EXPECT_NE(no_gv.status().message().find("_gv"), std::string::npos);
  auto short_sample = AdaptGlobalVariance(*gv, {sample[0]}, {items[0]});
  ASSERT_FALSE(short_sample.ok());
  EXPECT_NE(short_sample.status().message().find("fewer than 20 s"), std::string::npos);
  std::vector<RotationCurve> still = sample;
  for (RotationCurve& c : still) {
    for (Vec3& r : c.r) r.setZero();
  }
  EXPECT_FALSE(AdaptGlobalVariance(*gv, still, items).ok());
}

}  // namespace
}  // namespace headwarp::baseline
