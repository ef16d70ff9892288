// Deterministic random numbers: the same numbers for a seed on every machine, compiler and
// standard library. The C++ standard fixes std::mt19937_64's output but not the
// std::*_distribution classes or std::shuffle built on it, so every variate here is built from
// raw 64-bit words, bit for bit:
//   Uniform      53 random bits -> [0, 1)
//   Below(n)     modulo with rejection (unbiased integers in [0, n))
//   Normal       Marsaglia polar method (both variates of a pair are used)
//   Categorical  inversion of the cumulative weights
//   Shuffle      Fisher-Yates with Below
// over one of two engines, fixed by the files that pin their streams:
//   Rng          std::mt19937_64 -- training and synthesis (model files, curves);
//   SplitMixRng  SplitMix64 (Steele, Lea & Flood 2014) -- study plans, page orders,
//                simulations and bootstraps (plan and key files).
// DeriveSeed gives each purpose its own stream from one user seed, so adding a participant,
// an angle or a restart never changes the streams of the others:
//
//   Rng rng(DeriveSeed(options.seed, 3));               // stream 3 of the seed
//   SplitMixRng order(DeriveSeed(spec.seed, "order/P03"));  // a labelled stream
//   const double u = rng.Uniform();
//   const int k = rng.Categorical(weights);
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/check.h"

namespace headwarp {

// The SplitMix64 output function (its finaliser) of z.
constexpr uint64_t SplitMix64Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline constexpr uint64_t kGoldenGamma = 0x9E3779B97F4A7C15ull;  // SplitMix64's increment

// The SplitMix64 generator as a standard uniform random bit engine.
class SplitMix64 {
 public:
  using result_type = uint64_t;
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  static constexpr uint64_t min() { return 0; }
  static constexpr uint64_t max() { return UINT64_MAX; }
  uint64_t operator()() { return SplitMix64Mix(state_ += kGoldenGamma); }

 private:
  uint64_t state_;
};

// The seed of stream `stream` of `seed`: the SplitMix64 output at position stream + 1.
constexpr uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
  return SplitMix64Mix(seed + kGoldenGamma * (stream + 1));
}

// The seed of a labelled purpose ("order/P03"): FNV-1a over the label, xor-ed into the seed,
// then stream 0 of that.
constexpr uint64_t DeriveSeed(uint64_t seed, std::string_view label) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : label) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return DeriveSeed(seed ^ h, 0);
}

template <typename Engine>
class BasicRng {
 public:
  explicit BasicRng(uint64_t seed) : engine_(seed) {}

  uint64_t Next() { return engine_(); }

  // Uniform on [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  // Uniform integer in [0, n), n > 0, without modulo bias: draws at or above the largest
  // multiple of n that fits are rejected.
  uint64_t Below(uint64_t n) {
    HW_CHECK(n > 0);
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    for (;;) {
      const uint64_t r = engine_();
      if (r < limit) return r % n;
    }
  }

  // Standard normal by the Marsaglia polar method (both variates of a pair are used).
  double Normal() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    double u = 0.0, v = 0.0, s = 0.0;
    do {
      u = 2.0 * Uniform() - 1.0;
      v = 2.0 * Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    have_spare_ = true;
    return u * f;
  }

  // Index k with probability weights[k] / sum(weights); weights must be >= 0 with a positive
  // finite sum (checked).
  int Categorical(const Eigen::VectorXd& weights) {
    HW_CHECK(weights.size() > 0);
    const double total = weights.sum();
    HW_CHECK(total > 0.0 && std::isfinite(total)) << "weights sum to " << total;
    const double target = Uniform() * total;
    double acc = 0.0;
    for (int k = 0; k < weights.size(); ++k) {
      HW_CHECK(weights[k] >= 0.0) << "weight " << k << " is " << weights[k];
      acc += weights[k];
      if (target < acc) return k;
    }
    // Rounding can leave target == total: the last positive weight.
    for (int k = static_cast<int>(weights.size()) - 1; k >= 0; --k) {
      if (weights[k] > 0.0) return k;
    }
    return 0;
  }

  // Fisher-Yates.
  template <typename T>
  void Shuffle(std::vector<T>& v) {
    for (size_t i = v.size(); i > 1; --i) {
      const size_t j = static_cast<size_t>(Below(i));
      std::swap(v[i - 1], v[j]);
    }
  }

 private:
  Engine engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

using Rng = BasicRng<std::mt19937_64>;
using SplitMixRng = BasicRng<SplitMix64>;

}  // namespace headwarp
