#include "synth/baseline/framewise.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/check.h"
#include "core/log.h"
#include "synth/motion/templates.h"

namespace headwarp::baseline {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;

double LogDetFromLlt(const SmallMat& l) {
  double s = 0.0;
  for (int i = 0; i < l.rows(); ++i) s += std::log(l(i, i));
  return 2.0 * s;
}

}  // namespace

std::string_view VariantName(FramewiseVariant v) {
  return v == FramewiseVariant::kJoint ? "joint" : "le2012";
}
std::string_view UnvoicedPolicyName(UnvoicedPolicy p) {
  return p == UnvoicedPolicy::kSeparateModel ? "separate_model" : "hold";
}
Result<FramewiseVariant> ParseVariant(std::string_view name) {
  if (name == "joint") return FramewiseVariant::kJoint;
  if (name == "le2012") return FramewiseVariant::kLe2012;
  return InvalidInput("", "unknown frame-wise variant '" + std::string(name) + "'",
                      "use 'joint' (the paper's Eq. 19) or 'le2012' (Le et al.'s original)");
}
Result<std::pair<FramewiseVariant, bool>> ParseVariantAndGv(std::string_view name) {
  constexpr std::string_view kGv = "_gv";
  const bool gv = name.size() > kGv.size() && name.substr(name.size() - kGv.size()) == kGv;
  auto v = ParseVariant(gv ? name.substr(0, name.size() - kGv.size()) : name);
  if (!v.ok()) {
    return InvalidInput("", "unknown frame-wise variant '" + std::string(name) + "'",
                        "use joint (the paper's Eq. 19), le2012 (Le et al.'s original), or "
                        "joint_gv / le2012_gv (with global-variance compensation)");
  }
  return std::pair{*v, gv};
}
std::string FramewiseModel::VariantLabel() const {
  return std::string(VariantName(variant)) + (global_variance.enabled ? "_gv" : "");
}
Result<UnvoicedPolicy> ParseUnvoicedPolicy(std::string_view name) {
  if (name == "separate_model") return UnvoicedPolicy::kSeparateModel;
  if (name == "hold") return UnvoicedPolicy::kHold;
  return InvalidInput("", "unknown unvoiced policy '" + std::string(name) + "'",
                      "use 'separate_model' or 'hold'");
}

Result<AcousticFrames> MakeAcousticFrames(const features::FeatureTrack& track,
                                          const FeatureConfig& config, std::string_view what) {
  const std::vector<double>& loud =
      config.smoothed_loudness ? track.loudness_smooth : track.loudness;
  const size_t n = track.f0_hz.size();
  if (loud.size() != n) {
    return InvalidInput(what,
                        "feature track has " + std::to_string(n) + " F0 frames but " +
                            std::to_string(loud.size()) + " loudness frames",
                        "extract the features again with `headwarp features`");
  }
  AcousticFrames out;
  out.f.resize(n);
  out.voiced.resize(n);
  double f0_sum = 0.0, f0_ss = 0.0, l_sum = 0.0, l_ss = 0.0;
  int64_t num_voiced = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(track.f0_hz[i]) || track.f0_hz[i] < 0.0 || !std::isfinite(loud[i])) {
      return InvalidInput(what,
                          "non-finite or negative feature value at frame " + std::to_string(i),
                          "extract the features again");
    }
    out.voiced[i] = track.f0_hz[i] > 0.0;
    out.f[i][0] =
        out.voiced[i] ? std::log(track.f0_hz[i]) : std::numeric_limits<double>::quiet_NaN();
    out.f[i][1] = loud[i];
    if (out.voiced[i]) {
      f0_sum += out.f[i][0];
      ++num_voiced;
    }
    l_sum += loud[i];
  }
  if (!config.normalise_per_file || n == 0) return out;
  // Two-pass z-normalisation; a constant channel (silence) gets sd 1, i.e. z = 0.
  const double f0_mean = num_voiced > 0 ? f0_sum / static_cast<double>(num_voiced) : 0.0;
  const double l_mean = l_sum / static_cast<double>(n);
  for (size_t i = 0; i < n; ++i) {
    if (out.voiced[i]) f0_ss += (out.f[i][0] - f0_mean) * (out.f[i][0] - f0_mean);
    l_ss += (out.f[i][1] - l_mean) * (out.f[i][1] - l_mean);
  }
  double f0_sd = num_voiced > 1 ? std::sqrt(f0_ss / static_cast<double>(num_voiced)) : 0.0;
  double l_sd = std::sqrt(l_ss / static_cast<double>(n));
  if (!(f0_sd > 1e-9)) f0_sd = 1.0;
  if (!(l_sd > 1e-12 * std::max(1.0, std::abs(l_mean)))) l_sd = 1.0;
  for (size_t i = 0; i < n; ++i) {
    if (out.voiced[i]) out.f[i][0] = (out.f[i][0] - f0_mean) / f0_sd;
    out.f[i][1] = (out.f[i][1] - l_mean) / l_sd;
  }
  return out;
}

FrameObjective::FrameObjective(const FramewiseModel& model, bool voiced)
    : voiced_(voiced), eps_(model.speed_epsilon_rad) {
  const std::vector<FramewiseTerm>& terms = voiced ? model.voiced_terms : model.unvoiced_terms;
  const int g_dims = voiced ? 2 : 1;
  for (const FramewiseTerm& t : terms) {
    const int m = static_cast<int>(t.motion_dims.size());
    HW_CHECK_EQ(t.gmm.dims(), m + g_dims) << "term " << t.name;
    Term term;
    term.motion_dims = t.motion_dims;
    term.weight = t.weight;
    for (int k = 0; k < t.gmm.num_components(); ++k) {
      const Eigen::MatrixXd& s = t.gmm.covariances()[k];
      const Eigen::VectorXd& mu = t.gmm.means()[k];
      Component c;
      c.mu_x = mu.head(m);
      c.mu_g = mu.tail(g_dims);
      const SmallMat sxx = s.topLeftCorner(m, m);
      const SmallMat sxg = s.topRightCorner(m, g_dims);
      const SmallMat sgg = s.bottomRightCorner(g_dims, g_dims);
      Eigen::LLT<SmallMat> llt_g(sgg);
      HW_CHECK(llt_g.info() == Eigen::Success) << "term " << t.name << " component " << k;
      c.chol_gg = llt_g.matrixL();
      c.gain = llt_g.solve(sxg.transpose()).transpose();
      SmallMat cond = sxx - c.gain * sxg.transpose();
      cond = 0.5 * (cond + cond.transpose());
      Eigen::LLT<SmallMat> llt_c(cond);
      HW_CHECK(llt_c.info() == Eigen::Success) << "term " << t.name << " component " << k;
      const SmallMat lc = llt_c.matrixL();
      c.precision = llt_c.solve(SmallMat::Identity(m, m));
      c.log_weight_norm =
          std::log(t.gmm.weights()[k]) - 0.5 * (g_dims * kLog2Pi + LogDetFromLlt(c.chol_gg));
      c.log_cond_norm = -0.5 * (m * kLog2Pi + LogDetFromLlt(lc));
      term.comps.push_back(std::move(c));
    }
    term.log_w.assign(term.comps.size(), 0.0);
    term.mean.resize(term.comps.size());
    for (size_t k = 0; k < term.comps.size(); ++k) term.mean[k] = term.comps[k].mu_x;
    terms_.push_back(std::move(term));
  }
}

void FrameObjective::SetFrame(const Vec3& r1, const Vec3& r2, const std::array<double, 2>& f) {
  r1_ = r1;
  r2_ = r2;
  SmallVec g(voiced_ ? 2 : 1);
  if (voiced_) {
    g << f[0], f[1];
  } else {
    g << f[1];
  }
  for (Term& term : terms_) {
    double max_lw = -std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < term.comps.size(); ++k) {
      const Component& c = term.comps[k];
      const SmallVec diff = g - c.mu_g;
      const SmallVec z = c.chol_gg.triangularView<Eigen::Lower>().solve(diff);
      term.log_w[k] = c.log_weight_norm - 0.5 * z.squaredNorm();
      term.mean[k] = c.mu_x + c.gain * diff;
      max_lw = std::max(max_lw, term.log_w[k]);
    }
    double sum = 0.0;
    for (double lw : term.log_w) sum += std::exp(lw - max_lw);
    const double lse = max_lw + std::log(sum);
    for (double& lw : term.log_w) lw -= lse;  // p(k | f): the objective is -log p(y | f)
  }
}

double FrameObjective::Evaluate(const Vec3& r, Vec3* gradient, Mat3* hessian) const {
  // Eq. 19 variables: pose, smoothed speed and acceleration magnitudes.
  const Vec3 d1 = r - r1_;
  const Vec3 d2 = r - 2.0 * r1_ + r2_;
  const double n1 = std::sqrt(d1.squaredNorm() + eps_ * eps_);
  const double n2 = std::sqrt(d2.squaredNorm() + eps_ * eps_);
  Eigen::Matrix<double, 5, 1> y;
  y << r, n1 - eps_, n2 - eps_;
  Eigen::Matrix<double, 5, 1> dj_dy = Eigen::Matrix<double, 5, 1>::Zero();
  Eigen::Matrix<double, 5, 5> h_y = Eigen::Matrix<double, 5, 5>::Zero();
  const bool want_grad = gradient != nullptr || hessian != nullptr;
  double j = 0.0;
  std::vector<double> lp_big;
  std::vector<SmallVec> q_big;
  for (const Term& term : terms_) {
    const int m = static_cast<int>(term.motion_dims.size());
    const size_t nk = term.comps.size();
    SmallVec yt(m);
    for (int i = 0; i < m; ++i) yt[i] = y[term.motion_dims[static_cast<size_t>(i)]];
    // Component log densities, then log-sum-exp; q_k = P_k e_k for the derivatives.
    std::array<double, 64> lp_small{};
    std::array<SmallVec, 64> q_small;
    double* lp = lp_small.data();
    SmallVec* q = q_small.data();
    if (nk > lp_small.size()) {
      lp_big.resize(nk);
      q_big.resize(nk);
      lp = lp_big.data();
      q = q_big.data();
    }
    double max_lp = -std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < nk; ++k) {
      const Component& c = term.comps[k];
      const SmallVec e = yt - term.mean[k];
      q[k] = c.precision * e;
      lp[k] = term.log_w[k] + c.log_cond_norm - 0.5 * e.dot(q[k]);
      max_lp = std::max(max_lp, lp[k]);
    }
    double sum = 0.0;
    for (size_t k = 0; k < nk; ++k) sum += std::exp(lp[k] - max_lp);
    const double log_p = max_lp + std::log(sum);
    j -= term.weight * log_p;
    if (!want_grad) continue;
    // d(-log p)/dy = sum_k g_k q_k;  d2(-log p)/dy2 = sum_k g_k (P_k - q_k q_k^T) + qbar qbar^T.
    SmallVec qbar = SmallVec::Zero(m);
    SmallMat hm = SmallMat::Zero(m, m);
    for (size_t k = 0; k < nk; ++k) {
      const double gamma = std::exp(lp[k] - log_p);
      if (gamma < 1e-300) continue;
      qbar += gamma * q[k];
      if (hessian != nullptr) hm += gamma * (term.comps[k].precision - q[k] * q[k].transpose());
    }
    if (hessian != nullptr) hm += qbar * qbar.transpose();
    for (int a = 0; a < m; ++a) {
      const int da = term.motion_dims[static_cast<size_t>(a)];
      dj_dy[da] += term.weight * qbar[a];
      if (hessian == nullptr) continue;
      for (int b = 0; b < m; ++b) {
        h_y(da, term.motion_dims[static_cast<size_t>(b)]) += term.weight * hm(a, b);
      }
    }
  }
  if (!want_grad) return j;
  // Chain rule through y(r): Jacobian rows e_0..e_2, u1^T, u2^T with u = d / n.
  const Vec3 u1 = d1 / n1, u2 = d2 / n2;
  if (gradient != nullptr) *gradient = dj_dy.head<3>() + dj_dy[3] * u1 + dj_dy[4] * u2;
  if (hessian != nullptr) {
    Eigen::Matrix<double, 5, 3> jac;
    jac.topRows<3>().setIdentity();
    jac.row(3) = u1.transpose();
    jac.row(4) = u2.transpose();
    *hessian = jac.transpose() * h_y * jac +
               dj_dy[3] * (Mat3::Identity() - u1 * u1.transpose()) / n1 +
               dj_dy[4] * (Mat3::Identity() - u2 * u2.transpose()) / n2;
  }
  return j;
}

namespace {

double MeanOf(const std::vector<double>& x) {
  double m = 0.0;
  for (double v : x) m += v;
  return m / static_cast<double>(x.size());
}

// Zero-phase first-order smoothing: y_t = (1 - lambda) x_t + lambda y_{t-1} forward, then the
// same backward; lambda 0 leaves x unchanged.
std::vector<double> SmoothZeroPhase(const std::vector<double>& x, double lambda) {
  std::vector<double> y = x;
  if (y.size() < 2) return y;
  for (size_t t = 1; t < y.size(); ++t) y[t] = (1.0 - lambda) * y[t] + lambda * y[t - 1];
  for (size_t t = y.size() - 1; t-- > 0;) y[t] = (1.0 - lambda) * y[t] + lambda * y[t + 1];
  return y;
}

std::vector<double> AbsDeltas(const std::vector<double>& x) {
  std::vector<double> d;
  for (size_t t = 0; t + 1 < x.size(); ++t) d.push_back(std::abs(x[t + 1] - x[t]));
  return d;
}

std::vector<double> TemplateAmplitudes(const std::vector<double>& x, double rate_hz) {
  std::vector<double> a;
  for (const motion::Template& t : motion::SegmentAngle(x, rate_hz)) {
    if (!t.boundary) a.push_back(t.amplitude);
  }
  return a;
}

}  // namespace

double Quantile(std::vector<double> x, double p) {
  if (x.empty()) return 0.0;
  const double h = (static_cast<double>(x.size()) - 1.0) * std::clamp(p, 0.0, 1.0);
  const auto k = static_cast<size_t>(std::floor(h));
  std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(k), x.end());
  const double lower = x[k];
  if (k + 1 >= x.size() || h == static_cast<double>(k)) return lower;
  const double upper = *std::min_element(x.begin() + static_cast<std::ptrdiff_t>(k) + 1, x.end());
  return lower + (h - static_cast<double>(k)) * (upper - lower);
}

double Median(std::vector<double> x) { return Quantile(std::move(x), 0.5); }

std::vector<double> FrameSpeeds(const std::array<std::vector<double>, 3>& x) {
  std::vector<double> s;
  for (size_t t = 0; t + 1 < x[0].size(); ++t) {
    const Vec3 d(x[0][t + 1] - x[0][t], x[1][t + 1] - x[1][t], x[2][t + 1] - x[2][t]);
    s.push_back(d.norm());
  }
  return s;
}

double PooledMedianTemplateAmplitude(const std::array<std::vector<double>, 3>& x, double rate_hz) {
  std::vector<double> amplitudes;
  for (const std::vector<double>& xa : x) {
    const std::vector<double> am = TemplateAmplitudes(xa, rate_hz);
    amplitudes.insert(amplitudes.end(), am.begin(), am.end());
  }
  return Median(std::move(amplitudes));
}

double BalanceMotionLevel(std::array<std::vector<double>, 3>& x, double target_speed,
                          double target_amplitude, double rate_hz) {
  const double s50 = Quantile(FrameSpeeds(x), 0.5);
  const double a50 = PooledMedianTemplateAmplitude(x, rate_hz);
  if (!(s50 > 1e-15) || !(a50 > 0.0) || !(target_speed > 0.0) || !(target_amplitude > 0.0)) {
    return 1.0;
  }
  const double k = std::clamp(std::sqrt((target_speed / s50) * (target_amplitude / a50)),
                              kMinGvLevelScale, kMaxGvLevelScale);
  for (std::vector<double>& xa : x) {
    const double m = MeanOf(xa);
    for (double& e : xa) e = m + k * (e - m);
  }
  return k;
}

GvStageResult ApplyGlobalVariance(std::array<std::vector<double>, 3>& x, const GlobalVariance& gv,
                                  double rate_hz) {
  GvStageResult r;
  const std::array<std::vector<double>, 3> plain = x;
  // Steps a and b with amplitude targets `amp`.
  const auto ab = [&](const Vec3& amp) {
    x = plain;
    for (int a = 0; a < 3; ++a) {
      const GvResult g = CompensateGlobalVariance(x[static_cast<size_t>(a)], amp[a],
                                                  gv.target_abs_delta_rad[a], rate_hz);
      r.smoothing[a] = g.smoothing;
      r.scale[a] = g.scale;
    }
    r.tail_exponent =
        ExpandSpeedTails(x, gv.target_speed_p95_over_p50, kGvDriftTimeConstantS, rate_hz);
  };
  ab(gv.target_amplitude_rad);
  // Step a': the targets divided by what step b did to each angle's median amplitude.
  Vec3 amp = gv.target_amplitude_rad;
  for (int a = 0; a < 3; ++a) {
    const double got = MedianTemplateAmplitude(x[static_cast<size_t>(a)], rate_hz);
    const double f = got / gv.target_amplitude_rad[a];
    r.amplitude_factor[a] = std::isfinite(f) && f > 0.0 ? f : 1.0;
    amp[a] /= r.amplitude_factor[a];
  }
  ab(amp);
  r.level_scale =
      BalanceMotionLevel(x, gv.target_speed_p50_rad, gv.target_amplitude_pooled_p50_rad, rate_hz);
  return r;
}

double ExpandSpeedTails(std::array<std::vector<double>, 3>& x, double target_ratio,
                        double drift_time_constant_s, double rate_hz) {
  const std::vector<double> s = FrameSpeeds(x);
  const double s50 = Quantile(s, 0.5), s95 = Quantile(s, 0.95);
  // No spread to expand (still, or too short to have one), or no target: unchanged.
  if (!(s50 > 1e-15) || !(s95 > s50 * (1.0 + 1e-9)) || !(target_ratio > 1.0)) return 1.0;
  const double q =
      std::clamp(std::log(target_ratio) / std::log(s95 / s50), kMinGvExponent, kMaxGvExponent);
  const std::array<std::vector<double>, 3> before = x;
  for (int a = 0; a < 3; ++a) {
    std::vector<double>& z = x[static_cast<size_t>(a)];
    const std::vector<double>& y = before[static_cast<size_t>(a)];
    for (size_t t = 0; t + 1 < z.size(); ++t) {
      const double gain = s[t] > 0.0 ? std::pow(s[t] / s50, q - 1.0) : 0.0;
      z[t + 1] = z[t] + gain * (y[t + 1] - y[t]);
    }
    if (!(drift_time_constant_s > 0.0)) continue;
    // The drift of the summed velocities from step a's trajectory, low-passed, removed.
    std::vector<double> drift(z.size());
    for (size_t t = 0; t < z.size(); ++t) drift[t] = z[t] - y[t];
    drift = SmoothZeroPhase(drift, std::exp(-1.0 / (drift_time_constant_s * rate_hz)));
    for (size_t t = 0; t < z.size(); ++t) z[t] -= drift[t];
  }
  return q;
}

double MedianAbsDelta(const std::vector<double>& x) { return Median(AbsDeltas(x)); }

double MedianTemplateAmplitude(const std::vector<double>& x, double rate_hz) {
  return Median(TemplateAmplitudes(x, rate_hz));
}

GvStatistics MeasureGvStatistics(const std::vector<RotationCurve>& curves) {
  GvStatistics g;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> amplitudes, deltas;
    for (const RotationCurve& c : curves) {
      const std::vector<double> x = motion::Component(c, a);
      const std::vector<double> am = TemplateAmplitudes(x, c.rate_hz);
      const std::vector<double> d = AbsDeltas(x);
      amplitudes.insert(amplitudes.end(), am.begin(), am.end());
      deltas.insert(deltas.end(), d.begin(), d.end());
    }
    g.amplitude_rad[a] = Median(std::move(amplitudes));
    g.abs_delta_rad[a] = Median(std::move(deltas));
  }
  std::vector<double> speeds;
  for (const RotationCurve& c : curves) {
    const std::vector<double> s =
        FrameSpeeds({motion::Component(c, 0), motion::Component(c, 1), motion::Component(c, 2)});
    speeds.insert(speeds.end(), s.begin(), s.end());
  }
  const double s50 = Quantile(speeds, 0.5);
  g.speed_p50_rad = s50;
  g.speed_p95_over_p50 = s50 > 0.0 ? Quantile(speeds, 0.95) / s50 : 0.0;
  std::vector<double> amplitudes;
  for (const RotationCurve& c : curves) {
    for (int a = 0; a < 3; ++a) {
      const std::vector<double> am = TemplateAmplitudes(motion::Component(c, a), c.rate_hz);
      amplitudes.insert(amplitudes.end(), am.begin(), am.end());
    }
  }
  g.amplitude_pooled_rad = Median(std::move(amplitudes));
  return g;
}

GvResult CompensateGlobalVariance(std::vector<double>& x, double target_amplitude,
                                  double target_abs_delta, double rate_hz) {
  GvResult g;
  // x smoothed with lambda and scaled about its mean to median |delta| S; its scale.
  const auto shaped = [&](double lambda, std::vector<double>& y) {
    y = SmoothZeroPhase(x, lambda);
    const double s = MedianAbsDelta(y);
    const double scale = s > 1e-15 ? target_abs_delta / s : 1.0;
    const double m = MeanOf(y);
    for (double& e : y) e = m + scale * (e - m);
    return scale;
  };
  // The median template amplitude at lambda, or +inf when smoothing left no complete
  // template (smoother than any target).
  std::vector<double> y;
  const auto amplitude = [&](double lambda) {
    shaped(lambda, y);
    const std::vector<double> a = TemplateAmplitudes(y, rate_hz);
    return a.empty() ? std::numeric_limits<double>::infinity() : Median(a);
  };
  if (amplitude(0.0) < target_amplitude) {
    // The amplitude grows with lambda: bisection to 2^-40.
    double lo = 0.0, hi = kMaxGvSmoothing;
    if (amplitude(hi) < target_amplitude) {
      lo = hi;
    } else {
      for (int i = 0; i < 40; ++i) {
        const double mid = 0.5 * (lo + hi);
        (amplitude(mid) < target_amplitude ? lo : hi) = mid;
      }
    }
    g.smoothing = lo == kMaxGvSmoothing ? lo : hi;
  }
  g.scale = shaped(g.smoothing, y);
  x = std::move(y);
  return g;
}

Result<RotationCurve> FramewiseModel::Synthesize(const features::FeatureTrack& track,
                                                 const FramewiseSynthOptions& options,
                                                 FramewiseSynthStats* stats) const {
  if (std::abs(track.rate_hz - rate_hz) > 1e-9 * rate_hz) {
    return InvalidInput("",
                        "feature track is at " + std::to_string(track.rate_hz) +
                            " Hz but the frame-wise model works at " + std::to_string(rate_hz) +
                            " Hz",
                        "extract features with the default 10 ms hop");
  }
  HW_ASSIGN_OR_RETURN(AcousticFrames af, MakeAcousticFrames(track, features, "feature track"));
  if (voiced_terms.empty()) return Internal("frame-wise model has no voiced GMMs");
  FrameObjective voiced(*this, true);
  const bool use_unvoiced_model = unvoiced_policy == UnvoicedPolicy::kSeparateModel &&
                                  !unvoiced_terms.empty() && !options.force_hold_unvoiced;
  FrameObjective unvoiced(*this, false);

  FramewiseSynthStats st;
  RotationCurve out;
  out.rate_hz = rate_hz;
  const int64_t n = track.size();
  out.r.reserve(static_cast<size_t>(n));
  const Vec3 start = options.start_pose_rad.cwiseMax(lower_rad).cwiseMin(upper_rad);
  Vec3 r1 = start, r2 = start;
  for (int64_t t = 0; t < n; ++t) {
    const auto ti = static_cast<size_t>(t);
    Vec3 r = r1;
    const bool is_voiced = af.voiced[ti] != 0;
    st.voiced_frames += is_voiced;
    if (is_voiced || use_unvoiced_model) {
      FrameObjective& obj = is_voiced ? voiced : unvoiced;
      obj.SetFrame(r1, r2, af.f[ti]);
      const BoxResult<3> res =
          MinimizeBoxNewton<3>(obj, r1, lower_rad, upper_rad, options.minimizer);
      r = res.x;
      st.optimiser_iterations += res.iterations;
      st.optimiser_evaluations += res.evaluations;
      for (int i = 0; i < 3; ++i) {
        if (r[i] <= lower_rad[i] || r[i] >= upper_rad[i]) {
          ++st.frames_at_limit;
          break;
        }
      }
    } else {
      ++st.held_frames;  // kHold: the pose of the previous frame
    }
    out.r.push_back(r);
    r2 = r1;
    r1 = r;
  }
  if (global_variance.enabled && n > 2) {
    // Stage 5: steps a, b, a', b, c on the three angles.
    std::array<std::vector<double>, 3> x;
    for (int a = 0; a < 3; ++a) {
      std::vector<double>& xa = x[static_cast<size_t>(a)];
      xa.resize(static_cast<size_t>(n));
      for (size_t t = 0; t < xa.size(); ++t) xa[t] = out.r[t][a];
    }
    const GvStageResult g = ApplyGlobalVariance(x, global_variance, rate_hz);
    st.gv_scale = g.scale;
    st.gv_smoothing = g.smoothing;
    st.gv_tail_exponent = g.tail_exponent;
    st.gv_amplitude_factor = g.amplitude_factor;
    st.gv_level_scale = g.level_scale;
    for (int a = 0; a < 3; ++a) {
      for (size_t t = 0; t < out.r.size(); ++t) {
        out.r[t][a] = std::clamp(x[static_cast<size_t>(a)][t], lower_rad[a], upper_rad[a]);
      }
    }
  }
  st.frames = n;
  if (n > 0 && st.voiced_frames == 0) {
    LogWarning("no voiced frame in the input; the frame-wise baseline ran on loudness only" +
               std::string(use_unvoiced_model ? "" : " (held the start pose)"));
  }
  if (stats != nullptr) *stats = st;
  return out;
}

}  // namespace headwarp::baseline
