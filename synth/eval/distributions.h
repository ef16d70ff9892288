// Distributions of scalar measures and distances between them: histograms, quantiles,
// summaries, the 1-D Wasserstein distance and the Jensen-Shannon divergence.
//
// These compare a synthesised motion's measures (template frequency and amplitude for the
// paper's Fig. 3, angular speed / acceleration / jerk, ...) with natural motion's. Inputs are
// plain samples (any unit; the caller keeps the unit in its names); every function here is
// deterministic and allocation-light. Non-finite samples are a caller bug (HW_CHECK).
//
//   Histogram h = MakeHistogram(values, {.lo = 0, .hi = 10, .num_bins = 50});
//   double w = Wasserstein1(synth_speed, natural_speed);     // same unit as the samples
//   double js = JensenShannonSamples(synth_speed, natural_speed, 50);   // bits, in [0, 1]
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace headwarp::eval {

struct HistogramOptions {
  double lo = 0.0;    // left edge of the first bin (sample unit)
  double hi = 1.0;    // right edge of the last bin; must exceed lo
  int num_bins = 50;  // equal-width bins, >= 1
};

// Equal-width bins on [lo, hi). A sample equal to hi goes into the last bin; samples outside
// [lo, hi] are counted in `below` / `above`, never silently dropped or clamped into a bin.
struct Histogram {
  double lo = 0.0;
  double hi = 1.0;
  std::vector<double> counts;  // one per bin
  int64_t below = 0;
  int64_t above = 0;

  int num_bins() const { return static_cast<int>(counts.size()); }
  double bin_width() const { return (hi - lo) / static_cast<double>(counts.size()); }
  double BinCenter(int i) const { return lo + (i + 0.5) * bin_width(); }
  double total_in_range() const;
  // counts / (total_in_range * bin_width): integrates to 1 over [lo, hi]; all zero if empty.
  std::vector<double> Density() const;
  // counts / total_in_range (sums to 1); all zero if empty.
  std::vector<double> Probabilities() const;
};

Histogram MakeHistogram(std::span<const double> values, const HistogramOptions& options);

// The p-quantile (p in [0, 1]) by linear interpolation between order statistics (Hyndman &
// Fan type 7, NumPy's default). Empty input gives NaN.
double Quantile(std::span<const double> values, double p);
std::vector<double> Quantiles(std::span<const double> values, std::span<const double> probs);

struct Summary {
  int64_t count = 0;
  double mean = 0.0;
  double sd = 0.0;  // population standard deviation (divides by count)
  double min = 0.0;
  double max = 0.0;
  double p05 = 0.0, p25 = 0.0, p50 = 0.0, p75 = 0.0, p95 = 0.0;
};
// NaN everywhere except count for empty input.
Summary Summarize(std::span<const double> values);

// 1-D Wasserstein-1 (earth mover's) distance between the empirical distributions of `a` and
// `b`: the integral of |F_a(x) - F_b(x)| dx. Exact for any sizes (O((n+m) log(n+m))). Same
// unit as the samples. NaN when either is empty.
double Wasserstein1(std::span<const double> a, std::span<const double> b);

// Jensen-Shannon divergence in bits (log base 2, so in [0, 1]) between two probability
// vectors of the same length (each normalised here; all-zero vectors give NaN).
double JensenShannon(std::span<const double> p, std::span<const double> q);
// Between two histograms with identical bins (HW_CHECK); out-of-range counts are ignored.
double JensenShannon(const Histogram& p, const Histogram& q);
// Histograms of both sample sets over their common range [min, max] with `num_bins` bins,
// then JensenShannon. NaN when either is empty; 0 when all samples are one value in both.
double JensenShannonSamples(std::span<const double> a, std::span<const double> b,
                            int num_bins = 50);
// Jensen-Shannon divergence (bits) on `num_bins` bins that are equally probable under
// `reference`: the interior edges are its type-7 quantiles at k / num_bins, the outer bins
// open-ended, a sample equal to an edge goes into the lower bin. Unlike equal-width bins
// over the common range, this does not lump a heavy-tailed measure (jerk spans orders of
// magnitude) into the first bin, and it is unchanged by any increasing transform of both
// sample sets. NaN when either is empty.
double JensenShannonQuantileBins(std::span<const double> reference, std::span<const double> other,
                                 int num_bins = 20);

}  // namespace headwarp::eval
