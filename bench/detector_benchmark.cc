// Nanoseconds per sample of one detector through RunMonitor::Step (SI conversion, residual,
// delta, CUSUM, episodes), for each detector kind and window length theta, beside the arithmetic
// anchor BM_ArithmeticAnchor: the same arithmetic as kind 0 written as a bare loop, measured in the
// same run so that every figure can be given as a ratio to it (docs/performance.md, "Third round").
// Run: build/bench/detector_benchmark --benchmark_counters_tabular=true
// The CPU time column is the time per sample (one iteration is one sample of one detector).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include "hotfire/run_monitor.h"

namespace hotfire {
namespace {

enum Kind : int64_t { kSignalStd = 0, kSignalMax = 1, kRls = 2, kEkf = 3 };

RunConfig BenchRun(Kind kind, int64_t theta) {
  RunConfig config;
  config.run_id = "bench";
  config.channels = {{"p_in", "Pa", false, ChannelRole::kInletPressure},
                     {"p_out", "Pa", false, ChannelRole::kOutletPressure},
                     {"q", "kg/s", false, ChannelRole::kMassFlow}};
  DetectorConfig d;
  d.name = "d";
  d.delta.theta_samples = theta;
  switch (kind) {
    case kSignalStd:
    case kSignalMax:
      d.kind = SignalResidualConfig{"p_out", {ReferenceKind::kRollingMean, 1000, 0}};
      if (kind == kSignalMax) {
        d.delta.method = DeltaMethod::kMaxAbs;
        d.delta.t_det = 1.0;
      }
      break;
    case kRls: {
      RlsResidualConfig rls;
      rls.inlet_pressure = "p_in";
      rls.outlet_pressure = "p_out";
      rls.mass_flow = "q";
      d.kind = rls;
      break;
    }
    case kEkf: {
      EkfResidualConfig ekf;
      ekf.inlet_pressure = "p_in";
      ekf.outlet_pressure = "p_out";
      ekf.mass_flow = "q";
      ekf.b = 1480.0 * 1480.0 / 1e-3;
      d.kind = ekf;
      break;
    }
  }
  config.detectors = {d};
  return config;
}

// Steady circuit data with deterministic pseudo-noise, cycled: kSamples rows of (p_in, p_out, q)
// in Pa, Pa and kg/s.
constexpr int kSamples = 1 << 14;

std::vector<double> BenchSamples() {
  constexpr int kN = kSamples;
  std::vector<double> samples(3 * kN);
  uint64_t x = 12345;
  auto noise = [&x] {
    x = x * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(x >> 11) * 0x1.0p-53 - 0.5;
  };
  for (int i = 0; i < kN; ++i) {
    const double q = 3.5 + 0.01 * noise();
    const double p1 = 60e5 + 500 * noise();
    samples[3 * i] = p1;
    samples[3 * i + 1] = p1 - std::pow(std::pow(q, 0.875) / 3e-3, 2.0) + 100 * noise();
    samples[3 * i + 2] = q;
  }
  return samples;
}

// Warm-up samples before a timed loop: past theta and past the 1000-sample reference.
int64_t WarmupSamples(int64_t theta) { return theta + 2000; }

void SetTimePerSample(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations());
  // CPU seconds per sample (kIsRate|kInvert: the inverse of samples per CPU second), which the
  // console prints with its SI prefix ("29.1ns") and JSON/CSV give in seconds. It repeats the CPU
  // column, whose iterations are samples. (It used to be samples * 1e-9 per second inverted: the
  // right number of ns, but printed as "29.1s".)
  state.counters["time_per_sample"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_DetectorStep(benchmark::State& state) {
  const Kind kind = static_cast<Kind>(state.range(0));
  const int64_t theta = state.range(1);
  auto monitor = RunMonitor::Create(BenchRun(kind, theta));
  if (!monitor.ok()) {
    state.SkipWithError(std::string(monitor.status().message()).c_str());
    return;
  }
  constexpr int kN = kSamples;
  const std::vector<double> samples = BenchSamples();
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  events.reserve(1 << 16);
  // Warm up past theta so the timed loop measures the monitoring path.
  int64_t t = 0;
  int i = 0;
  for (int64_t w = 0; w < WarmupSamples(theta); ++w, ++i, t += 1'000'000) {
    monitor->Step(t, std::span<const double>(&samples[3 * (i & (kN - 1))], 3), out, &events);
  }
  for (auto _ : state) {
    monitor->Step(t, std::span<const double>(&samples[3 * (i & (kN - 1))], 3), out, &events);
    benchmark::DoNotOptimize(out.data());
    t += 1'000'000;
    ++i;
    if (events.size() > (1 << 15)) events.clear();
  }
  SetTimePerSample(state);
}

// The arithmetic anchor: what kind 0 computes per sample (a signal residual against the mean of
// the preceding 1000 values, delta = t_det * population standard deviation of the last theta
// residuals, Eq. 8, filtered by Eq. 9, and the two-sided CUSUM of Eq. 7 with its two flags), as a
// bare loop over the same p_out values: ring buffers with running sums of deviations from a fixed
// shift (the first value), 1/count multiplied, alpha = 0.97, t_det = 3, lambda = 2, the results
// stored to a record as RunMonitor stores its DetectorOutput. What it leaves out is bookkeeping,
// not arithmetic: no re-base of the sums, no equal-run tracking, no finiteness tests, no warm-up or
// arming states, no episodes. So its time is a floor for the arithmetic on this machine, not a
// detector (its sums are never re-based); BM_DetectorStep's figures are quoted as ratios to it.
void BM_ArithmeticAnchor(benchmark::State& state) {
  const int64_t theta = state.range(0);
  constexpr int64_t kReference = 1000;
  constexpr double kAlpha = 0.97, kTDet = 3.0, kLambda = 2.0;
  const std::vector<double> samples = BenchSamples();
  std::vector<double> reference_ring(kReference), residual_ring(static_cast<size_t>(theta));
  const double shift = samples[1];
  const double inverse_reference = 1.0 / static_cast<double>(kReference);
  const double inverse_theta = 1.0 / static_cast<double>(theta);
  double reference_sum = 0.0, residual_sum = 0.0, residual_squares = 0.0;
  double delta = 0.0, s1 = 0.0, s2 = 0.0;
  int64_t reference_next = 0, residual_next = 0;
  struct Record {
    double residual, delta, s1, s2, estimate;
    bool flag_s1, flag_s2;
  } record{};
  int64_t i = 0;
  // Inlined at both calls, so that the loop keeps its state in registers.
  auto step = [&]() __attribute__((always_inline)) {
    const double x = samples[3 * (i & (kSamples - 1)) + 1];
    ++i;
    const double reference = shift + reference_sum * inverse_reference;
    const double residual = x - reference;
    const double leaving = reference_ring[reference_next];
    reference_sum += (x - shift) - (leaving - shift);
    reference_ring[reference_next] = x;
    reference_next = reference_next + 1 == kReference ? 0 : reference_next + 1;
    const double old = residual_ring[residual_next];
    residual_sum += residual - old;
    residual_squares += (residual - old) * (residual + old);
    residual_ring[residual_next] = residual;
    residual_next = residual_next + 1 == theta ? 0 : residual_next + 1;
    const double mean = residual_sum * inverse_theta;
    const double variance = std::max(residual_squares * inverse_theta - mean * mean, 0.0);
    delta = kAlpha * delta + (1.0 - kAlpha) * (kTDet * std::sqrt(variance));  // Eq. (8)-(9)
    s1 = std::max(s1 + residual - delta, 0.0);  // Eq. (7)
    s2 = std::max(s2 - residual - delta, 0.0);
    record = Record{residual, delta, s1, s2, reference, s1 > kLambda * delta, s2 > kLambda * delta};
  };
  // The rings start at the shift (reference) and 0 (residuals), as if full: warm up as the
  // detector benchmark does.
  std::fill(reference_ring.begin(), reference_ring.end(), shift);
  for (int64_t w = 0; w < WarmupSamples(theta); ++w) step();
  for (auto _ : state) {
    step();
    benchmark::DoNotOptimize(&record);  // with a memory clobber: the record is stored every sample
  }
  SetTimePerSample(state);
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"kind", "theta"});
  for (int64_t kind : {kSignalStd, kSignalMax, kRls, kEkf}) {
    for (int64_t theta : {10, 500, 10'000, 100'000}) b->Args({kind, theta});
  }
}
BENCHMARK(BM_DetectorStep)->Apply(Args);
BENCHMARK(BM_ArithmeticAnchor)->ArgName("theta")->Arg(10)->Arg(500)->Arg(10'000)->Arg(100'000);

}  // namespace
}  // namespace hotfire
