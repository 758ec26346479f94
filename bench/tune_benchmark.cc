// Wall time of `hotfire tune`'s search (tune::Tune, after the recordings are in memory) on
// simulated fault-free runs of the reference circuit: configs/reference_run.json (RLS, EKF and
// signal CUSUM detectors on p_in, p_out, q; its redline skipped), armed from 5.5 s to 1 s before
// the end, target 1 false alarm per hour, 2 threads. Target (issue 12): 1 h of 1 kHz data in
// <= 60 s on 2 cores. BM_Tune/60 simulates that hour first (about half a minute, untimed);
// BM_Tune/5 is the quick check. docs/tuning.md quotes the figures.
//
//   build/bench/tune_benchmark --benchmark_filter='BM_Tune/60'
#include <cstdint>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/sim/scenario.h"
#include "hotfire/tune/tuner.h"

namespace hotfire {
namespace {

void BM_Tune(benchmark::State& state) {
  const double minutes = static_cast<double>(state.range(0));
  sim::ScenarioOptions scenario;
  scenario.duration_s = 60.0 * minutes;
  scenario.stop_time_s = scenario.duration_s + 1.0;  // no stop within the run
  scenario.leak_fraction = 0.0;
  absl::StatusOr<sim::SimulatedRun> run = sim::Simulate(scenario);
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(HOTFIRE_SOURCE_DIR "/configs/reference_run.json");
  if (!run.ok() || !config.ok()) {
    state.SkipWithError("cannot simulate or read configs/reference_run.json");
    return;
  }
  config->arming = {
      {0, "", false}, {5'500'000'000, "", true}, {static_cast<int64_t>((scenario.duration_s - 1.0) * 1e9), "", false}};
  const std::vector<Recording> recordings = {run->recording};
  const std::vector<std::string> names = {"simulated"};
  tune::TuneOptions options;
  options.target_false_alarms_per_hour = 1.0;
  options.threads = 2;
  int refused = 0;
  for (auto _ : state) {
    absl::StatusOr<tune::TuneResult> result = tune::Tune(*config, recordings, names, options);
    if (!result.ok()) {
      state.SkipWithError("tune failed");
      return;
    }
    refused = result->AnyRefused();
    benchmark::DoNotOptimize(result);
  }
  state.counters["samples"] = static_cast<double>(run->recording.size());
  state.counters["refused"] = refused;
}

BENCHMARK(BM_Tune)->Arg(5)->Arg(60)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace hotfire
