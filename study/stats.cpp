#include "study/stats.h"

#include <algorithm>
#include <cmath>

#include "core/check.h"

namespace headwarp::study {

double BinomialPmf(int k, int n, double p) {
  if (k < 0 || k > n) return 0.0;
  if (p <= 0) return k == 0 ? 1.0 : 0.0;
  if (p >= 1) return k == n ? 1.0 : 0.0;
  const double log_choose = std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
  return std::exp(log_choose + k * std::log(p) + (n - k) * std::log1p(-p));
}

double BinomialTwoSidedP(int k, int n, double p0) {
  HW_CHECK(n >= 0 && k >= 0 && k <= n) << "k=" << k << " n=" << n;
  HW_CHECK(p0 > 0 && p0 < 1) << "p0=" << p0;
  if (n == 0) return 1.0;
  if (p0 == 0.5) {
    // Symmetric: both tails are equally likely, so sum the smaller tail exactly and double.
    const int lo = std::min(k, n - k);
    if (2 * lo == n) return 1.0;
    double tail = 0;
    if (n <= 1000) {
      // C(n, i) / 2^n by the recurrence t_{i+1} = t_i (n - i) / (i + 1) from the exact
      // t_0 = 2^-n: exact while the coefficients fit in 53 bits, a few ulps beyond.
      double t = std::ldexp(1.0, -n);
      for (int i = 0; i <= lo; ++i) {
        tail += t;
        t = t * (n - i) / (i + 1);
      }
    } else {
      for (int i = 0; i <= lo; ++i) tail += BinomialPmf(i, n, 0.5);
    }
    return std::min(1.0, 2.0 * tail);
  }
  // Outcomes no more likely than the observed one; the relative slack absorbs rounding so that
  // outcomes exactly as likely count (as R's binom.test does with 1 + 1e-7).
  const double observed = BinomialPmf(k, n, p0) * (1 + 1e-7);
  double total = 0;
  for (int i = 0; i <= n; ++i) {
    const double q = BinomialPmf(i, n, p0);
    if (q <= observed) total += q;
  }
  return std::min(1.0, total);
}

Interval WilsonInterval(int k, int n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double nn = n;
  const double p = k / nn;
  const double z2 = z * z;
  const double denom = 1 + z2 / nn;
  const double centre = (p + z2 / (2 * nn)) / denom;
  const double half = z / denom * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  // At k = 0 (k = n) the bound is exactly 0 (1); rounding would leave ~1e-17.
  return {k == 0 ? 0.0 : std::max(0.0, centre - half), k == n ? 1.0 : std::min(1.0, centre + half)};
}

BradleyTerryFit BradleyTerry(const std::vector<std::vector<double>>& wins_in, double prior_wins,
                             int max_iterations, double tolerance) {
  const size_t m = wins_in.size();
  BradleyTerryFit fit;
  fit.strength.assign(m, 1.0);
  fit.log_strength.assign(m, 0.0);
  if (m == 0) return fit;
  std::vector<std::vector<double>> w = wins_in;
  // Without regularisation the MLE exists only if every system both won and lost something.
  bool needs_prior = false;
  for (size_t i = 0; i < m; ++i) {
    double won = 0, lost = 0;
    for (size_t j = 0; j < m; ++j) {
      if (i == j) continue;
      won += w[i][j];
      lost += w[j][i];
    }
    if (won <= 0 || lost <= 0) needs_prior = true;
  }
  if (needs_prior) {
    fit.regularised = true;
    for (size_t i = 0; i < m; ++i) {
      for (size_t j = 0; j < m; ++j) {
        if (i != j && (wins_in[i][j] + wins_in[j][i]) > 0) w[i][j] += prior_wins;
      }
    }
  }
  std::vector<double> pi(m, 1.0);
  for (int it = 1; it <= max_iterations; ++it) {
    double change = 0;
    for (size_t i = 0; i < m; ++i) {
      double won = 0, denom = 0;
      for (size_t j = 0; j < m; ++j) {
        if (i == j) continue;
        const double n_ij = w[i][j] + w[j][i];
        if (n_ij <= 0) continue;
        won += w[i][j];
        denom += n_ij / (pi[i] + pi[j]);
      }
      const double next = denom > 0 ? won / denom : pi[i];
      change = std::max(change, std::abs(std::log(next) - std::log(pi[i])));
      pi[i] = next;
    }
    // Normalise to geometric mean 1 (strengths are defined up to a common factor).
    double mean_log = 0;
    for (const double v : pi) mean_log += std::log(v);
    mean_log /= static_cast<double>(m);
    for (double& v : pi) v /= std::exp(mean_log);
    fit.iterations = it;
    if (change < tolerance) {
      fit.converged = true;
      break;
    }
  }
  fit.strength = pi;
  for (size_t i = 0; i < m; ++i) fit.log_strength[i] = std::log(pi[i]);
  return fit;
}

}  // namespace headwarp::study
