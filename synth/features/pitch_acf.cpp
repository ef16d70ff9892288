#include "synth/features/pitch_acf.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "synth/features/contours.h"
#include "synth/features/fft.h"

namespace headwarp::features {
namespace {

int NextPow2(int64_t n) {
  int p = 4;
  while (p < n) p *= 2;
  return p;
}

// Parabolic-vertex offset in (-0.5, 0.5) of the peak at y[1] among y[0], y[1], y[2].
double ParabolicOffset(double a, double b, double c) {
  const double den = a - 2.0 * b + c;
  if (den >= 0.0) return 0.0;
  return std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
}

}  // namespace

AcfPitch TrackPitchAcf(std::span<const float> samples, const FrameGeometry& geometry,
                       const AcfPitchOptions& options) {
  const int64_t num_frames = NumFeatureFrames(static_cast<int64_t>(samples.size()), geometry);
  AcfPitch out;
  out.f0_hz.assign(static_cast<size_t>(num_frames), 0.0);
  out.voicing_prob.assign(static_cast<size_t>(num_frames), 0.0);
  if (num_frames == 0) return out;

  const int win = static_cast<int>(geometry.window_samples);
  const int nfft = NextPow2(win);
  const double fs = geometry.sample_rate_hz;
  const int min_lag = std::max(2, static_cast<int>(std::ceil(fs / options.max_pitch_hz)));
  const int max_lag =
      std::min(nfft / 2 - 1, static_cast<int>(std::floor(fs / options.min_pitch_hz)));
  const std::vector<double> window = HammingWindow(win);
  RealFft fft(nfft);

  std::vector<float> frame(static_cast<size_t>(win));
  std::vector<double> buf(static_cast<size_t>(nfft));
  std::vector<std::complex<double>> spec(static_cast<size_t>(fft.num_bins()));
  std::vector<std::complex<double>> tmp(static_cast<size_t>(fft.num_bins()));
  std::vector<double> acf(static_cast<size_t>(nfft));
  std::vector<double> cep(static_cast<size_t>(nfft));

  for (int64_t t = 0; t < num_frames; ++t) {
    CopyFrame(samples, t, geometry, frame);
    for (int i = 0; i < win; ++i) buf[i] = window[i] * frame[i];
    std::fill(buf.begin() + win, buf.end(), 0.0);
    fft.Forward(buf, spec);
    for (size_t k = 0; k < spec.size(); ++k) tmp[k] = std::norm(spec[k]);
    fft.Inverse(tmp, acf);
    if (!(acf[0] > 1e-20) || min_lag >= max_lag) continue;  // silence: unvoiced, voicing 0

    double best = 0.0;
    for (int k = min_lag; k <= max_lag; ++k) {
      if (acf[k] > acf[k - 1] && acf[k] >= acf[k + 1]) best = std::max(best, acf[k]);
    }
    const double voicing = std::clamp(best / acf[0], 0.0, 1.0);
    out.voicing_prob[t] = voicing;
    if (!options.compute_f0 || voicing < options.voicing_cutoff) continue;

    for (size_t k = 0; k < spec.size(); ++k) tmp[k] = std::log(std::abs(spec[k]) + 1e-12);
    fft.Inverse(tmp, cep);
    double cmax = -1e300;
    double mean_abs = 0.0;
    for (int k = min_lag; k <= max_lag; ++k) {
      cmax = std::max(cmax, cep[k]);
      mean_abs += std::abs(cep[k]);
    }
    mean_abs /= (max_lag - min_lag + 1);
    const double threshold = options.cepstrum_peak_ratio * (cmax + mean_abs);
    int peak = -1;
    for (int k = min_lag; k <= max_lag; ++k) {
      if (cep[k] > threshold && cep[k] > cep[k - 1] && cep[k] >= cep[k + 1]) {
        peak = k;
        break;
      }
    }
    if (peak < 0) {  // threshold above every peak: take the highest one
      peak = static_cast<int>(std::max_element(cep.begin() + min_lag, cep.begin() + max_lag + 1) -
                              cep.begin());
    }
    // The cepstral peak fixes the period to a sample; the autocorrelation peak next to it
    // (parabolic vertex) gives the fraction, which a 16 kHz quefrency grid cannot.
    // Climb the autocorrelation from the cepstral lag to its nearest local maximum (at most
    // 15 % away; otherwise the cepstral lag stands).
    int acf_peak = peak;
    const int reach = std::max(2, peak * 15 / 100);
    while (acf_peak - 1 >= std::max(min_lag, peak - reach) && acf[acf_peak - 1] > acf[acf_peak]) {
      --acf_peak;
    }
    while (acf_peak + 1 <= std::min(max_lag, peak + reach) && acf[acf_peak + 1] > acf[acf_peak]) {
      ++acf_peak;
    }
    const double lag =
        acf_peak + ParabolicOffset(acf[acf_peak - 1], acf[acf_peak], acf[acf_peak + 1]);
    out.f0_hz[t] = fs / lag;
  }
  return out;
}

}  // namespace headwarp::features
