#include "synth/features/pitch_nccf.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "core/check.h"

namespace headwarp::features {
namespace {

constexpr double kDcPole = 0.995;  // ~13 Hz at 16 kHz
constexpr int kDecimationHalfTaps = 16;

// A signal with `pad` mirrored samples on each side, so correlation windows near the ends
// need no bounds checks.
struct Padded {
  std::vector<float> x;
  int64_t pad = 0;
  int64_t size = 0;  // samples of the signal itself

  const float* at(int64_t index) const { return x.data() + pad + index; }
  void MirrorPads() {
    for (int64_t i = 1; i <= pad; ++i) {
      x[pad - i] = x[pad + MirrorIndex(-i, size)];
      x[pad + size - 1 + i] = x[pad + MirrorIndex(size - 1 + i, size)];
    }
  }
};

Padded MakePadded(int64_t size, int64_t pad) {
  Padded p;
  p.pad = pad;
  p.size = size;
  p.x.assign(static_cast<size_t>(size + 2 * pad), 0.0f);
  return p;
}

// Prefix sums of squares over one frame's span of a Padded signal, for window energies in
// O(1). Local (per frame) rather than global: exact cancellation-free sums on long inputs.
class LocalEnergy {
 public:
  void Build(const Padded& p, int64_t first, int64_t count) {
    first_ = first;
    prefix_.resize(static_cast<size_t>(count + 1));
    const float* x = p.at(first);
    double acc = 0.0;
    prefix_[0] = 0.0;
    for (int64_t i = 0; i < count; ++i) {
      acc += static_cast<double>(x[i]) * x[i];
      prefix_[static_cast<size_t>(i + 1)] = acc;
    }
  }
  double Energy(int64_t first, int64_t count) const {
    const int64_t k = first - first_;
    HW_CHECK(k >= 0 && k + count + 1 <= static_cast<int64_t>(prefix_.size()));
    return prefix_[static_cast<size_t>(k + count)] - prefix_[static_cast<size_t>(k)];
  }

 private:
  int64_t first_ = 0;
  std::vector<double> prefix_;
};

// Dot product with eight interleaved partial sums (GCC/Clang vector extension: two 4-wide
// lanes), the tracker's inner loop. The summation order is fixed, so results do not depend
// on the machine's vector width.
float Dot(const float* a, const float* b, int n) {
  typedef float V4 __attribute__((vector_size(16)));
  V4 acc0 = {0, 0, 0, 0}, acc1 = {0, 0, 0, 0};
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    V4 a0, a1, b0, b1;
    std::memcpy(&a0, a + i, sizeof(V4));
    std::memcpy(&a1, a + i + 4, sizeof(V4));
    std::memcpy(&b0, b + i, sizeof(V4));
    std::memcpy(&b1, b + i + 4, sizeof(V4));
    acc0 += a0 * b0;
    acc1 += a1 * b1;
  }
  const V4 acc = acc0 + acc1;
  float s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
  for (; i < n; ++i) s += a[i] * b[i];
  return s;
}

// NCCF of two `w`-sample windows `lag` apart, centred on sample `centre`.
double Nccf(const Padded& p, const LocalEnergy& energy, int64_t centre, int lag, int w,
            double eps) {
  const int64_t first = centre - w / 2 - lag / 2;
  const double dot = Dot(p.at(first), p.at(first + lag), w);
  const double e = energy.Energy(first, w) * energy.Energy(first + lag, w);
  return dot / std::sqrt(e + eps);
}

// First sample and length of the span that every window of Nccf(centre, lag <= max_lag)
// lies in.
int64_t SpanFirst(int64_t centre, int w, int max_lag) { return centre - w / 2 - max_lag / 2 - 1; }
int64_t SpanLength(int w, int max_lag) { return w + max_lag + 4; }

double ParabolicOffset(double a, double b, double c) {
  const double den = a - 2.0 * b + c;
  if (den >= 0.0) return 0.0;
  return std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
}

struct Candidate {
  double f0_hz;
  double nccf;
  double lag16;
  double log_f0 = 0.0;
};

// The tracker; when `owned` is the storage of `samples`, it is freed as soon as the padded
// copy is made (an hour at 16 kHz is 230 MB a buffer).
NccfPitch Track(std::span<const float> samples, std::vector<float>* owned,
                const FrameGeometry& geometry, const NccfPitchOptions& options) {
  const int64_t num_frames = NumFeatureFrames(static_cast<int64_t>(samples.size()), geometry);
  NccfPitch out;
  out.f0_hz.assign(static_cast<size_t>(num_frames), 0.0);
  out.periodicity.assign(static_cast<size_t>(num_frames), 0.0);
  if (num_frames == 0) {
    if (owned != nullptr) std::vector<float>().swap(*owned);
    return out;
  }
  HW_CHECK_EQ(geometry.sample_rate_hz, 16000.0);
  HW_CHECK_EQ(geometry.hop_samples % 2, 0);
  HW_CHECK(options.f0_min_hz > 0 && options.f0_max_hz > options.f0_min_hz);
  const double fs = geometry.sample_rate_hz;
  const double fs8 = fs / 2.0;
  const int64_t n = static_cast<int64_t>(samples.size());

  const int min_lag8 = std::max(2, static_cast<int>(std::floor(fs8 / options.f0_max_hz)));
  const int max_lag8 = static_cast<int>(std::ceil(fs8 / options.f0_min_hz));
  const int w8 = std::max(8, static_cast<int>(std::lround(options.window_s * fs8)));
  const int w16 = 2 * w8;
  const int max_lag16 = 2 * max_lag8 + 4;

  // 1. DC blocking, written straight into the padded 16 kHz buffer.
  // The padding covers the correlation spans, the decimation filter and the frame-energy window.
  const int64_t pad16 = std::max<int64_t>(w16 / 2 + max_lag16 + kDecimationHalfTaps + 8,
                                          geometry.window_samples / 2 + 8);
  Padded p16 = MakePadded(n, pad16);
  {
    float* y = p16.x.data() + p16.pad;
    if (options.dc_block) {
      double prev_x = samples[0], prev_y = 0.0;
      for (int64_t i = 0; i < n; ++i) {
        const double v = samples[i] - prev_x + kDcPole * prev_y;
        prev_x = samples[i];
        prev_y = v;
        y[i] = static_cast<float>(v);
      }
    } else {
      std::copy(samples.begin(), samples.end(), y);
    }
    p16.MirrorPads();
  }
  if (owned != nullptr) {
    samples = {};
    std::vector<float>().swap(*owned);
  }
  // 2. Low-pass (Hamming-windowed sinc, cut-off 3.6 kHz) and decimation by 2.
  const int64_t n8 = (n + 1) / 2;
  Padded p8 = MakePadded(n8, w8 / 2 + max_lag8 + 8);
  {
    float h[2 * kDecimationHalfTaps + 1];
    const double fc = 3600.0 / fs;
    double sum = 0.0;
    for (int k = -kDecimationHalfTaps; k <= kDecimationHalfTaps; ++k) {
      const double sinc =
          k == 0 ? 2.0 * fc : std::sin(2.0 * std::numbers::pi * fc * k) / (std::numbers::pi * k);
      const double w = 0.54 + 0.46 * std::cos(std::numbers::pi * k / kDecimationHalfTaps);
      h[k + kDecimationHalfTaps] = static_cast<float>(sinc * w);
      sum += sinc * w;
    }
    for (float& v : h) v = static_cast<float>(v / sum);
    float* y8 = p8.x.data() + p8.pad;
    // The padding of p16 (mirrored) covers the filter's reach at both ends.
    for (int64_t m = 0; m < n8; ++m) {
      y8[m] = Dot(h, p16.at(2 * m - kDecimationHalfTaps), 2 * kDecimationHalfTaps + 1);
    }
    p8.MirrorPads();
  }
  // Silence guard: windows quieter than about -100 dBFS correlate to ~0, not to noise.
  const double eps8 = std::pow(w8 * 1e-10, 2.0);
  const double eps16 = std::pow(w16 * 1e-10, 2.0);

  // Frame energies (dB) on the 16 kHz analysis window, for the voicing cost.
  std::vector<double> energy_db(static_cast<size_t>(num_frames));
  for (int64_t t = 0; t < num_frames; ++t) {
    const float* x = p16.at(FirstSampleOfFrame(t, geometry));
    const int len = static_cast<int>(geometry.window_samples);
    const double e = Dot(x, x, len) / static_cast<double>(len);
    energy_db[t] = 10.0 * std::log10(e + 1e-20);
  }
  std::vector<double> sorted = energy_db;
  const size_t q = static_cast<size_t>(0.95 * static_cast<double>(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<int64_t>(q), sorted.end());
  const double loud_db = sorted[q];

  // 3-4. Candidates per frame.
  const int num_lags = max_lag8 - min_lag8 + 3;
  std::vector<double> phi(static_cast<size_t>(num_lags));
  std::vector<std::vector<Candidate>> cands(static_cast<size_t>(num_frames));
  LocalEnergy energy8, energy16;
  for (int64_t t = 0; t < num_frames; ++t) {
    const int64_t c8 = CentreSampleOfFrame(t, geometry) / 2;
    energy8.Build(p8, SpanFirst(c8, w8, max_lag8 + 1), SpanLength(w8, max_lag8 + 1));
    double frame_max = 0.0;
    for (int j = 0; j < num_lags; ++j) {
      phi[j] = Nccf(p8, energy8, c8, min_lag8 - 1 + j, w8, eps8);
    }
    for (int j = 1; j + 1 < num_lags; ++j) frame_max = std::max(frame_max, phi[j]);
    const double threshold =
        std::max(options.min_candidate_nccf, options.candidate_threshold * frame_max);
    std::vector<Candidate>& list = cands[t];
    for (int j = 1; j + 1 < num_lags; ++j) {
      if (phi[j] < threshold || phi[j] < phi[j - 1] || phi[j] < phi[j + 1]) continue;
      const double lag8 = min_lag8 - 1 + j + ParabolicOffset(phi[j - 1], phi[j], phi[j + 1]);
      list.push_back({0.0, phi[j], 2.0 * lag8});
    }
    if (list.empty()) continue;
    // Strongest first after the lag bias, so that with many near-equal peaks (a strictly
    // periodic signal peaks at every multiple of its period) the true period is kept.
    const double lag_scale = options.lag_weight / (2.0 * max_lag8);
    std::sort(list.begin(), list.end(), [&](const Candidate& a, const Candidate& b) {
      return a.nccf * (1.0 - lag_scale * a.lag16) > b.nccf * (1.0 - lag_scale * b.lag16);
    });
    if (static_cast<int>(list.size()) > options.max_candidates) {
      list.resize(static_cast<size_t>(options.max_candidates));
    }
    const int64_t c16 = CentreSampleOfFrame(t, geometry);
    energy16.Build(p16, SpanFirst(c16, w16, max_lag16), SpanLength(w16, max_lag16));
    for (Candidate& cand : list) {
      const int centre_lag = static_cast<int>(std::lround(cand.lag16));
      // The 8 kHz vertex is within a sample of the 16 kHz peak: +-2 lags cover it with a
      // neighbour on each side for the parabola.
      double r[5];
      for (int d = -2; d <= 2; ++d) {
        const int lag = std::clamp(centre_lag + d, 2, max_lag16);
        r[d + 2] = Nccf(p16, energy16, c16, lag, w16, eps16);
      }
      int best = 1;
      for (int d = 2; d <= 3; ++d) {
        if (r[d] > r[best]) best = d;
      }
      const double lag =
          centre_lag + (best - 2) + ParabolicOffset(r[best - 1], r[best], r[best + 1]);
      cand.lag16 = lag;
      cand.nccf = std::clamp(r[best], 0.0, 1.0);
      cand.f0_hz = fs / lag;
      cand.log_f0 = std::log(cand.f0_hz);
    }
    double best_phi = 0.0;
    for (const Candidate& cand : list) best_phi = std::max(best_phi, cand.nccf);
    out.periodicity[t] = best_phi;
  }

  // The signal is not needed past the candidates.
  p16 = Padded();
  p8 = Padded();

  // 5. Viterbi: state 0 = unvoiced, state k >= 1 = candidate k - 1. Costs of the previous and
  // the current frame only; back pointers for every frame.
  const double max_lag16d = fs / options.f0_min_hz;
  std::vector<double> cost_prev, cost_cur;
  std::vector<std::vector<int>> back(static_cast<size_t>(num_frames));
  auto local = [&](int64_t t, std::vector<double>* lc) {
    const std::vector<Candidate>& list = cands[t];
    lc->assign(list.size() + 1, 0.0);
    const double quiet = std::clamp((loud_db - energy_db[t]) / options.energy_range_db, 0.0, 1.0);
    (*lc)[0] = options.voicing_bias + out.periodicity[t] - options.energy_weight * quiet;
    for (size_t k = 0; k < list.size(); ++k) {
      (*lc)[k + 1] = 1.0 - list[k].nccf * (1.0 - options.lag_weight * list[k].lag16 / max_lag16d);
    }
  };
  std::vector<double> lc;
  local(0, &lc);
  cost_cur = lc;
  back[0].assign(lc.size(), -1);
  for (int64_t t = 1; t < num_frames; ++t) {
    // Voicing starts where the energy rises and stops where it falls: the change over the
    // 30 ms around the boundary between frames t - 1 and t makes that transition cheaper.
    const double rise_db =
        energy_db[std::min(t + 1, num_frames - 1)] - energy_db[std::max<int64_t>(t - 2, 0)];
    auto edge_cost = [&](double change_db) {
      const double m = options.transition_floor;
      return options.transition_cost *
             (m + (1.0 - m) * std::exp(-std::max(0.0, change_db) / options.transition_change_db));
    };
    const double onset_cost = edge_cost(rise_db);
    const double offset_cost = edge_cost(-rise_db);
    local(t, &lc);
    const std::vector<Candidate>& cur = cands[t];
    const std::vector<Candidate>& prev = cands[t - 1];
    std::swap(cost_prev, cost_cur);
    const std::vector<double>& pc = cost_prev;
    cost_cur.assign(lc.size(), 0.0);
    back[t].assign(lc.size(), 0);
    for (size_t k = 0; k < lc.size(); ++k) {
      double best = std::numeric_limits<double>::infinity();
      int arg = 0;
      for (size_t j = 0; j < pc.size(); ++j) {
        double trans = 0.0;
        if (k == 0 && j == 0) {
          trans = 0.0;
        } else if (k == 0) {
          trans = offset_cost;
        } else if (j == 0) {
          trans = onset_cost;
        } else {
          trans = options.frequency_weight * std::abs(cur[k - 1].log_f0 - prev[j - 1].log_f0);
        }
        const double c = pc[j] + trans;
        if (c < best) {
          best = c;
          arg = static_cast<int>(j);
        }
      }
      cost_cur[k] = best + lc[k];
      back[t][k] = arg;
    }
  }
  int state =
      static_cast<int>(std::min_element(cost_cur.begin(), cost_cur.end()) - cost_cur.begin());
  for (int64_t t = num_frames - 1; t >= 0; --t) {
    if (state > 0) out.f0_hz[t] = cands[t][state - 1].f0_hz;
    state = back[t][state];
  }

  // 6. Run-edge extension: a voiced run continues into an unvoiced neighbour (up to
  // extend_frames frames) while that frame has a candidate within extend_tolerance of the
  // run's edge F0 and at least extend_nccf correlation. Voicing onsets and offsets are weak
  // and short; continuity with an established F0 is better evidence there than the
  // frame's own periodicity, which the Viterbi costs judge in isolation.
  if (options.extend_frames > 0) {
    auto continue_run = [&](int64_t from, int64_t dir) {
      double f = out.f0_hz[from];
      for (int k = 1; k <= options.extend_frames; ++k) {
        const int64_t t = from + dir * k;
        if (t < 0 || t >= num_frames || out.f0_hz[t] > 0.0) return;
        const Candidate* match = nullptr;
        for (const Candidate& cand : cands[t]) {
          if (cand.nccf >= options.extend_nccf &&
              std::abs(cand.log_f0 - std::log(f)) <= options.extend_tolerance &&
              (match == nullptr || cand.nccf > match->nccf)) {
            match = &cand;
          }
        }
        if (match == nullptr) return;
        out.f0_hz[t] = match->f0_hz;
        f = match->f0_hz;
      }
    };
    const std::vector<double> decided = out.f0_hz;
    for (int64_t t = 0; t < num_frames; ++t) {
      if (decided[t] <= 0.0) continue;
      if (t > 0 && decided[t - 1] <= 0.0) continue_run(t, -1);
      if (t + 1 < num_frames && decided[t + 1] <= 0.0) continue_run(t, +1);
    }
  }
  return out;
}

}  // namespace

NccfPitch TrackPitchNccf(std::span<const float> samples, const FrameGeometry& geometry,
                         const NccfPitchOptions& options) {
  return Track(samples, nullptr, geometry, options);
}

NccfPitch TrackPitchNccf(std::vector<float>&& samples, const FrameGeometry& geometry,
                         const NccfPitchOptions& options) {
  return Track(samples, &samples, geometry, options);
}

}  // namespace headwarp::features
