// Box-constrained minimisation of a smooth function of a few variables with analytic
// gradients: a projected quasi-Newton (BFGS) method in the spirit of L-BFGS-B, specialised
// to small fixed dimensions (the frame-wise baseline's three angles).
//
// Minimises f(x) subject to lower <= x <= upper. Per iteration, in order:
//   1. projected gradient: components at a bound whose gradient points out of the box are
//      zeroed (those variables are "active"); stop when its largest entry < gradient_tolerance;
//   2. direction on the free variables: d_F = -H_FF g_F with H the BFGS inverse-Hessian
//      approximation (identity at the start and after a failed step), d_A = 0; if d is not a
//      descent direction, steepest descent on the free variables instead;
//   3. projected backtracking line search: x(t) = clamp(x + t d), accepted when
//      f(x(t)) <= f(x) + c1 g.(x(t) - x) (Armijo along the projection arc), t halved otherwise;
//   4. BFGS update of H with s = x_new - x, y = g_new - g when s.y > 0 (curvature condition),
//      else the update is skipped;
//   5. stop when the step is below step_tolerance or the decrease below value_tolerance.
// MinimizeBoxNewton is the projected Newton method (Bertsekas 1982) for functions that also
// give their Hessian: step 2 solves |H|_FF d_F = -g_F with |H| the Hessian with its
// eigenvalues replaced by their absolute values (floored at hessian_floor x the largest), so
// indefinite regions still give descent; steps 1, 3 and 5 are the same. It converges
// quadratically in the curved, badly scaled valleys of the baseline objective, where BFGS
// needs hundreds of iterations (measured in docs/baseline.md).
// Deterministic (no randomness, no threads). Header-only so the fixed dimension N is known to
// the compiler and no heap allocation happens per call.
//
//   auto f = [](const Eigen::Vector3d& x, Eigen::Vector3d* g) { *g = 2 * x; return x.squaredNorm();
//   }; BoxResult<3> r = MinimizeBox<3>(f, x0, lower, upper);
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace headwarp::baseline {

struct BoxMinimizerOptions {
  int max_iterations = 50;
  int max_line_search_steps = 30;
  double gradient_tolerance = 1e-8;  // on the projected gradient, units of f per unit of x
  double step_tolerance = 1e-12;     // largest |x_new - x| component
  double value_tolerance = 1e-14;    // relative decrease of f
  double armijo_c1 = 1e-4;
  double hessian_floor = 1e-10;  // MinimizeBoxNewton: relative eigenvalue floor
};

template <int N>
struct BoxResult {
  Eigen::Matrix<double, N, 1> x;
  double value = 0.0;
  Eigen::Matrix<double, N, 1> gradient;
  int iterations = 0;
  int evaluations = 0;
  bool converged = false;  // a tolerance was met (not the iteration limit)
};

// Steps 1, 3 and 5, shared by both methods.
namespace box_detail {

template <int N>
Eigen::Matrix<double, N, 1> Clamp(const Eigen::Matrix<double, N, 1>& v,
                                  const Eigen::Matrix<double, N, 1>& lower,
                                  const Eigen::Matrix<double, N, 1>& upper) {
  return v.cwiseMax(lower).cwiseMin(upper).eval();
}

// Step 1: the projected gradient at r.x; `active` marks the variables held at a bound.
template <int N>
Eigen::Matrix<double, N, 1> ProjectedGradient(const BoxResult<N>& r,
                                              const Eigen::Matrix<double, N, 1>& lower,
                                              const Eigen::Matrix<double, N, 1>& upper,
                                              Eigen::Matrix<bool, N, 1>* active) {
  Eigen::Matrix<double, N, 1> pg = r.gradient;
  for (int i = 0; i < N; ++i) {
    (*active)[i] =
        (r.x[i] <= lower[i] && r.gradient[i] > 0.0) || (r.x[i] >= upper[i] && r.gradient[i] < 0.0);
    if ((*active)[i]) pg[i] = 0.0;
  }
  return pg;
}

// Step 3: halves t from 1 until clamp(r.x + t d) passes the Armijo test; value_and_gradient(x,
// &g) -> f. False when no step passes within max_line_search_steps.
template <int N, typename F>
bool LineSearch(F&& value_and_gradient, BoxResult<N>& r, const Eigen::Matrix<double, N, 1>& d,
                const Eigen::Matrix<double, N, 1>& lower, const Eigen::Matrix<double, N, 1>& upper,
                const BoxMinimizerOptions& options, Eigen::Matrix<double, N, 1>* x_new,
                Eigen::Matrix<double, N, 1>* g_new, double* f_new) {
  double t = 1.0;
  for (int k = 0; k < options.max_line_search_steps; ++k, t *= 0.5) {
    *x_new = Clamp<N>(r.x + t * d, lower, upper);
    *f_new = value_and_gradient(*x_new, g_new);
    ++r.evaluations;
    if (std::isfinite(*f_new) &&
        *f_new <= r.value + options.armijo_c1 * r.gradient.dot(*x_new - r.x)) {
      return true;
    }
  }
  return false;
}

// Step 5: the step s was below step_tolerance or the decrease below value_tolerance.
template <int N>
bool Stalled(const Eigen::Matrix<double, N, 1>& s, double decrease, double f_old,
             const BoxMinimizerOptions& options) {
  return s.cwiseAbs().maxCoeff() < options.step_tolerance ||
         decrease <= options.value_tolerance * std::max(1.0, std::abs(f_old));
}

}  // namespace box_detail

// f(x, &gradient) -> value. x0 is clamped into the box first. lower <= upper (per component).
template <int N, typename F>
BoxResult<N> MinimizeBox(F&& f, const Eigen::Matrix<double, N, 1>& x0,
                         const Eigen::Matrix<double, N, 1>& lower,
                         const Eigen::Matrix<double, N, 1>& upper,
                         const BoxMinimizerOptions& options = {}) {
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;

  BoxResult<N> r;
  r.x = box_detail::Clamp<N>(x0, lower, upper);
  r.value = f(r.x, &r.gradient);
  r.evaluations = 1;
  Mat h = Mat::Identity();
  bool h_is_identity = true;

  for (r.iterations = 0; r.iterations < options.max_iterations; ++r.iterations) {
    // Step 1.
    Eigen::Matrix<bool, N, 1> active;
    const Vec pg = box_detail::ProjectedGradient<N>(r, lower, upper, &active);
    if (pg.cwiseAbs().maxCoeff() < options.gradient_tolerance) {
      r.converged = true;
      break;
    }
    // Step 2.
    Vec d = Vec::Zero();
    for (int i = 0; i < N; ++i) {
      if (active[i]) continue;
      for (int j = 0; j < N; ++j) {
        if (!active[j]) d[i] -= h(i, j) * r.gradient[j];
      }
    }
    if (!(d.dot(pg) < 0.0)) {
      d = -pg;
      h = Mat::Identity();
      h_is_identity = true;
    }
    if (h_is_identity) {
      // Unscaled steepest descent: cap the first trial step at unit length in x.
      const double norm = d.norm();
      if (norm > 1.0) d /= norm;
    }
    // Step 3.
    Vec x_new, g_new;
    double f_new = 0.0;
    if (!box_detail::LineSearch<N>(f, r, d, lower, upper, options, &x_new, &g_new, &f_new)) {
      if (h_is_identity) {
        r.converged = true;  // no decrease even along the projected gradient: at precision
        break;
      }
      h = Mat::Identity();
      h_is_identity = true;
      continue;
    }
    const Vec s = x_new - r.x;
    const Vec y = g_new - r.gradient;
    const double decrease = r.value - f_new;
    r.x = x_new;
    r.gradient = g_new;
    const double f_old = r.value;
    r.value = f_new;
    // Step 4 (inverse-Hessian BFGS; the first update rescales the identity by s.y / y.y).
    const double sy = s.dot(y);
    if (sy > 1e-300 && sy > 1e-12 * s.norm() * y.norm()) {
      if (h_is_identity) h = Mat::Identity() * (sy / y.squaredNorm());
      const double rho = 1.0 / sy;
      const Mat v = Mat::Identity() - rho * s * y.transpose();
      h = v * h * v.transpose() + rho * s * s.transpose();
      h_is_identity = false;
    }
    // Step 5.
    if (box_detail::Stalled<N>(s, decrease, f_old, options)) {
      r.converged = true;
      ++r.iterations;
      break;
    }
  }
  return r;
}

// f(x, &gradient, &hessian) -> value (hessian may be requested as nullptr: value and
// gradient only, as in the line search).
template <int N, typename F>
BoxResult<N> MinimizeBoxNewton(F&& f, const Eigen::Matrix<double, N, 1>& x0,
                               const Eigen::Matrix<double, N, 1>& lower,
                               const Eigen::Matrix<double, N, 1>& upper,
                               const BoxMinimizerOptions& options = {}) {
  using Vec = Eigen::Matrix<double, N, 1>;
  using Mat = Eigen::Matrix<double, N, N>;

  BoxResult<N> r;
  r.x = box_detail::Clamp<N>(x0, lower, upper);
  Mat h;
  r.value = f(r.x, &r.gradient, &h);
  r.evaluations = 1;
  for (r.iterations = 0; r.iterations < options.max_iterations; ++r.iterations) {
    Eigen::Matrix<bool, N, 1> active;
    const Vec pg = box_detail::ProjectedGradient<N>(r, lower, upper, &active);
    if (pg.cwiseAbs().maxCoeff() < options.gradient_tolerance) {
      r.converged = true;
      break;
    }
    // Reduced Hessian: identity on the active set, no coupling to it.
    Mat hr = h;
    for (int i = 0; i < N; ++i) {
      if (!active[i]) continue;
      hr.row(i).setZero();
      hr.col(i).setZero();
      hr(i, i) = 1.0;
    }
    Eigen::SelfAdjointEigenSolver<Mat> eig(hr);
    Vec lambda = eig.eigenvalues().cwiseAbs();
    const double floor = std::max(options.hessian_floor * lambda.maxCoeff(), 1e-300);
    lambda = lambda.cwiseMax(floor);
    const Mat& q = eig.eigenvectors();
    Vec d = -(q * (q.transpose() * pg).cwiseQuotient(lambda));
    for (int i = 0; i < N; ++i) {
      if (active[i]) d[i] = 0.0;
    }
    if (!(d.dot(pg) < 0.0) || !d.allFinite()) d = -pg;
    Vec x_new, g_new;
    double f_new = 0.0;
    const auto value_and_gradient = [&](const Vec& x, Vec* g) {
      return f(x, g, static_cast<Mat*>(nullptr));
    };
    if (!box_detail::LineSearch<N>(value_and_gradient, r, d, lower, upper, options, &x_new, &g_new,
                                   &f_new)) {
      r.converged = true;  // no decrease along a descent direction: at working precision
      break;
    }
    const Vec s = x_new - r.x;
    const double decrease = r.value - f_new;
    const double f_old = r.value;
    r.x = x_new;
    r.value = f(r.x, &r.gradient, &h);  // Hessian at the new point (value is f_new again)
    ++r.evaluations;
    if (box_detail::Stalled<N>(s, decrease, f_old, options)) {
      r.converged = true;
      ++r.iterations;
      break;
    }
  }
  return r;
}

}  // namespace headwarp::baseline
