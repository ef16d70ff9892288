// Statistics for paired-preference tests: exact binomial test, Wilson interval,
// Bradley–Terry strengths. Pure functions of counts; analysis.h applies them to answers.
//
//  - BinomialTwoSidedP: exact two-sided test of k successes in n trials against p0, summing
//    the probabilities of all outcomes no more likely than the observed one (the definition R's
//    binom.test uses); for p0 = 0.5 this is min(1, 2·P(X <= min(k, n-k))).
//  - WilsonInterval: Wilson's score interval (Wilson 1927) for a proportion k/n:
//      centre = (p̂ + z²/2n) / (1 + z²/n),  half = z/(1 + z²/n) · sqrt(p̂(1-p̂)/n + z²/4n²).
//  - BradleyTerry: maximum-likelihood strengths π with P(i beats j) = π_i / (π_i + π_j),
//    fitted by Hunter's (2004) MM iteration π_i ← W_i / Σ_j n_ij / (π_i + π_j).
#pragma once

#include <vector>

namespace headwarp::study {

// z for a two-sided 95 % interval: the 0.975 quantile of the standard normal.
inline constexpr double kZ95 = 1.959963984540054;

// P-value of observing k of n against p0 (0 < p0 < 1); 1 when n == 0.
double BinomialTwoSidedP(int k, int n, double p0 = 0.5);
// P(X = k) for X ~ Binomial(n, p), computed in logs.
double BinomialPmf(int k, int n, double p);

struct Interval {
  double lo = 0;
  double hi = 1;
};
// [0, 1] when n == 0.
Interval WilsonInterval(int k, int n, double z = kZ95);

struct BradleyTerryFit {
  std::vector<double> strength;      // π, normalised to geometric mean 1
  std::vector<double> log_strength;  // log π, mean 0
  int iterations = 0;
  bool converged = false;
  // True when some system won or lost every comparison: the MLE is then at infinity, so the
  // fit adds `prior_wins` pseudo-wins each way to every compared pair.
  bool regularised = false;
};
// wins[i][j]: how often i was preferred to j (a tie may add 0.5 to both). Square, zero
// diagonal.
BradleyTerryFit BradleyTerry(const std::vector<std::vector<double>>& wins, double prior_wins = 0.5,
                             int max_iterations = 10000, double tolerance = 1e-12);

}  // namespace headwarp::study
