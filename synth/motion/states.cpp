#include "synth/motion/states.h"

#include <algorithm>
#include <cmath>

namespace headwarp::motion {

std::string_view MotionStateName(MotionState state) {
  switch (state) {
    case MotionState::kSlow:
      return "slow";
    case MotionState::kMedium:
      return "medium";
    case MotionState::kFast:
      return "fast";
  }
  return "?";
}

StateThresholds HadarThresholds() {
  // Hadar et al. 1983: slow 0.2-1.8, ordinary 1.9-3.6, rapid 3.7-7.0 Hz; split mid-gap.
  return StateThresholds{1.85, 3.65};
}

MotionState StateOf(double frequency_hz, const StateThresholds& thresholds) {
  if (frequency_hz < thresholds.slow_medium_hz) return MotionState::kSlow;
  if (frequency_hz < thresholds.medium_fast_hz) return MotionState::kMedium;
  return MotionState::kFast;
}

std::array<int64_t, 3> CountStates(const std::vector<double>& frequencies_hz,
                                   const StateThresholds& thresholds) {
  std::array<int64_t, 3> c{0, 0, 0};
  for (double f : frequencies_hz) ++c[static_cast<int>(StateOf(f, thresholds))];
  return c;
}

namespace {

constexpr double kLogSqrt2Pi = 0.91893853320467274178;

double LogNormal(double x, double mean, double sd) {
  const double z = (x - mean) / sd;
  return -0.5 * z * z - std::log(sd) - kLogSqrt2Pi;
}

double Quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const auto i = static_cast<size_t>(std::floor(pos));
  const double f = pos - static_cast<double>(i);
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + f * (sorted[i + 1] - sorted[i]);
}

}  // namespace

namespace {

// EM iterations from `mix` on x; returns the final total log-likelihood.
void RunEm(const std::vector<double>& x, LogFrequencyMixture& mix, int max_iterations,
           double tolerance, double floor_sd) {
  const double n = static_cast<double>(x.size());
  double prev_ll = -1e300;
  std::array<double, 3> nk{}, sx{}, sxx{};
  for (int it = 0; it < max_iterations; ++it) {
    std::array<double, 3> c{}, inv{};
    for (int k = 0; k < 3; ++k) {
      c[k] = std::log(mix.weight[k]) - std::log(mix.sd_log_hz[k]) - kLogSqrt2Pi;
      inv[k] = 1.0 / mix.sd_log_hz[k];
    }
    nk.fill(0);
    sx.fill(0);
    sxx.fill(0);
    double ll = 0;
    for (double v : x) {
      // E step with log-sum-exp; sufficient statistics for the M step on the fly.
      std::array<double, 3> lp{};
      for (int k = 0; k < 3; ++k) {
        const double z = (v - mix.mean_log_hz[k]) * inv[k];
        lp[k] = c[k] - 0.5 * z * z;
      }
      const double mx = std::max({lp[0], lp[1], lp[2]});
      std::array<double, 3> e{};
      double s = 0;
      for (int k = 0; k < 3; ++k) s += (e[k] = std::exp(lp[k] - mx));
      ll += mx + std::log(s);
      for (int k = 0; k < 3; ++k) {
        const double r = e[k] / s;
        nk[k] += r;
        sx[k] += r * v;
        sxx[k] += r * v * v;
      }
    }
    mix.log_likelihood = ll;
    mix.iterations += 1;
    for (int k = 0; k < 3; ++k) {
      if (nk[k] < 1e-9) continue;  // an empty component keeps its parameters
      const double mean = sx[k] / nk[k];
      const double var = std::max(sxx[k] / nk[k] - mean * mean, 0.0);
      mix.weight[k] = std::max(nk[k] / n, 1e-12);
      mix.mean_log_hz[k] = mean;
      mix.sd_log_hz[k] = std::max(std::sqrt(var), floor_sd);
    }
    const double wsum = mix.weight[0] + mix.weight[1] + mix.weight[2];
    for (double& w : mix.weight) w /= wsum;
    if (std::abs(ll - prev_ll) / n < tolerance) break;
    prev_ll = ll;
  }
}

}  // namespace

Result<LogFrequencyMixture> FitLogFrequencyMixture(const std::vector<double>& frequencies_hz,
                                                   const MixtureOptions& options) {
  std::vector<double> x;
  x.reserve(frequencies_hz.size());
  for (double f : frequencies_hz) {
    if (std::isfinite(f) && f > 0) x.push_back(std::log(f));
  }
  if (x.size() < 6) {
    return InvalidInput({},
                        "only " + std::to_string(x.size()) +
                            " positive template frequencies; a 3-state mixture needs >= 6",
                        "analyse more motion or use Hadar's bands");
  }
  std::vector<double> sorted = x;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(x.size());
  double mean = 0, sd = 0;
  for (double v : x) mean += v;
  mean /= n;
  for (double v : x) sd += (v - mean) * (v - mean);
  sd = std::sqrt(sd / n);
  const double floor_sd = options.min_sd_log_hz;
  // EM finds a local optimum; with unequal clusters (Fig. 2: ~9 slow for every fast one) a
  // single quantile start often splits the big cluster. kGrid: every triple of start quantiles
  // from a fixed grid, a short run each, then the best one to convergence. Deterministic.
  static constexpr std::array<double, 7> kGrid = {0.1, 0.3, 0.5, 0.7, 0.85, 0.93, 0.98};
  LogFrequencyMixture best;
  bool have_best = false;
  if (options.start == MixtureStart::kQuantiles) {
    // One start from fixed quantiles: its optimum follows the data continuously, where the
    // best of many starts can jump between two optima of nearly the same likelihood.
    const std::array<double, 3> q = {1.0 / 6.0, 0.5, 5.0 / 6.0};
    for (int k = 0; k < 3; ++k) {
      best.weight[k] = 1.0 / 3.0;
      best.mean_log_hz[k] = Quantile(sorted, q[k]);
      best.sd_log_hz[k] = std::max(sd / 4.0, floor_sd);
    }
    have_best = true;
  }
  const bool grid = options.start == MixtureStart::kGrid;
  for (size_t a = 0; grid && a < kGrid.size(); ++a) {
    for (size_t b = a + 1; b < kGrid.size(); ++b) {
      for (size_t c = b + 1; c < kGrid.size(); ++c) {
        LogFrequencyMixture mix;
        const std::array<double, 3> q = {kGrid[a], kGrid[b], kGrid[c]};
        for (int k = 0; k < 3; ++k) {
          mix.weight[k] = 1.0 / 3.0;
          mix.mean_log_hz[k] = Quantile(sorted, q[k]);
          mix.sd_log_hz[k] = std::max(sd / 4.0, floor_sd);
        }
        RunEm(x, mix, std::min(options.max_iterations, 25), options.tolerance, floor_sd);
        if (!have_best || mix.log_likelihood > best.log_likelihood) {
          best = mix;
          have_best = true;
        }
      }
    }
  }
  RunEm(x, best, options.max_iterations, options.tolerance, floor_sd);
  LogFrequencyMixture& mix = best;
  // Sort components by mean (slow, medium, fast).
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return mix.mean_log_hz[a] < mix.mean_log_hz[b]; });
  LogFrequencyMixture sorted_mix = mix;
  for (int k = 0; k < 3; ++k) {
    sorted_mix.weight[k] = mix.weight[order[k]];
    sorted_mix.mean_log_hz[k] = mix.mean_log_hz[order[k]];
    sorted_mix.sd_log_hz[k] = mix.sd_log_hz[order[k]];
  }
  return sorted_mix;
}

StateThresholds ThresholdsFromMixture(const LogFrequencyMixture& mix) {
  // Between the means of components k and k+1, the point where their weighted densities are
  // equal: bisection on the sign of the log-density difference (it changes sign once there
  // when the components separate; otherwise fall back to the midpoint in log frequency).
  auto boundary = [&](int k) {
    const double lo0 = mix.mean_log_hz[k];
    const double hi0 = mix.mean_log_hz[k + 1];
    auto diff = [&](double v) {
      return std::log(mix.weight[k]) + LogNormal(v, mix.mean_log_hz[k], mix.sd_log_hz[k]) -
             std::log(mix.weight[k + 1]) -
             LogNormal(v, mix.mean_log_hz[k + 1], mix.sd_log_hz[k + 1]);
    };
    double lo = lo0, hi = hi0;
    if (!(diff(lo) > 0 && diff(hi) < 0)) return std::exp(0.5 * (lo0 + hi0));
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      (diff(mid) > 0 ? lo : hi) = mid;
    }
    return std::exp(0.5 * (lo + hi));
  };
  return StateThresholds{boundary(0), boundary(1)};
}

Result<StateThresholds> FitStateThresholds(const std::vector<double>& frequencies_hz,
                                           const MixtureOptions& options) {
  HW_ASSIGN_OR_RETURN(LogFrequencyMixture mix, FitLogFrequencyMixture(frequencies_hz, options));
  return ThresholdsFromMixture(mix);
}

}  // namespace headwarp::motion
