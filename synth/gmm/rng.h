// Rng: the one deterministic random source of the synthesis code.
//
// std::mt19937_64's output sequence is fixed by the C++ standard, but the std::*_distribution
// classes are not (libstdc++ and libc++ give different numbers). So this wrapper draws raw
// 64-bit words from mt19937_64 and builds uniform, normal and categorical variates itself:
// a given seed gives the same samples on every platform and standard library.
//
//   Rng rng(42);
//   double u = rng.Uniform();      // [0, 1), 53 random bits
//   double z = rng.Normal();       // standard normal (Marsaglia polar method)
//   int k = rng.Categorical(w);    // index with probability w[k] / sum(w)
#pragma once

#include <cstdint>
#include <random>

#include <Eigen/Core>

namespace headwarp::gmm {

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  uint64_t NextU64() { return engine_(); }

  // Uniform on [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  // Standard normal by the Marsaglia polar method (both variates of a pair are used).
  double Normal();

  // Index k with probability weights[k] / sum(weights); weights must be >= 0 with a positive
  // sum (checked).
  int Categorical(const Eigen::VectorXd& weights);

  // A seed for an independent stream `stream` derived from `seed` (splitmix64 mixing), so
  // per-angle or per-restart generators do not depend on the order they are created in.
  static uint64_t DeriveSeed(uint64_t seed, uint64_t stream);

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace headwarp::gmm
