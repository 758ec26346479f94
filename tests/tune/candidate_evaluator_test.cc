#include "hotfire/tune/candidate_evaluator.h"

#include <cmath>
#include <cstdint>
#include <span>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"
#include "hotfire/run_config.h"
#include "hotfire/run_monitor.h"
#include "hotfire/tune/residual_series.h"
#include "tune/synthetic.h"

namespace hotfire::tune {
namespace {

using testing_support::NoiseRecording;
using testing_support::SignalConfig;

// The flags RunMonitor reports for detector `d` of `config` over `recording`.
std::vector<std::pair<bool, bool>> MonitorFlags(const RunConfig& config, int d, const Recording& recording) {
  RunMonitor monitor = *RunMonitor::Create(config);
  std::vector<DetectorOutput> outputs(monitor.detector_count());
  std::vector<AlarmEvent> events;
  std::vector<std::pair<bool, bool>> flags;
  for (int64_t i = 0; i < recording.size(); ++i) {
    const double raw[2] = {recording.columns[0][i], recording.columns[1][i]};
    monitor.Step(recording.time_ns[i], raw, outputs, &events);
    flags.emplace_back(outputs[d].flag_s1, outputs[d].flag_s2);
  }
  return flags;
}

// (delta method, t_det, theta, alpha, lambda, seed)
using Setting = std::tuple<DeltaMethod, double, int64_t, double, double, uint64_t>;
class EvaluatorVersusMonitorTest : public testing::TestWithParam<Setting> {};

TEST_P(EvaluatorVersusMonitorTest, FlagsOnStoredResidualAreBitIdenticalToTheFullDetector) {
  const auto [method, t_det, theta, alpha, lambda, seed] = GetParam();
  // AR(1) noise with NaN samples (held) and an arming schedule with two armed stretches.
  const Recording recording = NoiseRecording(20'000, 0.6, seed, /*nan_every=*/997);
  RunConfig config = SignalConfig();
  config.arming = {
      {0, "", false}, {300'000'000, "", true}, {9'000'000'000, "x_signal", false}, {12'000'000'000, "", true}};
  for (DetectorConfig& d : config.detectors) {
    d.delta.method = method;
    d.delta.t_det = t_det;
    d.delta.theta_samples = theta;
    d.delta.alpha = alpha;
    d.delta.fixed_delta = 150.0;
    d.delta.floor = method == DeltaMethod::kStandardDeviation ? 60.0 : 0.0;
    d.cusum.lambda = lambda;
  }
  for (int d = 0; d < 2; ++d) {
    const std::vector<std::pair<bool, bool>> expected = MonitorFlags(config, d, recording);
    const ResidualSeries series = *RecordResidual(config, d, recording, "synthetic");
    const Flags flags = *EvaluateFlags(series, config.detectors[d].delta, config.detectors[d].cusum);
    int64_t flagged = 0, mismatches = 0;
    for (int64_t i = 0; i < recording.size(); ++i) {
      flagged += expected[i].first || expected[i].second;
      mismatches += (flags.s1[i] != expected[i].first) || (flags.s2[i] != expected[i].second);
    }
    EXPECT_EQ(mismatches, 0) << config.detectors[d].name;
    EXPECT_GT(flagged, 0) << config.detectors[d].name << ": a setting that never flags would prove nothing";
  }
}

INSTANTIATE_TEST_SUITE_P(Settings, EvaluatorVersusMonitorTest,
                         testing::Values(Setting{DeltaMethod::kStandardDeviation, 0.5, 200, 0.97, 2.0, 1},
                                         Setting{DeltaMethod::kStandardDeviation, 1.0, 50, 0.9, 1.0, 2},
                                         Setting{DeltaMethod::kStandardDeviation, 0.3, 500, 0.995, 5.0, 3},
                                         Setting{DeltaMethod::kMaxAbs, 0.2, 100, 0.97, 1.5, 4},
                                         Setting{DeltaMethod::kFixed, 1.0, 2, 0.0, 1.0, 5}));

// A detector settling after arming (arming_settle_samples) decides its settling samples as a
// disarmed one; RecordResidual marks them disarmed, so the replay stays bit-identical to the
// monitor and no design fault or false alarm is counted in them.
TEST(EvaluatorVersusMonitorSettleTest, SettlingSamplesAreDisarmedInTheSeriesAndTheFlagsMatch) {
  const Recording recording = NoiseRecording(20'000, 0.6, 7, /*nan_every=*/997);
  RunConfig config = SignalConfig();
  config.arming = {
      {0, "", false}, {300'000'000, "", true}, {9'000'000'000, "x_signal", false}, {12'000'000'000, "", true}};
  for (DetectorConfig& d : config.detectors) {
    d.delta.t_det = 0.5;
    d.delta.theta_samples = 200;
    d.cusum.lambda = 2.0;
    d.arming_settle_samples = 500;
  }
  for (int d = 0; d < 2; ++d) {
    const std::vector<std::pair<bool, bool>> expected = MonitorFlags(config, d, recording);
    const ResidualSeries series = *RecordResidual(config, d, recording, "synthetic");
    // Armed at sample 300 (t = 300 ms): samples 300-799 settle.
    EXPECT_EQ(series.armed[299], 0);
    EXPECT_EQ(series.armed[799], 0);
    EXPECT_EQ(series.armed[800], 1);
    const Flags flags = *EvaluateFlags(series, config.detectors[d].delta, config.detectors[d].cusum);
    int64_t flagged = 0, mismatches = 0;
    for (int64_t i = 0; i < recording.size(); ++i) {
      flagged += expected[i].first || expected[i].second;
      mismatches += (flags.s1[i] != expected[i].first) || (flags.s2[i] != expected[i].second);
      if (i >= 300 && i < 800) {
        EXPECT_FALSE(expected[i].first || expected[i].second) << i;
      }
    }
    EXPECT_EQ(mismatches, 0) << config.detectors[d].name;
    EXPECT_GT(flagged, 0) << config.detectors[d].name;
  }
  // The signal detector is disarmed from 9 s and armed again at 12 s: it settles again.
  const ResidualSeries signal = *RecordResidual(config, 0, recording, "synthetic");
  EXPECT_EQ(signal.armed[12'000], 0);
  EXPECT_EQ(signal.armed[12'499], 0);
  EXPECT_EQ(signal.armed[12'500], 1);
}

// A series by hand: every sample available and armed, residual 0, at 1 kHz.
ResidualSeries ZeroSeries(int64_t n) {
  ResidualSeries s;
  for (int64_t i = 0; i < n; ++i) {
    s.t_ns.push_back(i * 1'000'000);
    s.residual.push_back(0.0);
    s.use.push_back(SampleUse::kAvailable);
    s.armed.push_back(1);
  }
  return s;
}

DeltaConfig FixedDelta(double delta) {
  DeltaConfig d;
  d.method = DeltaMethod::kFixed;
  d.fixed_delta = delta;
  return d;
}

// delta = 1, lambda = 2, residual 0 then a step of +1.5 from sample 100:
//   S1 = 0.5, 1.0, 1.5, 2.0, 2.5 on samples 100..104: the first S1 > 2 is sample 104, 4 ms later.
TEST(FaultFreePassTest, StepDelayMatchesHandComputedCusum) {
  const ResidualSeries s = ZeroSeries(1000);
  const std::vector<double> lambdas = {2.0};
  const std::vector<int64_t> positions = {100};
  const FaultFreePass pass = *FaultFreePass::Run(s, FixedDelta(1.0), CusumConfig{}, lambdas, positions);
  ASSERT_EQ(pass.injection_count(), 1);
  EXPECT_DOUBLE_EQ(pass.Delay(0, {DesignFault::Shape::kStep, 1.5}, 2.0, 500), 0.004);
  // Downward: S2 the same way.
  EXPECT_DOUBLE_EQ(pass.Delay(0, {DesignFault::Shape::kStep, -1.5}, 2.0, 500), 0.004);
  // lambda = 0.4: S1 = 0.5 > 0.4 on the injection sample itself.
  EXPECT_DOUBLE_EQ(pass.Delay(0, {DesignFault::Shape::kStep, 1.5}, 0.4, 500), 0.0);
  // A step no larger than delta never grows S1: not detected within the horizon.
  EXPECT_TRUE(std::isinf(pass.Delay(0, {DesignFault::Shape::kStep, 1.0}, 2.0, 500)));
}

// Ramp of 1000 per s at 1 kHz: r = 0, 1, 2, 3 on samples 100..103; S1 = 0, 0, 1, 3: flagged on
// sample 103 (3 > 2), 3 ms after the injection.
TEST(FaultFreePassTest, RampDelayMatchesHandComputedCusum) {
  const ResidualSeries s = ZeroSeries(1000);
  const std::vector<double> lambdas = {2.0};
  const std::vector<int64_t> positions = {100};
  const FaultFreePass pass = *FaultFreePass::Run(s, FixedDelta(1.0), CusumConfig{}, lambdas, positions);
  EXPECT_DOUBLE_EQ(pass.Delay(0, {DesignFault::Shape::kRamp, 1000.0}, 2.0, 500), 0.003);
}

TEST(FaultFreePassTest, SkipsAnInjectionWhileAnAlarmIsAlreadyUp) {
  ResidualSeries s = ZeroSeries(1000);
  for (int i = 90; i < 100; ++i) s.residual[i] = 2.0;  // S1 = 10 by sample 99
  const std::vector<double> lambdas = {2.0};
  const std::vector<int64_t> positions = {100};
  const FaultFreePass pass = *FaultFreePass::Run(s, FixedDelta(1.0), CusumConfig{}, lambdas, positions);
  EXPECT_TRUE(std::isnan(pass.Delay(0, {DesignFault::Shape::kStep, 1.5}, 2.0, 500)));
}

TEST(FaultFreePassTest, RunsPerLambdaEqualExactEpisodeCounts) {
  const Recording recording = NoiseRecording(30'000, 0.5, 11);
  const RunConfig config = SignalConfig();
  const ResidualSeries series = *RecordResidual(config, 0, recording, "synthetic");
  DeltaConfig delta;
  delta.t_det = 0.5;
  delta.theta_samples = 200;
  const std::vector<double> lambdas = {0.5, 1.0, 2.0, 4.0, 8.0};
  const FaultFreePass pass = *FaultFreePass::Run(series, delta, CusumConfig{}, lambdas, {});
  for (size_t l = 0; l < lambdas.size(); ++l) {
    CusumConfig cusum;
    cusum.lambda = lambdas[l];
    EXPECT_EQ(pass.runs_per_lambda()[l], EvaluateExact(series, delta, cusum)->episodes) << "lambda " << lambdas[l];
  }
  EXPECT_GT(pass.runs_per_lambda()[0], pass.runs_per_lambda()[4]);
}

TEST(FaultFreePassTest, RefusesSettingsWhoseFlagsFeedBack) {
  const ResidualSeries s = ZeroSeries(10);
  CusumConfig cusum;
  cusum.restart_after_detection = true;
  const std::vector<double> lambdas = {2.0};
  EXPECT_EQ(FaultFreePass::Run(s, FixedDelta(1.0), cusum, lambdas, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace hotfire::tune
