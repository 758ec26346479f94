// Trend compensation (DetectorConfig::trend_samples, reference_trend.h): the residual of a
// rolling-mean reference minus its slow mean m, learnt only from samples the reference learned.
#include "hotfire/reference_trend.h"

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hotfire/run_monitor.h"
#include "support/one_channel_run.h"

namespace hotfire {
namespace {

constexpr int64_t kMs = 1'000'000;

// m is the plain mean of the learned residuals for the first T of them, then the recurrence
// m += (r - m) / T. Here against a direct sum over the history (long double), noise and all.
TEST(ReferenceTrendTest, TheBiasIsTheMeanOfTheLearnedResidualsThenAnExponentialAverage) {
  constexpr int64_t kT = 50;
  absl::StatusOr<ReferenceTrend> trend = ReferenceTrend::Create(kT);
  ASSERT_TRUE(trend.ok()) << trend.status();
  std::mt19937_64 random(7);
  std::normal_distribution<double> noise(3.0, 2.0);
  long double sum = 0;
  double naive = 0.0;
  for (int k = 1; k <= 200; ++k) {
    const double r = noise(random);
    const double adjusted = trend->Adjust(r, true);
    EXPECT_NEAR(adjusted, r - naive, 1e-12) << k;  // r minus m as it was before this sample
    if (k <= kT) {
      sum += r;
      naive = static_cast<double>(sum / k);
    } else {
      naive = naive + (r - naive) / kT;
    }
    EXPECT_NEAR(trend->bias(), naive, 1e-12) << k;
  }
}

TEST(ReferenceTrendTest, AHeldSampleIsCompensatedButNotLearned) {
  absl::StatusOr<ReferenceTrend> trend = ReferenceTrend::Create(10);
  ASSERT_TRUE(trend.ok());
  trend->Adjust(2.0, true);
  trend->Adjust(4.0, true);  // m = 3
  EXPECT_DOUBLE_EQ(trend->Adjust(100.0, false), 97.0);
  EXPECT_DOUBLE_EQ(trend->Adjust(50.0, false), 47.0);
  EXPECT_DOUBLE_EQ(trend->bias(), 3.0);
  trend->Restart();  // arming: the next learned sample sets m
  EXPECT_DOUBLE_EQ(trend->Adjust(8.0, true), 5.0);
  EXPECT_DOUBLE_EQ(trend->bias(), 8.0);
}

TEST(ReferenceTrendTest, TheHorizonIsBounded) {
  EXPECT_EQ(ReferenceTrend::Create(0).status().message(), "must be in [1, 100000000] samples, got 0");
  EXPECT_EQ(ReferenceTrend::Create(100'000'001).status().message(),
            "must be in [1, 100000000] samples, got 100000001");
}

// A signal detector on a ramp x = s * i: its rolling mean of the W preceding samples lags by
// s (W + 1) / 2, the raw residual's constant value (closed form). With the trend the detector's
// residual is that minus m: the lag itself at the first available sample (m = 0 then), 0 after.
RunConfig RampConfig(int64_t trend_samples, int64_t window) {
  DetectorConfig d = testing::FixedDeltaPassthrough(1.0, 5.0);
  d.name = "ramp";
  d.kind = SignalResidualConfig{"x", {ReferenceKind::kRollingMean, window, 0}};
  d.trend_samples = trend_samples;
  return testing::OneChannelRun("ramp", d);
}

TEST(ReferenceTrendTest, ASignalDetectorOnARampSeesNoResidualOnceTheLagIsLearnt) {
  constexpr int64_t kW = 20;
  constexpr double kSlope = 0.25;
  const double lag = kSlope * (kW + 1) / 2.0;  // 2.625
  for (const int64_t trend : {int64_t{0}, int64_t{100}}) {
    absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(RampConfig(trend, kW));
    ASSERT_TRUE(monitor.ok()) << monitor.status();
    std::vector<DetectorOutput> out(1);
    std::vector<AlarmEvent> events;
    for (int i = 0; i < 400; ++i) {
      monitor->Step((i + 1) * kMs, std::vector<double>{kSlope * i}, out, &events);
      if (i < kW) {
        EXPECT_TRUE(std::isnan(out[0].residual)) << i;  // the window warms up
        continue;
      }
      const double expected = trend == 0 || i == kW ? lag : 0.0;
      EXPECT_NEAR(out[0].residual, expected, 1e-9) << "trend " << trend << ", sample " << i;
    }
    // Without the trend the lag (2.6 δ a sample) builds S1 to a flag; with it nothing does.
    EXPECT_EQ(events.empty(), trend != 0) << trend;
  }
}

// The same ramp with a step of +10 at sample 200 and the hold on (closed form below): the step
// flags at once, and from sample 201 the detector holds, so neither the reference nor m learn: the
// residual is x minus the reference frozen with samples 181..200 in it, minus m frozen as it was
// after sample 200. If m kept learning while held, it would take the step away at 1/100 a sample.
TEST(ReferenceTrendTest, AHeldStepStaysInTheResidualWhole) {
  constexpr int64_t kW = 20;
  constexpr int64_t kT = 100;
  RunConfig config = RampConfig(kT, kW);
  config.detectors[0].hold.enabled = true;
  config.detectors[0].hold.settle_samples = 0;
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(config);
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  auto x = [](int i) { return 0.25 * i + (i >= 200 ? 10.0 : 0.0); };
  const double lag = 0.25 * (kW + 1) / 2.0;
  double frozen_reference = 0.0;  // the mean of x[181..200]
  for (int j = 181; j <= 200; ++j) frozen_reference += x(j) / kW;
  const double raw_200 = x(200) - (0.25 * (200 - (kW + 1) / 2.0));  // 10 + lag
  const double frozen_m = lag + (raw_200 - lag) / kT;               // m after sample 200 (count at kT)
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  for (int i = 0; i < 400; ++i) {
    monitor->Step((i + 1) * kMs, std::vector<double>{x(i)}, out, &events);
    if (i < 200) continue;
    const double expected = i == 200 ? 10.0 : x(i) - frozen_reference - frozen_m;
    EXPECT_NEAR(out[0].residual, expected, 1e-9) << i;
    EXPECT_TRUE(out[0].flag_s1) << i;
  }
}

TEST(ReferenceTrendTest, OnlyRollingReferencesOfSignalAndRlsDetectorsTakeATrend) {
  RunConfig calibration = RampConfig(100, 20);
  std::get<SignalResidualConfig>(calibration.detectors[0].kind).reference.kind = ReferenceKind::kCalibrationMean;
  EXPECT_EQ(RunMonitor::Create(calibration).status().message(),
            "detectors[0].trend: needs a rolling-mean reference (a calibration mean does not lag a drift)");
  RunConfig passthrough = RampConfig(100, 20);
  passthrough.detectors[0].kind = PassthroughResidualConfig{"x"};
  EXPECT_EQ(RunMonitor::Create(passthrough).status().message(),
            "detectors[0].trend: a passthrough detector has no rolling reference to compensate (trend is for "
            "signal and rls detectors)");
  EXPECT_EQ(RunMonitor::Create(RampConfig(-1, 20)).status().message(),
            "detectors[0].trend: must be in [1, 100000000] samples, got -1");
}

}  // namespace
}  // namespace hotfire
