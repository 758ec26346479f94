// Nanoseconds per sample of one detector through RunMonitor::Step (SI conversion, residual,
// delta, CUSUM, episodes), for each detector kind and window length theta.
// Run: build/bench/detector_benchmark --benchmark_counters_tabular=true
// The CPU time column is the time per sample (one iteration is one sample of one detector).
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

void BM_DetectorStep(benchmark::State& state) {
  const Kind kind = static_cast<Kind>(state.range(0));
  const int64_t theta = state.range(1);
  auto monitor = RunMonitor::Create(BenchRun(kind, theta));
  if (!monitor.ok()) {
    state.SkipWithError(std::string(monitor.status().message()).c_str());
    return;
  }
  // Steady circuit data with deterministic pseudo-noise, cycled.
  constexpr int kN = 1 << 14;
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
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  events.reserve(1 << 16);
  // Warm up past theta so the timed loop measures the monitoring path.
  int64_t t = 0;
  int i = 0;
  for (int64_t w = 0; w < theta + 2000; ++w, ++i, t += 1'000'000) {
    monitor->Step(t, std::span<const double>(&samples[3 * (i & (kN - 1))], 3), out, &events);
  }
  for (auto _ : state) {
    monitor->Step(t, std::span<const double>(&samples[3 * (i & (kN - 1))], 3), out, &events);
    benchmark::DoNotOptimize(out.data());
    t += 1'000'000;
    ++i;
    if (events.size() > (1 << 15)) events.clear();
  }
  state.SetItemsProcessed(state.iterations());
  // CPU seconds per sample (kIsRate|kInvert: the inverse of samples per CPU second), which the
  // console prints with its SI prefix ("29.1ns") and JSON/CSV give in seconds. It repeats the CPU
  // column, whose iterations are samples. (It used to be samples * 1e-9 per second inverted: the
  // right number of ns, but printed as "29.1s".)
  state.counters["time_per_sample"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void Args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"kind", "theta"});
  for (int64_t kind : {kSignalStd, kSignalMax, kRls, kEkf}) {
    for (int64_t theta : {10, 500, 10'000, 100'000}) b->Args({kind, theta});
  }
}
BENCHMARK(BM_DetectorStep)->Apply(Args);

}  // namespace
}  // namespace hotfire
