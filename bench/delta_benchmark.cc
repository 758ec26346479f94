// Nanoseconds per sample of the adaptive threshold plus the CUSUM test, AdaptiveDelta + Cusum,
// for the std (Eq. 8-9) and max (Eq. 10-11) methods over theta = 10 .. 100000: the per-sample
// cost must not depend on theta. Residuals are generated before the timed loop and cycled.
#include <cmath>
#include <cstdint>
#include <vector>

#include "benchmark/benchmark.h"
#include "hotfire/adaptive_delta.h"
#include "hotfire/cusum.h"
#include "hotfire/run_config.h"

namespace hotfire {
namespace {

// Residual-like values: 50 Pa of noise with a +/-300 Pa step every 5000 samples (splitmix64 +
// Box-Muller; deterministic).
std::vector<double> MakeResiduals(size_t n) {
  std::vector<double> r(n);
  uint64_t state = 42;
  auto uniform = [&state]() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 1.0) / 9007199254740992.0;
  };
  for (size_t i = 0; i < n; ++i) {
    const double noise = std::sqrt(-2.0 * std::log(uniform())) * std::cos(6.283185307179586 * uniform());
    const double step = (i / 5000) % 2 == 1 ? ((i / 10000) % 2 ? 300.0 : -300.0) : 0.0;
    r[i] = step + 50.0 * noise;
  }
  return r;
}

void BM_DeltaPlusCusum(benchmark::State& state, DeltaMethod method) {
  DeltaConfig config;
  config.method = method;
  config.theta_samples = state.range(0);
  config.t_det = method == DeltaMethod::kMaxAbs ? 1.0 : 3.0;
  config.alpha = 0.97;
  CusumConfig cusum_config;
  cusum_config.lambda = method == DeltaMethod::kMaxAbs ? 7.0 : 2.0;
  AdaptiveDelta delta = *AdaptiveDelta::Create(config);
  Cusum cusum = *Cusum::Create(cusum_config);
  // A power of two (index wraps with a mask), longer than the largest theta.
  const std::vector<double> residuals = MakeResiduals(1 << 18);
  const size_t mask = residuals.size() - 1;
  // Fill the window outside the timed loop: the steady state is what is measured.
  size_t i = 0;
  bool flagged = false;
  for (int64_t k = 0; k < config.theta_samples; ++k, ++i) {
    delta.Step(residuals[i & mask], false);
  }
  for (auto _ : state) {
    const double r = residuals[i++ & mask];
    const DeltaStep step = delta.Step(r, flagged);
    const CusumStep sums = cusum.Step(r, step.delta);
    flagged = sums.flag_s1 || sums.flag_s2;
    benchmark::DoNotOptimize(step);
    benchmark::DoNotOptimize(sums);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_StdDeltaPlusCusum(benchmark::State& state) {
  BM_DeltaPlusCusum(state, DeltaMethod::kStandardDeviation);
}
void BM_MaxDeltaPlusCusum(benchmark::State& state) {
  BM_DeltaPlusCusum(state, DeltaMethod::kMaxAbs);
}

BENCHMARK(BM_StdDeltaPlusCusum)->Arg(10)->Arg(500)->Arg(10000)->Arg(100000);
BENCHMARK(BM_MaxDeltaPlusCusum)->Arg(10)->Arg(500)->Arg(10000)->Arg(100000);

}  // namespace
}  // namespace hotfire
