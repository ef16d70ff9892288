#include "synth/eval/distributions.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/check.h"

namespace headwarp::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckFinite(std::span<const double> values) {
  for (double v : values) HW_CHECK(std::isfinite(v)) << "non-finite sample " << v;
}

std::vector<double> Sorted(std::span<const double> values) {
  CheckFinite(values);
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  return sorted;
}

double SortedQuantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  HW_CHECK(p >= 0.0 && p <= 1.0) << "quantile probability " << p;
  const double pos = p * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = pos - static_cast<double>(lo);
  return sorted[lo] + frac * (sorted[hi] - sorted[lo]);
}

}  // namespace

double Histogram::total_in_range() const {
  return std::accumulate(counts.begin(), counts.end(), 0.0);
}

std::vector<double> Histogram::Density() const {
  std::vector<double> out = Probabilities();
  const double w = bin_width();
  for (double& v : out) v /= w;
  return out;
}

std::vector<double> Histogram::Probabilities() const {
  std::vector<double> out(counts.size(), 0.0);
  const double total = total_in_range();
  if (total <= 0.0) return out;
  for (size_t i = 0; i < counts.size(); ++i) out[i] = counts[i] / total;
  return out;
}

Histogram MakeHistogram(std::span<const double> values, const HistogramOptions& options) {
  HW_CHECK(options.num_bins >= 1) << "num_bins " << options.num_bins;
  HW_CHECK(options.hi > options.lo)
      << "histogram range [" << options.lo << ", " << options.hi << "]";
  CheckFinite(values);
  Histogram h;
  h.lo = options.lo;
  h.hi = options.hi;
  h.counts.assign(static_cast<size_t>(options.num_bins), 0.0);
  const double scale = options.num_bins / (options.hi - options.lo);
  for (double v : values) {
    if (v < options.lo) {
      ++h.below;
    } else if (v > options.hi) {
      ++h.above;
    } else {
      auto bin = static_cast<int64_t>((v - options.lo) * scale);
      bin = std::clamp<int64_t>(bin, 0, options.num_bins - 1);  // v == hi -> last bin
      h.counts[static_cast<size_t>(bin)] += 1.0;
    }
  }
  return h;
}

double Quantile(std::span<const double> values, double p) {
  return SortedQuantile(Sorted(values), p);
}

std::vector<double> Quantiles(std::span<const double> values, std::span<const double> probs) {
  const std::vector<double> sorted = Sorted(values);
  std::vector<double> out;
  out.reserve(probs.size());
  for (double p : probs) out.push_back(SortedQuantile(sorted, p));
  return out;
}

Summary Summarize(std::span<const double> values) {
  Summary s;
  s.count = static_cast<int64_t>(values.size());
  if (values.empty()) {
    s.mean = s.sd = s.min = s.max = s.p05 = s.p25 = s.p50 = s.p75 = s.p95 = kNaN;
    return s;
  }
  const std::vector<double> sorted = Sorted(values);
  // Two-pass mean and variance: exact enough for millions of samples of any offset.
  double sum = 0.0;
  for (double v : sorted) sum += v;
  s.mean = sum / static_cast<double>(sorted.size());
  double ss = 0.0;
  for (double v : sorted) ss += (v - s.mean) * (v - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(sorted.size()));
  s.min = sorted.front();
  s.max = sorted.back();
  s.p05 = SortedQuantile(sorted, 0.05);
  s.p25 = SortedQuantile(sorted, 0.25);
  s.p50 = SortedQuantile(sorted, 0.50);
  s.p75 = SortedQuantile(sorted, 0.75);
  s.p95 = SortedQuantile(sorted, 0.95);
  return s;
}

double Wasserstein1(std::span<const double> a, std::span<const double> b) {
  if (a.empty() || b.empty()) return kNaN;
  const std::vector<double> sa = Sorted(a);
  const std::vector<double> sb = Sorted(b);
  // Sweep the merged sample points; between consecutive points both empirical CDFs are
  // constant, so the integral is a sum of |F_a - F_b| * gap.
  const double na = static_cast<double>(sa.size());
  const double nb = static_cast<double>(sb.size());
  size_t i = 0, j = 0;
  double x_prev = std::min(sa.front(), sb.front());
  double distance = 0.0;
  while (i < sa.size() || j < sb.size()) {
    double x;
    if (j >= sb.size() || (i < sa.size() && sa[i] <= sb[j])) {
      x = sa[i];
    } else {
      x = sb[j];
    }
    const double fa = static_cast<double>(i) / na;
    const double fb = static_cast<double>(j) / nb;
    distance += std::abs(fa - fb) * (x - x_prev);
    while (i < sa.size() && sa[i] == x) ++i;
    while (j < sb.size() && sb[j] == x) ++j;
    x_prev = x;
  }
  return distance;
}

double JensenShannon(std::span<const double> p, std::span<const double> q) {
  HW_CHECK_EQ(p.size(), q.size());
  double sp = 0.0, sq = 0.0;
  for (size_t i = 0; i < p.size(); ++i) {
    HW_CHECK(p[i] >= 0.0 && q[i] >= 0.0) << "negative probability";
    sp += p[i];
    sq += q[i];
  }
  if (sp <= 0.0 || sq <= 0.0) return kNaN;
  double js = 0.0;
  for (size_t i = 0; i < p.size(); ++i) {
    const double pi = p[i] / sp, qi = q[i] / sq;
    const double mi = 0.5 * (pi + qi);
    // 0 log 0 = 0; mi > 0 whenever pi > 0 or qi > 0.
    if (pi > 0.0) js += 0.5 * pi * std::log2(pi / mi);
    if (qi > 0.0) js += 0.5 * qi * std::log2(qi / mi);
  }
  return std::clamp(js, 0.0, 1.0);
}

double JensenShannon(const Histogram& p, const Histogram& q) {
  HW_CHECK(p.lo == q.lo && p.hi == q.hi && p.num_bins() == q.num_bins())
      << "Jensen-Shannon needs identical bins";
  return JensenShannon(p.counts, q.counts);
}

double JensenShannonSamples(std::span<const double> a, std::span<const double> b, int num_bins) {
  if (a.empty() || b.empty()) return kNaN;
  CheckFinite(a);
  CheckFinite(b);
  const auto [amin, amax] = std::minmax_element(a.begin(), a.end());
  const auto [bmin, bmax] = std::minmax_element(b.begin(), b.end());
  const double lo = std::min(*amin, *bmin);
  const double hi = std::max(*amax, *bmax);
  if (hi <= lo) return 0.0;  // one value everywhere: identical distributions
  const HistogramOptions options{.lo = lo, .hi = hi, .num_bins = num_bins};
  return JensenShannon(MakeHistogram(a, options), MakeHistogram(b, options));
}

double JensenShannonQuantileBins(std::span<const double> reference, std::span<const double> other,
                                 int num_bins) {
  HW_CHECK(num_bins >= 1) << "need at least one bin";
  if (reference.empty() || other.empty()) return kNaN;
  CheckFinite(reference);
  CheckFinite(other);
  const std::vector<double> sorted = Sorted(reference);
  std::vector<double> edges;
  for (int k = 1; k < num_bins; ++k) {
    edges.push_back(SortedQuantile(sorted, static_cast<double>(k) / num_bins));
  }
  auto counts = [&](std::span<const double> values) {
    std::vector<double> c(static_cast<size_t>(num_bins), 0.0);
    for (double v : values) {
      c[static_cast<size_t>(std::lower_bound(edges.begin(), edges.end(), v) - edges.begin())] +=
          1.0;
    }
    return c;
  };
  return JensenShannon(counts(reference), counts(other));
}

}  // namespace headwarp::eval
