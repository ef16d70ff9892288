#include "synth/features/fft.h"

#include <cmath>
#include <numbers>

#include "core/check.h"

namespace headwarp::features {

RealFft::RealFft(int size) : n_(size), half_(size / 2) {
  HW_CHECK(size >= 4 && (size & (size - 1)) == 0) << "FFT size " << size << " is not 2^k >= 4";
  bitrev_.resize(static_cast<size_t>(half_));
  int bits = 0;
  while ((1 << bits) < half_) ++bits;
  for (int i = 0; i < half_; ++i) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((i >> b) & 1) << (bits - 1 - b);
    bitrev_[static_cast<size_t>(i)] = r;
  }
  twiddle_.resize(static_cast<size_t>(std::max(1, half_ / 2)));
  for (int k = 0; k < half_ / 2; ++k) {
    const double a = -2.0 * std::numbers::pi * k / half_;
    twiddle_[static_cast<size_t>(k)] = {std::cos(a), std::sin(a)};
  }
  split_.resize(static_cast<size_t>(half_ + 1));
  for (int k = 0; k <= half_; ++k) {
    const double a = -2.0 * std::numbers::pi * k / n_;
    split_[static_cast<size_t>(k)] = {std::cos(a), std::sin(a)};
  }
  work_.resize(static_cast<size_t>(half_));
}

void RealFft::ComplexFft(std::complex<double>* data, bool inverse) const {
  for (int i = 0; i < half_; ++i) {
    const int j = bitrev_[static_cast<size_t>(i)];
    if (j > i) std::swap(data[i], data[j]);
  }
  for (int len = 2; len <= half_; len <<= 1) {
    const int step = half_ / len;
    const int h = len / 2;
    for (int start = 0; start < half_; start += len) {
      for (int k = 0; k < h; ++k) {
        std::complex<double> w = twiddle_[static_cast<size_t>(k * step)];
        if (inverse) w = std::conj(w);
        const std::complex<double> a = data[start + k];
        const std::complex<double> b = data[start + k + h] * w;
        data[start + k] = a + b;
        data[start + k + h] = a - b;
      }
    }
  }
}

void RealFft::Forward(std::span<const double> in, std::span<std::complex<double>> out) const {
  HW_CHECK_EQ(static_cast<int>(in.size()), n_);
  HW_CHECK_EQ(static_cast<int>(out.size()), num_bins());
  std::complex<double>* z = work_.data();
  for (int i = 0; i < half_; ++i) z[i] = {in[2 * i], in[2 * i + 1]};
  ComplexFft(z, false);
  // Split the transform of the interleaved sequence into the even and odd halves' spectra.
  for (int k = 0; k <= half_; ++k) {
    const std::complex<double> zk = z[k % half_];
    const std::complex<double> zc = std::conj(z[(half_ - k) % half_]);
    const std::complex<double> even = 0.5 * (zk + zc);
    const std::complex<double> odd = std::complex<double>(0.0, -0.5) * (zk - zc);
    out[k] = even + split_[static_cast<size_t>(k)] * odd;
  }
}

void RealFft::Inverse(std::span<const std::complex<double>> in, std::span<double> out) const {
  HW_CHECK_EQ(static_cast<int>(in.size()), num_bins());
  HW_CHECK_EQ(static_cast<int>(out.size()), n_);
  std::complex<double>* z = work_.data();
  for (int k = 0; k < half_; ++k) {
    const std::complex<double> xk = in[k];
    const std::complex<double> xc = std::conj(in[half_ - k]);
    const std::complex<double> even = 0.5 * (xk + xc);
    const std::complex<double> odd = 0.5 * (xk - xc) * std::conj(split_[static_cast<size_t>(k)]);
    z[k] = even + std::complex<double>(0.0, 1.0) * odd;
  }
  ComplexFft(z, true);
  const double scale = 1.0 / half_;
  for (int i = 0; i < half_; ++i) {
    out[2 * i] = z[i].real() * scale;
    out[2 * i + 1] = z[i].imag() * scale;
  }
}

}  // namespace headwarp::features
