#include "synth/gmm/rng.h"

#include <cmath>

#include "core/check.h"

namespace headwarp::gmm {

double Rng::Normal() {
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

int Rng::Categorical(const Eigen::VectorXd& weights) {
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

uint64_t Rng::DeriveSeed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace headwarp::gmm
