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

TEST(FramewiseGvTest, TrajectoryVarianceAndDeltaVarianceArePulledToTheTraining) {
  ScopedLogCapture quiet;
  const std::vector<TrainingClip> clips = GvClips();
  auto gv = TrainGv(true);
  ASSERT_TRUE(gv.ok()) << gv.status().ToString();
  EXPECT_EQ(gv->VariantLabel(), "joint_gv");
  EXPECT_EQ(RefitOptions(*gv).global_variance, true);
  // The targets: per angle the mean over the clips of each clip's variance of the centred
  // pose, and of its frame-to-frame change.
  Vec3 expect = Vec3::Zero(), expect_delta = Vec3::Zero();
  for (const TrainingClip& c : clips) {
    Vec3 mean = Vec3::Zero();
    for (const Vec3& r : c.motion.r) mean += r;
    mean /= static_cast<double>(c.motion.r.size());
    Vec3 var = Vec3::Zero();
    for (const Vec3& r : c.motion.r) var += (r - mean).cwiseProduct(r - mean);
    expect += var / static_cast<double>(c.motion.r.size()) / 2.0;
    const size_t nd = c.motion.r.size() - 1;
    Vec3 dmean = Vec3::Zero(), dvar = Vec3::Zero();
    for (size_t t = 0; t < nd; ++t) dmean += c.motion.r[t + 1] - c.motion.r[t];
    dmean /= static_cast<double>(nd);
    for (size_t t = 0; t < nd; ++t) {
      const Vec3 d = c.motion.r[t + 1] - c.motion.r[t] - dmean;
      dvar += d.cwiseProduct(d);
    }
    expect_delta += dvar / static_cast<double>(nd) / 2.0;
  }
  EXPECT_LT((gv->global_variance.target_variance_rad2 - expect).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((gv->global_variance.target_delta_variance_rad2 - expect_delta).cwiseAbs().maxCoeff(),
            1e-14);
  // Same GMMs as without GV (the same fit), so the plain curve is the GV curve before stage 5.
  auto plain = TrainGv(false);
  ASSERT_TRUE(plain.ok());
  const TrainingClip test = SyntheticClip(800, 2.0);
  FramewiseSynthStats st;
  auto a = plain->Synthesize(test.track);
  auto b = gv->Synthesize(test.track, {}, &st);
  ASSERT_TRUE(a.ok() && b.ok());
  int smoothed = 0;
  for (int ax = 0; ax < 3; ++ax) {
    std::vector<double> xa(a->r.size()), xb(b->r.size());
    for (size_t t = 0; t < xa.size(); ++t) {
      xa[t] = a->r[t][ax];
      xb[t] = b->r[t][ax];
    }
    auto variance = [](const std::vector<double>& x) {
      double m = 0, v = 0;
      for (double e : x) m += e;
      m /= static_cast<double>(x.size());
      for (double e : x) v += (e - m) * (e - m);
      return v / static_cast<double>(x.size());
    };
    const double V = gv->global_variance.target_variance_rad2[ax];
    const double D = gv->global_variance.target_delta_variance_rad2[ax];
    const double ratio_plain = DeltaVariance(xa) / variance(xa);
    // Smoothed exactly when the plain trajectory's delta/pose ratio is above the training's.
    EXPECT_EQ(st.gv_smoothing[ax] > 0, ratio_plain > D / V) << "angle " << ax;
    smoothed += st.gv_smoothing[ax] > 0;
    bool clamped = false;
    for (double e : xb) clamped |= e <= gv->lower_rad[ax] || e >= gv->upper_rad[ax];
    if (!clamped) {
      // Both statistics are the training's (the delta one when smoothing was needed).
      EXPECT_NEAR(variance(xb) / V, 1.0, 1e-9) << "angle " << ax;
      if (st.gv_smoothing[ax] > 0) {
        EXPECT_NEAR(DeltaVariance(xb) / D, 1.0, 1e-6) << "angle " << ax;
      } else {
        EXPECT_LE(DeltaVariance(xb) / D, 1.0 + 1e-9) << "angle " << ax;
      }
    } else {
      EXPECT_LE(variance(xb), V * (1 + 1e-9));
    }
    EXPECT_GT(st.gv_scale[ax], 1.0) << "the plain baseline over-smooths, angle " << ax;
  }
  EXPECT_GT(smoothed, 0) << "the frame-wise wobble makes the plain ratio too high";
  // CompensateGlobalVariance alone: white noise (delta/pose ratio 2) pulled to ratio 0.01.
  std::vector<double> noise(4000);
  uint64_t state = 12345;
  for (double& e : noise) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    e = static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  }
  const GvResult g = CompensateGlobalVariance(noise, 4.0, 0.04);
  EXPECT_GT(g.smoothing, 0.5);
  double m = 0, v = 0;
  for (double e : noise) m += e;
  m /= static_cast<double>(noise.size());
  for (double e : noise) v += (e - m) * (e - m);
  v /= static_cast<double>(noise.size());
  EXPECT_NEAR(v, 4.0, 1e-9);
  EXPECT_NEAR(DeltaVariance(noise), 0.04, 1e-7);
  // The file keeps it, and a GV model saved and loaded gives the same curve.
  auto loaded = FramewiseModel::FromJson(gv->ToJson(), "gv");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_TRUE(loaded->global_variance.enabled);
  EXPECT_EQ(loaded->ToJson(), gv->ToJson());
  auto c = loaded->Synthesize(test.track);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->r, b->r);
  EXPECT_EQ(plain->ToJson().find("global_variance"), std::string::npos);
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
  // The targets: frame-weighted means of each sample clip's statistics (equal weights here).
  const auto [v0, d0] = PoseAndDeltaVariance(sample[0]);
  const auto [v1, d1] = PoseAndDeltaVariance(sample[1]);
  EXPECT_LT((a->global_variance.target_variance_rad2 - 0.5 * (v0 + v1)).cwiseAbs().maxCoeff(),
            1e-15);
  EXPECT_LT((a->global_variance.target_delta_variance_rad2 - 0.5 * (d0 + d1)).cwiseAbs().maxCoeff(),
            1e-15);
  for (int ax = 0; ax < 3; ++ax) {
    EXPECT_GT(a->global_variance.target_variance_rad2[ax],
              2.0 * gv->global_variance.target_variance_rad2[ax]);
  }
  EXPECT_EQ(a->global_variance.trained_variance_rad2, gv->global_variance.target_variance_rad2);
  EXPECT_NEAR(a->global_variance.adapted_seconds, 25.0, 1e-12);
  // The GMMs are kept; the synthesised curve moves more (the new GV target).
  EXPECT_EQ(a->voiced_terms.size(), gv->voiced_terms.size());
  const TrainingClip test = SyntheticClip(800, 2.0);
  auto c0 = gv->Synthesize(test.track), c1 = a->Synthesize(test.track);
  ASSERT_TRUE(c0.ok() && c1.ok());
  EXPECT_GT(PoseAndDeltaVariance(*c1).first.sum(), 1.5 * PoseAndDeltaVariance(*c0).first.sum());
  // Recorded, byte-identical when adapted twice, and round-trips.
  const std::string text = a->ToJson();
  EXPECT_NE(text.find("\"adaptation\""), std::string::npos);
  EXPECT_NE(text.find("\"speaker2.000000\""), std::string::npos);
  auto again = AdaptGlobalVariance(*gv, sample, items);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->ToJson(), text);
  auto loaded = FramewiseModel::FromJson(text, "adapted");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->ToJson(), text);
  // Adapting the adapted model keeps the training targets as the "trained" ones.
  auto twice = AdaptGlobalVariance(*a, {sample[0], sample[1]}, items);
  ASSERT_TRUE(twice.ok());
  EXPECT_EQ(twice->global_variance.trained_variance_rad2, gv->global_variance.target_variance_rad2);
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
