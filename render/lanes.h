// 16-lane float arithmetic for the renderer's packets (one lane per ray of a 16-wide Embree
// packet). Eigen vectorises these arrays with SSE; InvSqrt gives the IEEE result per lane.
#pragma once

#include <emmintrin.h>
#include <xmmintrin.h>

#include <Eigen/Core>

namespace headwarp::render {

using F16 = Eigen::Array<float, 16, 1>;
using B16 = Eigen::Array<bool, 16, 1>;
using Map16 = Eigen::Map<F16, Eigen::Aligned64>;
using CMap16 = Eigen::Map<const F16, Eigen::Aligned64>;

// 1 / sqrt(x) in 16 lanes with SSE's IEEE square root and division: what the per-lane code
// computes, bit for bit, in a quarter of the instructions. (Eigen's vectorised sqrt is an
// approximation under EIGEN_FAST_MATH, and its select() evaluates a lane at a time, so
// `cond.select(1 / x.sqrt(), ...)` ran a scalar sqrt and division per lane.)
inline F16 InvSqrt(const F16& x) {
  F16 r;
  for (int k = 0; k < 16; k += 4)
    _mm_storeu_ps(&r[k], _mm_div_ps(_mm_set1_ps(1.0f), _mm_sqrt_ps(_mm_loadu_ps(&x[k]))));
  return r;
}

// Flush denormals to zero on this thread while alive (FTZ/DAZ); restores the previous mode.
class ScopedFtzDaz {
 public:
  ScopedFtzDaz() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }
  ~ScopedFtzDaz() { _mm_setcsr(saved_); }

 private:
  unsigned int saved_;
};

}  // namespace headwarp::render
