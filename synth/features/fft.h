// RealFft: forward and inverse discrete Fourier transforms of real sequences whose length is
// a power of two (the feature extractor needs 512 and 1024 points). A small, self-contained
// radix-2 implementation: an N/2-point complex FFT (iterative, precomputed twiddles and
// bit-reversal) plus the standard split step that turns it into an N-point real transform.
//
// Conventions: Forward(x) gives X[k] = sum_n x[n] e^{-2 pi i k n / N} for k = 0..N/2
// (N/2 + 1 bins); Inverse(X) gives x[n] = (1/N) sum_k X[k] e^{+2 pi i k n / N}, so
// Inverse(Forward(x)) == x.
#pragma once

#include <complex>
#include <cstdint>
#include <span>
#include <vector>

namespace headwarp::features {

class RealFft {
 public:
  explicit RealFft(int size);  // size: a power of two >= 4

  int size() const { return n_; }
  int num_bins() const { return n_ / 2 + 1; }

  // in: size() reals; out: num_bins() complex values.
  void Forward(std::span<const double> in, std::span<std::complex<double>> out) const;
  // in: num_bins() complex values (imaginary parts of bins 0 and N/2 are ignored);
  // out: size() reals.
  void Inverse(std::span<const std::complex<double>> in, std::span<double> out) const;

 private:
  void ComplexFft(std::complex<double>* data, bool inverse) const;

  int n_;
  int half_;
  std::vector<int> bitrev_;                    // half_ entries
  std::vector<std::complex<double>> twiddle_;  // e^{-2 pi i k / half_}, k < half_ / 2
  std::vector<std::complex<double>> split_;    // e^{-2 pi i k / n_}, k <= half_
  mutable std::vector<std::complex<double>> work_;
};

}  // namespace headwarp::features
