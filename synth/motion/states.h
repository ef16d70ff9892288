// The three motion states (slow / medium / fast) of the template-warping model (paper §2.1,
// Fig. 2): a partition of the template-frequency axis by two thresholds.
//
// Two ways to get the thresholds:
//   - FitStateThresholds: a 3-component Gaussian mixture on log(frequency) fitted by EM, each
//     threshold the frequency between two adjacent components' means where their weighted
//     densities are equal (the Bayes decision boundary). Two deterministic starts
//     (MixtureOptions::start): kGrid, short runs from every triple of a fixed grid of start
//     quantiles and the most likely one to convergence (the best optimum found, which can
//     jump between two nearly equally likely optima when the data change a little); or
//     kQuantiles, one run from the 1/6, 1/2, 5/6 quantiles (a local optimum that moves
//     continuously with the data: the stable choice for leave-one-out comparisons);
//   - HadarThresholds: Hadar et al. 1983 bands, slow 0.2-1.8 Hz, ordinary 1.9-3.6 Hz, rapid
//     3.7-7.0 Hz (docs/references.md §1.4), split at the midpoints of the gaps: 1.85 and 3.65 Hz.
// The frequency is TemplateFrequencyHz of the shape in use (1/(4d) for Eq. 18, 1/(2d) for the
// half-cycle shapes): thresholds only make sense together with that shape.
#pragma once

#include <array>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace headwarp::motion {

enum class MotionState { kSlow = 0, kMedium = 1, kFast = 2 };
std::string_view MotionStateName(MotionState state);  // "slow", "medium", "fast"

struct StateThresholds {
  double slow_medium_hz = 1.85;  // f < slow_medium_hz: slow
  double medium_fast_hz = 3.65;  // slow_medium_hz <= f < medium_fast_hz: medium; else fast
};

StateThresholds HadarThresholds();
MotionState StateOf(double frequency_hz, const StateThresholds& thresholds);

// A 1-D Gaussian mixture (on log frequency, natural log of Hz), components sorted by mean.
struct LogFrequencyMixture {
  std::array<double, 3> weight{};
  std::array<double, 3> mean_log_hz{};
  std::array<double, 3> sd_log_hz{};
  double log_likelihood = 0;  // total, at convergence
  int iterations = 0;
};

enum class MixtureStart {
  kGrid,       // best of short runs from a grid of start quantiles (highest likelihood found)
  kQuantiles,  // a single run from the 1/6, 1/2, 5/6 quantiles (stable under small changes)
};

struct MixtureOptions {
  MixtureStart start = MixtureStart::kGrid;
  int max_iterations = 500;
  double tolerance = 1e-9;      // stop when the mean log-likelihood per point changes less
  double min_sd_log_hz = 0.02;  // variance floor, so a component cannot collapse on one value
};

// EM fit; needs >= 6 finite positive frequencies (else InvalidInput).
Result<LogFrequencyMixture> FitLogFrequencyMixture(const std::vector<double>& frequencies_hz,
                                                   const MixtureOptions& options = {});
// Thresholds where adjacent components' weighted densities cross (between their means;
// the geometric mean of the means' frequencies if they do not cross there).
StateThresholds ThresholdsFromMixture(const LogFrequencyMixture& mixture);
Result<StateThresholds> FitStateThresholds(const std::vector<double>& frequencies_hz,
                                           const MixtureOptions& options = {});

// Counts per state.
std::array<int64_t, 3> CountStates(const std::vector<double>& frequencies_hz,
                                   const StateThresholds& thresholds);

}  // namespace headwarp::motion
