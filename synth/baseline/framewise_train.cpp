#include "synth/baseline/framewise_train.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/log.h"

namespace headwarp::baseline {
namespace {

struct TermSpec {
  const char* name;
  std::vector<int> dims;
  double weight;
};

std::vector<TermSpec> TermsOf(FramewiseVariant v) {
  if (v == FramewiseVariant::kJoint) return {{"joint", {0, 1, 2, 3, 4}, 1.0}};
  // Le et al. 2012 / VisualProsody: per angle, speed 1/8, acceleration 1/16.
  return {{"alpha", {0}, 1.0},
          {"beta", {1}, 1.0},
          {"gamma", {2}, 1.0},
          {"speed", {3}, 1.0 / 8.0},
          {"acceleration", {4}, 1.0 / 16.0}};
}

// Rows of (y, acoustic) for one term, split into training and held-out parts.
struct Rows {
  std::vector<std::array<double, 5>> y;
  std::vector<std::array<double, 2>> f;
  std::vector<uint8_t> heldout;
};

Eigen::MatrixXd Matrix(const Rows& rows, const std::vector<int>& dims, bool voiced, int want) {
  // want: 0 training part, 1 held-out part, 2 everything.
  int64_t count = 0;
  for (uint8_t h : rows.heldout) count += want == 2 || h == want;
  const int g = voiced ? 2 : 1;
  Eigen::MatrixXd m(count, static_cast<int>(dims.size()) + g);
  int64_t r = 0;
  for (size_t i = 0; i < rows.y.size(); ++i) {
    if (!(want == 2 || rows.heldout[i] == want)) continue;
    int c = 0;
    for (int d : dims) m(r, c++) = rows.y[i][static_cast<size_t>(d)];
    if (voiced) m(r, c++) = rows.f[i][0];
    m(r, c) = rows.f[i][1];
    ++r;
  }
  return m;
}

// fixed_k > 0: that many components, no selection.
Result<FramewiseTerm> FitTerm(const TermSpec& spec, const Rows& rows, bool voiced,
                              const FramewiseTrainOptions& options, int fixed_k) {
  FramewiseTerm term;
  term.name = spec.name;
  term.motion_dims = spec.dims;
  term.weight = spec.weight;
  const Eigen::MatrixXd train = Matrix(rows, spec.dims, voiced, 0);
  const Eigen::MatrixXd held = Matrix(rows, spec.dims, voiced, 1);
  const Eigen::MatrixXd all = Matrix(rows, spec.dims, voiced, 2);
  term.train_frames = static_cast<int>(train.rows());
  term.heldout_frames = static_cast<int>(held.rows());
  int best_k = fixed_k > 0 ? fixed_k : 1;
  double best = -std::numeric_limits<double>::infinity();
  for (int k : fixed_k > 0 ? std::vector<int>{} : options.candidate_components) {
    // A component needs a few dozen frames per parameter block to be estimable at all.
    if (k < 1 || (k > 1 && train.rows() < 20 * k) || held.rows() == 0) continue;
    gmm::GmmFitOptions fit = options.fit;
    fit.num_components = k;
    HW_ASSIGN_OR_RETURN(gmm::Gmm g, gmm::FitGmm(train, fit));
    const double score = g.MeanLogDensity(held);
    term.candidates.push_back(k);
    term.heldout_mean_loglik.push_back(score);
    if (score > best) {
      best = score;
      best_k = k;
    }
  }
  gmm::GmmFitOptions fit = options.fit;
  fit.num_components = best_k;
  HW_ASSIGN_OR_RETURN(term.gmm, gmm::FitGmm(all, fit));
  // Loading goes through Gmm::Create, which symmetrises covariances (idempotent) and divides
  // the weights by their sum (not idempotent in floating point unless the sum is exactly 1).
  // Make the sequential sum exactly 1 by adjusting the last weight by a few ulps, so the
  // trained model and the same model saved and loaded synthesise bit-identical curves.
  {
    std::vector<double> w = term.gmm.weights();
    double head = 0.0;
    for (size_t k = 0; k + 1 < w.size(); ++k) head += w[k];
    w.back() = 1.0 - head;
    for (int i = 0; i < 64 && head + w.back() != 1.0; ++i) {
      w.back() = std::nextafter(w.back(), head + w.back() > 1.0 ? 0.0 : 2.0);
    }
    // Exactly symmetric covariances (evaluated into a temporary: no aliasing).
    std::vector<Eigen::MatrixXd> covs = term.gmm.covariances();
    for (Eigen::MatrixXd& c : covs) c = (0.5 * (c + c.transpose())).eval();
    HW_ASSIGN_OR_RETURN(
        term.gmm, gmm::Gmm::Create(std::move(w), term.gmm.means(), std::move(covs), term.name));
  }
  LogInfo("frame-wise " + std::string(voiced ? "voiced" : "unvoiced") + " GMM '" + term.name +
          "': " + std::to_string(best_k) +
          (fixed_k > 0 ? " components (fixed) (" : " components by held-out likelihood (") +
          std::to_string(all.rows()) + " frames)");
  return term;
}

// The fixed count of term i, 0 for none; an error when the list does not match the terms.
Result<int> FixedCount(const std::vector<int>& fixed, size_t terms, size_t i, const char* what) {
  if (fixed.empty()) return 0;
  if (fixed.size() != terms) {
    return InvalidInput("", std::string(what) + ": " + std::to_string(fixed.size()) +
                                " fixed component counts for " + std::to_string(terms) + " GMMs");
  }
  if (fixed[i] < 1) return InvalidInput("", std::string(what) + ": component count below 1");
  return fixed[i];
}

}  // namespace

Result<FramewiseModel> AdaptGlobalVariance(const FramewiseModel& model,
                                           const std::vector<RotationCurve>& sample,
                                           const std::vector<ProvenanceItem>& items,
                                           double min_sample_seconds) {
  if (!model.global_variance.enabled) {
    return InvalidInput("",
                        "adapting a frame-wise model sets its global-variance targets, "
                        "and this model has none (variant " +
                            model.VariantLabel() + ")",
                        "adapt a _gv model (e.g. models/framewise_gv.json)");
  }
  double frames = 0.0;
  for (size_t i = 0; i < sample.size(); ++i) {
    const std::string what = i < items.size() ? items[i].name : "sample clip";
    HW_RETURN_IF_ERROR(ValidateCurve(sample[i], what));
    if (sample[i].r.size() < 3) return InvalidInput(what, "has fewer than 3 frames of motion");
    frames += static_cast<double>(sample[i].r.size());
  }
  const double seconds = frames / model.rate_hz;
  if (!(seconds >= min_sample_seconds)) {
    char msg[128];
    std::snprintf(msg, sizeof msg, "the adaptation sample has %.1f s of motion, fewer than %.0f s",
                  seconds, min_sample_seconds);
    return InvalidInput(items.empty() ? "" : items.front().name, msg,
                        "give at least 20 s of the speaker's motion");
  }
  const GvStatistics stats = MeasureGvStatistics(sample);
  for (int a = 0; a < 3; ++a) {
    if (!(stats.amplitude_rad[a] > 0 && stats.abs_delta_rad[a] > 0)) {
      return InvalidInput(items.empty() ? "" : items.front().name,
                          "the adaptation sample does not move in angle " + std::to_string(a),
                          "give a sample with head motion");
    }
  }
  FramewiseModel out = model;
  GlobalVariance& gv = out.global_variance;
  if (gv.adapted_sample.empty()) {  // adapting an adapted model replaces the speaker
    gv.trained_amplitude_rad = gv.target_amplitude_rad;
    gv.trained_abs_delta_rad = gv.target_abs_delta_rad;
    gv.trained_speed_p95_over_p50 = gv.target_speed_p95_over_p50;
    gv.trained_speed_p50_rad = gv.target_speed_p50_rad;
    gv.trained_amplitude_pooled_p50_rad = gv.target_amplitude_pooled_p50_rad;
  }
  gv.target_amplitude_rad = stats.amplitude_rad;
  gv.target_abs_delta_rad = stats.abs_delta_rad;
  gv.target_speed_p95_over_p50 = stats.speed_p95_over_p50;
  gv.target_speed_p50_rad = stats.speed_p50_rad;
  gv.target_amplitude_pooled_p50_rad = stats.amplitude_pooled_rad;
  gv.adapted_sample = items;
  gv.adapted_seconds = seconds;
  return out;
}

FramewiseTrainOptions RefitOptions(const FramewiseModel& model) {
  FramewiseTrainOptions o;
  o.variant = model.variant;
  o.unvoiced = model.unvoiced_policy;
  o.features = model.features;
  o.speed_epsilon_rad = model.speed_epsilon_rad;
  o.global_variance = model.global_variance.enabled;
  for (const FramewiseTerm& t : model.voiced_terms) {
    o.fixed_voiced_components.push_back(t.gmm.num_components());
  }
  for (const FramewiseTerm& t : model.unvoiced_terms) {
    o.fixed_unvoiced_components.push_back(t.gmm.num_components());
  }
  return o;
}

Result<FramewiseModel> TrainFramewise(const std::vector<TrainingClip>& clips,
                                      const FramewiseTrainOptions& options, Provenance provenance) {
  if (clips.empty()) return InvalidInput("", "no training clips", "list clips in the corpus");
  if (options.heldout_fraction <= 0.0 || options.heldout_fraction >= 1.0) {
    return InvalidInput("", "heldout_fraction must be in (0, 1)");
  }
  FramewiseModel model;
  model.variant = options.variant;
  model.unvoiced_policy = options.unvoiced;
  model.features = options.features;
  model.rate_hz = 100.0;
  model.speed_epsilon_rad = options.speed_epsilon_rad;

  Rows voiced_rows, unvoiced_rows;
  std::vector<RotationCurve> gv_motion;  // stage 6: each clip's motion, common part
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (const TrainingClip& clip : clips) {
    const std::string& what = clip.name;
    if (std::abs(clip.motion.rate_hz - model.rate_hz) > 1e-9 ||
        std::abs(clip.track.rate_hz - model.rate_hz) > 1e-9) {
      return InvalidInput(what, "motion and features must both be at 100 Hz",
                          "resample the motion (ReadMotion does by default)");
    }
    HW_RETURN_IF_ERROR(ValidateCurve(clip.motion, what));
    HW_ASSIGN_OR_RETURN(AcousticFrames af, MakeAcousticFrames(clip.track, options.features, what));
    const int64_t n = std::min<int64_t>(clip.track.size(), clip.motion.size());
    if (std::abs(clip.track.size() - clip.motion.size()) > 100) {
      LogWarning(what + ": audio and motion lengths differ by more than 1 s (" +
                 std::to_string(clip.track.size()) + " vs " + std::to_string(clip.motion.size()) +
                 " frames); using the common part");
    }
    if (n < 3) return InvalidInput(what, "fewer than 3 frames of audio and motion");
    // Stage 1: centre (component-wise mean of the rotation vectors; head rotations stay well
    // inside the range where that equals the rotation mean to second order).
    Vec3 mean = Vec3::Zero();
    for (int64_t t = 0; t < n; ++t) mean += clip.motion.r[static_cast<size_t>(t)];
    mean /= static_cast<double>(n);
    if (options.global_variance) {
      gv_motion.push_back(clip.motion);
      gv_motion.back().r.resize(static_cast<size_t>(n));
    }
    const auto split = static_cast<int64_t>(std::floor((1.0 - options.heldout_fraction) * n));
    for (int64_t t = 2; t < n; ++t) {
      const auto ti = static_cast<size_t>(t);
      const Vec3 r = clip.motion.r[ti] - mean;
      const Vec3 r1 = clip.motion.r[ti - 1] - mean;
      const Vec3 r2 = clip.motion.r[ti - 2] - mean;
      lo = lo.cwiseMin(r);
      hi = hi.cwiseMax(r);
      const std::array<double, 5> y = {r[0], r[1], r[2], (r - r1).norm(),
                                       (r - 2.0 * r1 + r2).norm()};
      Rows& rows = af.voiced[ti] ? voiced_rows : unvoiced_rows;
      rows.y.push_back(y);
      rows.f.push_back(af.f[ti]);
      rows.heldout.push_back(t >= split);
    }
  }
  if (voiced_rows.y.empty()) {
    return InvalidInput("", "no voiced frame in the training clips",
                        "check the audio files (the F0 tracker found no voicing)");
  }
  // Stage 5.
  for (int i = 0; i < 3; ++i) {
    const double span = std::max(hi[i] - lo[i], DegToRad(1.0));
    model.lower_rad[i] = std::max(lo[i] - options.limit_margin_fraction * span, -DegToRad(90));
    model.upper_rad[i] = std::min(hi[i] + options.limit_margin_fraction * span, DegToRad(90));
  }
  // Stage 4.
  const std::vector<TermSpec> specs = TermsOf(options.variant);
  for (size_t i = 0; i < specs.size(); ++i) {
    HW_ASSIGN_OR_RETURN(
        const int k, FixedCount(options.fixed_voiced_components, specs.size(), i, "voiced GMMs"));
    HW_ASSIGN_OR_RETURN(FramewiseTerm t, FitTerm(specs[i], voiced_rows, true, options, k));
    model.voiced_terms.push_back(std::move(t));
  }
  if (options.unvoiced == UnvoicedPolicy::kSeparateModel) {
    if (unvoiced_rows.y.size() < 50) {
      return InvalidInput("",
                          "only " + std::to_string(unvoiced_rows.y.size()) +
                              " unvoiced frames to train the separate unvoiced model",
                          "train with --unvoiced hold, or add clips with pauses");
    }
    for (size_t i = 0; i < specs.size(); ++i) {
      HW_ASSIGN_OR_RETURN(const int k, FixedCount(options.fixed_unvoiced_components, specs.size(),
                                                  i, "unvoiced GMMs"));
      HW_ASSIGN_OR_RETURN(FramewiseTerm t, FitTerm(specs[i], unvoiced_rows, false, options, k));
      model.unvoiced_terms.push_back(std::move(t));
    }
  }
  if (options.global_variance) {
    model.global_variance.enabled = true;
    const GvStatistics stats = MeasureGvStatistics(gv_motion);
    model.global_variance.target_amplitude_rad = stats.amplitude_rad;
    model.global_variance.target_abs_delta_rad = stats.abs_delta_rad;
    model.global_variance.target_speed_p95_over_p50 = stats.speed_p95_over_p50;
    model.global_variance.target_speed_p50_rad = stats.speed_p50_rad;
    model.global_variance.target_amplitude_pooled_p50_rad = stats.amplitude_pooled_rad;
    model.global_variance.clips = static_cast<int64_t>(clips.size());
  }
  model.provenance = std::move(provenance);
  for (const TrainingClip& clip : clips) {
    ProvenanceItem it = clip.provenance;
    if (it.name.empty()) it.name = clip.name;
    it.frames = std::min<int64_t>(clip.track.size(), clip.motion.size());
    model.provenance.items.push_back(std::move(it));
  }
  return model;
}

}  // namespace headwarp::baseline
