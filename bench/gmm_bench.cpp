// headwarp::gmm speed: EM fit, log-density (+ gradient) and conditional sampling, each next
// to a reference measured in the same run (a plain single-Gaussian pass over the same data),
// so results read as ratios on any machine.
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>

#include "synth/gmm/gmm.h"

namespace headwarp::gmm {
namespace {

Eigen::MatrixXd Data(int n, int d) {
  Rng rng(1);
  Eigen::MatrixXd x(n, d);
  for (int i = 0; i < n; ++i) {
    const double shift = (i % 3) * 2.0;
    for (int j = 0; j < d; ++j) x(i, j) = shift + rng.Normal() + 0.3 * (j > 0 ? x(i, j - 1) : 0);
  }
  return x;
}

// Reference: mean + covariance + Cholesky + one Mahalanobis pass (what one EM iteration of a
// single Gaussian costs).
void BM_ReferenceGaussianPass(benchmark::State& state) {
  const Eigen::MatrixXd x = Data(static_cast<int>(state.range(0)), 12);
  for (auto _ : state) {
    const Eigen::RowVectorXd mu = x.colwise().mean();
    const Eigen::MatrixXd c = x.rowwise() - mu;
    const Eigen::MatrixXd s = c.transpose() * c / x.rows();
    Eigen::LLT<Eigen::MatrixXd> llt(s);
    const Eigen::MatrixXd z = llt.matrixL().solve(c.transpose());
    benchmark::DoNotOptimize(z.squaredNorm());
  }
}
BENCHMARK(BM_ReferenceGaussianPass)->Arg(1000);

void BM_FitGmm3(benchmark::State& state) {
  const Eigen::MatrixXd x = Data(static_cast<int>(state.range(0)), 12);
  GmmFitOptions o;
  o.num_components = 3;
  for (auto _ : state) benchmark::DoNotOptimize(FitGmm(x, o).ok());
}
BENCHMARK(BM_FitGmm3)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_LogDensityWithGradient(benchmark::State& state) {
  const Eigen::MatrixXd x = Data(1000, 7);
  GmmFitOptions o;
  o.num_components = static_cast<int>(state.range(0));
  const Gmm g = *FitGmm(x, o);
  Eigen::VectorXd grad;
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(g.LogDensity(x.row(i++ % 1000).transpose(), &grad));
  }
}
BENCHMARK(BM_LogDensityWithGradient)->Arg(1)->Arg(8)->Arg(16);

// The conditional benchmarks' case: 3 components over 12 dims, dim 0 given the other 11.
struct ConditionalCase {
  Eigen::MatrixXd x = Data(1000, 12);
  Gmm g;
  std::vector<int> given = std::vector<int>(11);
  ConditionalCase() {
    GmmFitOptions o;
    o.num_components = 3;
    g = *FitGmm(x, o);
    for (int j = 0; j < 11; ++j) given[j] = j + 1;
  }
};

void BM_ConditionalSample(benchmark::State& state) {
  const ConditionalCase k;
  const GmmConditioner c(k.g, k.given);
  Rng rng(2);
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(c.Sample(k.x.row(i++ % 1000).tail(11).transpose(), rng)[0]);
  }
}
BENCHMARK(BM_ConditionalSample);

// The same through Gmm::Conditional (recomputes the factors on every call).
void BM_ConditionalSampleUncached(benchmark::State& state) {
  const ConditionalCase k;
  Rng rng(2);
  int i = 0;
  for (auto _ : state) {
    const Gmm c = k.g.Conditional(k.given, k.x.row(i++ % 1000).tail(11).transpose());
    benchmark::DoNotOptimize(c.Sample(rng)[0]);
  }
}
BENCHMARK(BM_ConditionalSampleUncached);

}  // namespace
}  // namespace headwarp::gmm

BENCHMARK_MAIN();
