// Deterministic random numbers for study designs, page orders, simulations and bootstraps.
//
// The C++ standard fixes std::mt19937_64 but not the distributions (uniform_int_distribution,
// shuffle) built on it, so plans made with them could differ between standard libraries.
// Everything here is specified bit for bit: SplitMix64 (Steele, Lea & Flood 2014) as the
// generator, modulo with rejection for unbiased bounded integers, and the
// Fisher–Yates shuffle. A plan made from a study seed is the same on every machine.
#pragma once

#include <cstdint>
#include <string_view>
#include <utility>
#include <vector>

namespace headwarp::study {

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}

  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform integer in [0, n), n > 0, without modulo bias: draws at or above the largest
  // multiple of n that fits are rejected.
  uint64_t Below(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    for (;;) {
      const uint64_t r = Next();
      if (r < limit) return r % n;
    }
  }
  // Uniform double in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

  template <typename T>
  void Shuffle(std::vector<T>& v) {
    for (size_t i = v.size(); i > 1; --i) {
      const size_t j = static_cast<size_t>(Below(i));
      std::swap(v[i - 1], v[j]);
    }
  }

 private:
  uint64_t state_;
};

// A seed for one purpose derived from the study seed and a label ("order/P03"), so adding a
// participant or a check never changes the streams of the others. FNV-1a over the label,
// mixed with the seed through one SplitMix64 step.
inline uint64_t DeriveSeed(uint64_t seed, std::string_view label) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : label) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  Rng mix(seed ^ h);
  return mix.Next();
}

}  // namespace headwarp::study
