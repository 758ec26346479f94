#include "hotfire/run_monitor.h"
#include "hotfire/run_length.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <span>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace hotfire {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kMs = 1'000'000;

// A deterministic noise source for test data (the values only need to be reproducible here).
class TestNoise {
 public:
  explicit TestNoise(uint64_t seed) : state_(seed) {}
  double Normal() {
    // Sum of 12 uniforms minus 6: mean 0, variance 1, good enough for test data.
    double s = 0;
    for (int i = 0; i < 12; ++i) s += Uniform();
    return s - 6.0;
  }

 private:
  double Uniform() {
    state_ += 0x9e3779b97f4a7c15ULL;
    uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  uint64_t state_;
};

DetectorConfig FixedDeltaPassthrough(const std::string& name, double delta, double lambda) {
  DetectorConfig d;
  d.name = name;
  d.kind = PassthroughResidualConfig{"r"};
  d.delta.method = DeltaMethod::kFixed;
  d.delta.fixed_delta = delta;
  d.cusum.lambda = lambda;
  return d;
}

RunConfig OneChannelRun(std::vector<DetectorConfig> detectors) {
  RunConfig config;
  config.run_id = "test";
  config.sample_rate_hz = 1000;
  config.channels = {{"r", "", false, ChannelRole::kOther}};
  config.detectors = std::move(detectors);
  return config;
}

struct Replay {
  std::vector<std::vector<DetectorOutput>> outputs;  // [sample][detector]
  std::vector<AlarmEvent> events;
};

Replay RunValues(RunMonitor& monitor, const std::vector<double>& values) {
  Replay replay;
  for (size_t i = 0; i < values.size(); ++i) {
    std::vector<DetectorOutput> out(monitor.detector_count());
    const double raw[] = {values[i]};
    monitor.Step(static_cast<int64_t>(i) * kMs, raw, out, &replay.events);
    replay.outputs.push_back(out);
  }
  monitor.Finish(&replay.events);
  return replay;
}

TEST(RunMonitorTest, FixedDeltaCusumMatchesHandComputedSums) {
  auto monitor = RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("d", 1.0, 2.0)}));
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  const Replay r = RunValues(*monitor, {0.5, 2, 2, 2, -3, -3, -3, 0});
  // S1 = max(S1 + r - 1, 0), S2 = max(S2 - r - 1, 0), flag when S > 2 (Eq. 7), by hand:
  const double s1[] = {0, 1, 2, 3, 0, 0, 0, 0};
  const double s2[] = {0, 0, 0, 0, 2, 4, 6, 5};
  const bool f1[] = {false, false, false, true, false, false, false, false};
  const bool f2[] = {false, false, false, false, false, true, true, true};
  for (int i = 0; i < 8; ++i) {
    SCOPED_TRACE(i);
    const DetectorOutput& o = r.outputs[i][0];
    EXPECT_EQ(o.state, DetectorState::kMonitoring);
    EXPECT_DOUBLE_EQ(o.delta, 1.0);
    EXPECT_DOUBLE_EQ(o.s1, s1[i]);
    EXPECT_DOUBLE_EQ(o.s2, s2[i]);
    EXPECT_EQ(o.flag_s1, f1[i]);
    EXPECT_EQ(o.flag_s2, f2[i]);
  }
  // Episodes: S1 on sample 3 only; S2 from sample 5 to the end, closed by Finish.
  ASSERT_EQ(r.events.size(), 4u);
  EXPECT_EQ(r.events[0].kind, AlarmEvent::Kind::kRaised);
  EXPECT_EQ(r.events[0].direction, FlagDirection::kS1);
  EXPECT_EQ(r.events[0].start_ns, 3 * kMs);
  EXPECT_EQ(r.events[1].kind, AlarmEvent::Kind::kCleared);
  EXPECT_EQ(r.events[1].end_ns, 3 * kMs);
  EXPECT_EQ(r.events[1].decided_ns, 4 * kMs);
  EXPECT_EQ(r.events[2].direction, FlagDirection::kS2);
  EXPECT_EQ(r.events[2].start_ns, 5 * kMs);
  EXPECT_EQ(r.events[3].kind, AlarmEvent::Kind::kCleared);
  EXPECT_EQ(r.events[3].end_ns, 7 * kMs);
}

TEST(RunMonitorTest, WarmUpEndsWhenReferenceAndThetaResidualsExist) {
  DetectorConfig d;
  d.name = "sig";
  d.kind = SignalResidualConfig{"r", {ReferenceKind::kRollingMean, 2, 0}};
  d.delta = {.method = DeltaMethod::kStandardDeviation, .theta_samples = 3, .t_det = 1.0, .alpha = 0.0};
  d.cusum.lambda = 2.0;
  auto monitor = RunMonitor::Create(OneChannelRun({d}));
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  const Replay r = RunValues(*monitor, {0, 2, 4, 4, 10});
  // Samples 0-1 fill the reference: no residual. Residuals: 4-1 = 3, 4-3 = 1, 10-4 = 6.
  EXPECT_TRUE(std::isnan(r.outputs[0][0].residual));
  EXPECT_TRUE(std::isnan(r.outputs[1][0].residual));
  EXPECT_DOUBLE_EQ(r.outputs[2][0].residual, 3.0);
  EXPECT_DOUBLE_EQ(r.outputs[3][0].residual, 1.0);
  EXPECT_DOUBLE_EQ(r.outputs[4][0].residual, 6.0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(r.outputs[i][0].state, DetectorState::kWarmingUp) << i;
    EXPECT_TRUE(std::isnan(r.outputs[i][0].delta)) << i;
    EXPECT_EQ(r.outputs[i][0].s1, 0.0);
  }
  // Window {3, 1, 6}: mean 10/3, population variance 114/27.
  const double delta = std::sqrt(114.0 / 27.0);
  EXPECT_EQ(r.outputs[4][0].state, DetectorState::kMonitoring);
  EXPECT_NEAR(r.outputs[4][0].delta, delta, 1e-12);
  EXPECT_NEAR(r.outputs[4][0].s1, 6.0 - delta, 1e-12);  // sums start at 0 when the warm-up ends
  EXPECT_FALSE(r.outputs[4][0].flag_s1);                 // 3.95 < 2 * 2.05
}

TEST(RunMonitorTest, ArmingScheduleSilencesACommandedTransient) {
  RunConfig config = OneChannelRun({FixedDeltaPassthrough("d", 1.0, 2.0)});
  std::vector<double> values(30, 0.0);
  for (int i = 10; i < 20; ++i) values[i] = 5.0;  // a "transient" in samples 10-19

  auto unarmed = RunMonitor::Create(config);
  ASSERT_TRUE(unarmed.ok());
  const Replay without = RunValues(*unarmed, values);
  EXPECT_TRUE(without.outputs[11][0].flag_s1);  // the same data does raise a flag when armed

  config.arming = {{10 * kMs, "d", false}, {20 * kMs, "", true}};
  auto armed = RunMonitor::Create(config);
  ASSERT_TRUE(armed.ok());
  const Replay with = RunValues(*armed, values);
  for (int i = 10; i < 20; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(with.outputs[i][0].state, DetectorState::kDisarmed);
    EXPECT_FALSE(with.outputs[i][0].flag_s1);
    EXPECT_EQ(with.outputs[i][0].s1, 0.0);
  }
  EXPECT_EQ(with.outputs[20][0].state, DetectorState::kMonitoring);
  EXPECT_EQ(with.outputs[20][0].s1, 0.0);  // re-armed with empty sums: nothing pre-loaded
  EXPECT_TRUE(with.events.empty());
}

TEST(RunMonitorTest, LiveDisarmAppliesFromTheNextSample) {
  auto monitor = RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("d", 1.0, 2.0)}));
  ASSERT_TRUE(monitor.ok());
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  const double high[] = {5.0};
  monitor->Step(0, high, out, &events);
  EXPECT_EQ(out[0].state, DetectorState::kMonitoring);
  monitor->SetArmed(0, false);
  monitor->Step(kMs, high, out, &events);
  EXPECT_EQ(out[0].state, DetectorState::kDisarmed);
  EXPECT_FALSE(out[0].flag_s1);
  monitor->SetArmed(-1, true);
  monitor->Step(2 * kMs, high, out, &events);
  EXPECT_EQ(out[0].state, DetectorState::kMonitoring);
  EXPECT_DOUBLE_EQ(out[0].s1, 4.0);
}

TEST(RunMonitorTest, InvalidSampleHoldsStateAndLaterOutputsAreUnchanged) {
  DetectorConfig d;
  d.name = "sig";
  d.kind = SignalResidualConfig{"r", {ReferenceKind::kRollingMean, 5, 0}};
  d.delta = {.method = DeltaMethod::kStandardDeviation, .theta_samples = 10, .t_det = 3.0, .alpha = 0.9};
  TestNoise noise(7);
  std::vector<double> clean(200);
  for (double& v : clean) v = 100.0 + noise.Normal();
  std::vector<double> dirty = clean;
  dirty.insert(dirty.begin() + 100, std::nan(""));
  dirty.insert(dirty.begin() + 150, INFINITY);

  auto a = RunMonitor::Create(OneChannelRun({d}));
  auto b = RunMonitor::Create(OneChannelRun({d}));
  ASSERT_TRUE(a.ok() && b.ok());
  const Replay ra = RunValues(*a, clean);
  const Replay rb = RunValues(*b, dirty);
  EXPECT_EQ(rb.outputs[100][0].state, DetectorState::kInputInvalid);
  EXPECT_EQ(rb.outputs[100][0].input_fault, InputFault::kNotFinite);
  EXPECT_FALSE(rb.outputs[100][0].flag_s1 || rb.outputs[100][0].flag_s2);
  EXPECT_EQ(rb.outputs[100][0].s1, ra.outputs[99][0].s1);  // held
  EXPECT_EQ(b->detector(0).input_fault_count(InputFault::kNotFinite), 2);
  for (size_t i = 0; i < clean.size(); ++i) {
    const size_t j = i < 100 ? i : (i < 149 ? i + 1 : i + 2);
    SCOPED_TRACE(i);
    EXPECT_EQ(std::memcmp(&ra.outputs[i][0].residual, &rb.outputs[j][0].residual, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&ra.outputs[i][0].delta, &rb.outputs[j][0].delta, sizeof(double)), 0);
    EXPECT_EQ(ra.outputs[i][0].s1, rb.outputs[j][0].s1);
    EXPECT_EQ(ra.outputs[i][0].s2, rb.outputs[j][0].s2);
  }
}

TEST(RunMonitorTest, RefusesASampleWhoseTimeDoesNotIncrease) {
  auto monitor = RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("d", 1.0, 2.0)}));
  ASSERT_TRUE(monitor.ok());
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  const double v[] = {3.0};
  monitor->Step(5 * kMs, v, out, &events);
  EXPECT_DOUBLE_EQ(out[0].s1, 2.0);
  monitor->Step(5 * kMs, v, out, &events);
  EXPECT_EQ(out[0].state, DetectorState::kInputInvalid);
  EXPECT_EQ(out[0].input_fault, InputFault::kTimeNotIncreasing);
  monitor->Step(4 * kMs, v, out, &events);
  EXPECT_EQ(out[0].input_fault, InputFault::kTimeNotIncreasing);
  monitor->Step(6 * kMs, v, out, &events);
  EXPECT_DOUBLE_EQ(out[0].s1, 4.0);  // the refused samples did not step the sums
  EXPECT_EQ(monitor->samples(), 2);
}

TEST(RunMonitorTest, GaugeRedlineLimitsAreInTheChannelsOwnUnit) {
  RunConfig config;
  config.channels = {{"p", "bar", true, ChannelRole::kOutletPressure}};
  DetectorConfig d;
  d.name = "redline";
  d.kind = RedlineConfig{"p", std::nan(""), 59.5};
  config.detectors = {d};
  auto monitor = RunMonitor::Create(config);
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  const double below[] = {59.4}, above[] = {59.6};
  monitor->Step(0, below, out, &events);
  EXPECT_FALSE(out[0].flag_s1);
  EXPECT_DOUBLE_EQ(out[0].estimate, 59.4e5 + 101325.0);  // absolute, in Pa
  monitor->Step(kMs, above, out, &events);
  EXPECT_TRUE(out[0].flag_s1);
  EXPECT_FALSE(out[0].flag_s2);
  EXPECT_EQ(monitor->detector(0).flag_names().s1, "p_above_high_limit");
}

// --- Validation: every error names the field that is wrong.

TEST(RunMonitorValidationTest, UnknownChannelNamesTheFieldAndTheChannels) {
  DetectorConfig d = FixedDeltaPassthrough("d", 1.0, 2.0);
  d.kind = PassthroughResidualConfig{"nope"};
  const auto monitor = RunMonitor::Create(OneChannelRun({d}));
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()),
              HasSubstr("detectors[0].passthrough.channel: no channel named 'nope' (channels: r)"));
}

TEST(RunMonitorValidationTest, BadThetaNamesItsPath) {
  DetectorConfig d = FixedDeltaPassthrough("d", 1.0, 2.0);
  d.delta.method = DeltaMethod::kStandardDeviation;
  d.delta.theta_samples = 1;
  const auto monitor = RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("ok", 1, 2), d}));
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()), HasSubstr("detectors[1].delta.theta_samples"));
}

TEST(RunMonitorValidationTest, DuplicateDetectorNameIsRefused) {
  const auto monitor =
      RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("d", 1, 2), FixedDeltaPassthrough("d", 1, 2)}));
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()),
              HasSubstr("detectors[1].name: 'd' is already the name of detectors[0]"));
}

TEST(RunMonitorValidationTest, ArmingCommandForUnknownDetectorIsRefused) {
  RunConfig config = OneChannelRun({FixedDeltaPassthrough("d", 1, 2)});
  config.arming = {{0, "x", false}};
  const auto monitor = RunMonitor::Create(config);
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()), HasSubstr("arming[0].detector: no detector named 'x'"));
}

TEST(RunMonitorValidationTest, RoleAndUnitMustAgree) {
  RunConfig config = OneChannelRun({FixedDeltaPassthrough("d", 1, 2)});
  config.channels[0] = {"r", "kg/s", false, ChannelRole::kInletPressure};
  const auto monitor = RunMonitor::Create(config);
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()), HasSubstr("channels[0].unit: 'kg/s' is a mass flow unit"));
}

TEST(RunMonitorValidationTest, RunWithoutDetectorsIsRefused) {
  EXPECT_EQ(RunMonitor::Create(OneChannelRun({})).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(RunMonitorValidationTest, BadDetectorNameCharactersAreRefused) {
  const auto monitor = RunMonitor::Create(OneChannelRun({FixedDeltaPassthrough("a b", 1, 2)}));
  ASSERT_EQ(monitor.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(monitor.status().message()), HasSubstr("detectors[0].name"));
}

// --- Model-based detectors on a synthetic water circuit, and the batching invariance.

// P1 ~ 60 bar, q ~ 3.5 kg/s, P2 from the steady state of Eq. (5) with c = 3e-3, plus noise, a
// step in P2 (a fault) at 3 s, invalid samples here and there.
struct CircuitData {
  std::vector<int64_t> t;
  std::vector<double> p1, p2, q;
};

CircuitData MakeCircuitData(int n, uint64_t seed) {
  TestNoise noise(seed);
  CircuitData data;
  const double c = 3e-3;
  for (int i = 0; i < n; ++i) {
    const double q = 3.5 + 0.002 * noise.Normal();
    const double p1 = 60e5 + 200 * noise.Normal();
    double dp = std::pow(std::pow(q, 0.875) / c, 2.0);
    double p2 = p1 - dp + 50 * noise.Normal() - (i >= 3000 ? 2000.0 : 0.0);
    data.t.push_back(static_cast<int64_t>(i) * kMs);
    data.p1.push_back(p1);
    data.p2.push_back(i == 1234 ? std::nan("") : p2);
    data.q.push_back(i == 2345 ? -1.0 : q);
  }
  return data;
}

RunConfig CircuitRun() {
  RunConfig config;
  config.run_id = "circuit";
  config.channels = {{"p_in", "Pa", false, ChannelRole::kInletPressure},
                     {"p_out", "Pa", false, ChannelRole::kOutletPressure},
                     {"q", "kg/s", false, ChannelRole::kMassFlow}};
  DetectorConfig sig;
  sig.name = "signal_std";
  sig.kind = SignalResidualConfig{"p_out", {ReferenceKind::kRollingMean, 200, 0}};
  sig.delta.theta_samples = 100;
  DetectorConfig sig_max = sig;
  sig_max.name = "signal_max";
  sig_max.delta.method = DeltaMethod::kMaxAbs;
  sig_max.delta.t_det = 1.0;
  sig_max.cusum.lambda = 7.0;
  DetectorConfig rls;
  rls.name = "rls";
  RlsResidualConfig rc;
  rc.inlet_pressure = "p_in";
  rc.outlet_pressure = "p_out";
  rc.mass_flow = "q";
  rc.reference.reference_samples = 200;
  rls.kind = rc;
  rls.delta.theta_samples = 100;
  DetectorConfig ekf;
  ekf.name = "ekf";
  EkfResidualConfig ec;
  ec.inlet_pressure = "p_in";
  ec.outlet_pressure = "p_out";
  ec.mass_flow = "q";
  ec.b = 1480.0 * 1480.0 / 1e-3;
  ekf.kind = ec;
  ekf.delta.theta_samples = 100;
  DetectorConfig redline;
  redline.name = "redline";
  redline.kind = RedlineConfig{"p_out", 49.0e5, 52.0e5};
  config.detectors = {sig, sig_max, rls, ekf, redline};
  return config;
}

void ExpectSameOutput(const DetectorOutput& a, const DetectorOutput& b) {
  // Bit for bit, NaN included.
  EXPECT_EQ(std::memcmp(&a.residual, &b.residual, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.delta, &b.delta, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.s1, &b.s1, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.s2, &b.s2, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.estimate, &b.estimate, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.nis, &b.nis, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.covariance, &b.covariance, sizeof(double)), 0);
  EXPECT_EQ(a.flag_s1, b.flag_s1);
  EXPECT_EQ(a.flag_s2, b.flag_s2);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.input_fault, b.input_fault);
  EXPECT_EQ(a.delta_at_floor, b.delta_at_floor);
}

class BatchingTest : public ::testing::TestWithParam<int> {};

TEST_P(BatchingTest, OutputsDoNotDependOnBatchSize) {
  const CircuitData data = MakeCircuitData(6000, 11);
  auto reference = RunMonitor::Create(CircuitRun());
  ASSERT_TRUE(reference.ok()) << reference.status();
  const int detectors = reference->detector_count();
  std::vector<DetectorOutput> expected;
  std::vector<AlarmEvent> expected_events;
  for (size_t i = 0; i < data.t.size(); ++i) {
    std::vector<DetectorOutput> out(detectors);
    const double raw[] = {data.p1[i], data.p2[i], data.q[i]};
    reference->Step(data.t[i], raw, out, &expected_events);
    expected.insert(expected.end(), out.begin(), out.end());
  }
  reference->Finish(&expected_events);

  // Batches of GetParam() samples (0: random sizes 1-500), and the monitor moved between them,
  // as a server would hold it.
  auto monitor = RunMonitor::Create(CircuitRun());
  ASSERT_TRUE(monitor.ok());
  std::mt19937 sizes(static_cast<unsigned>(GetParam()));
  std::vector<DetectorOutput> got;
  std::vector<AlarmEvent> events;
  size_t i = 0;
  while (i < data.t.size()) {
    size_t n = GetParam() > 0 ? static_cast<size_t>(GetParam()) : 1 + sizes() % 500;
    n = std::min(n, data.t.size() - i);
    const std::span<const double> columns[] = {std::span(data.p1).subspan(i, n), std::span(data.p2).subspan(i, n),
                                               std::span(data.q).subspan(i, n)};
    monitor->StepBatch(std::span(data.t).subspan(i, n), columns, &got, &events);
    RunMonitor moved = std::move(*monitor);
    monitor.emplace(std::move(moved));
    i += n;
  }
  monitor->Finish(&events);
  ASSERT_EQ(got.size(), expected.size());
  for (size_t k = 0; k < got.size(); ++k) {
    SCOPED_TRACE(k);
    ExpectSameOutput(got[k], expected[k]);
    if (::testing::Test::HasFailure()) break;
  }
  ASSERT_EQ(events.size(), expected_events.size());
  for (size_t k = 0; k < events.size(); ++k) {
    EXPECT_EQ(events[k].kind, expected_events[k].kind);
    EXPECT_EQ(events[k].detector, expected_events[k].detector);
    EXPECT_EQ(events[k].start_ns, expected_events[k].start_ns);
    EXPECT_EQ(events[k].end_ns, expected_events[k].end_ns);
  }
}

INSTANTIATE_TEST_SUITE_P(BatchSizes, BatchingTest, ::testing::Values(1, 3, 50, 1000, 6000, 0));

TEST(RunMonitorTest, ModelDetectorsReportTheirInputFaults) {
  const CircuitData data = MakeCircuitData(3000, 3);
  auto monitor = RunMonitor::Create(CircuitRun());
  ASSERT_TRUE(monitor.ok());
  std::vector<DetectorOutput> out(monitor->detector_count());
  std::vector<AlarmEvent> events;
  for (size_t i = 0; i < data.t.size(); ++i) {
    const double raw[] = {data.p1[i], data.p2[i], data.q[i]};
    monitor->Step(data.t[i], raw, out, &events);
    if (i == 1234) {
      for (int d = 0; d < monitor->detector_count(); ++d) {
        EXPECT_EQ(out[d].state, DetectorState::kInputInvalid) << d;
        EXPECT_EQ(out[d].input_fault, InputFault::kNotFinite) << d;
      }
    }
    if (i == 2345) {
      EXPECT_EQ(out[2].input_fault, InputFault::kNonPositiveFlow);  // rls
      EXPECT_EQ(out[3].input_fault, InputFault::kNonPositiveFlow);  // ekf
      EXPECT_EQ(out[0].input_fault, InputFault::kNone);             // the signal detector does not read q
    }
  }
  // Every model-based detector monitors by the end, on clean steady data.
  for (int d = 0; d < monitor->detector_count(); ++d) EXPECT_EQ(out[d].state, DetectorState::kMonitoring) << d;
  // P1 < P2 is a defined per-sample outcome too.
  const double inverted[] = {40e5, 50e5, 3.5};
  monitor->Step(data.t.back() + kMs, inverted, out, &events);
  EXPECT_EQ(out[2].input_fault, InputFault::kNegativePressureDrop);
  EXPECT_EQ(out[3].input_fault, InputFault::kNegativePressureDrop);
}

TEST(RunMonitorTest, LambdaComesFromTheFalseAlarmTargetAtTheRunsSampleRate) {
  DetectorConfig d;
  d.name = "target";
  d.kind = PassthroughResidualConfig{"r"};
  d.delta.t_det = 2.0;
  d.cusum.target_false_alarms_per_hour = 0.5;
  d.cusum.residual_variance_ratio = 3.0;
  RunConfig config = OneChannelRun({d});
  config.sample_rate_hz = 250;
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(config);
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  const absl::StatusOr<double> expected = LambdaForFalseAlarmRate(0.5, 250, 2.0, 3.0);
  ASSERT_TRUE(expected.ok());
  EXPECT_EQ(monitor->config().detectors[0].cusum.lambda, *expected);
  EXPECT_LE(PredictedFalseAlarmsPerHour(*expected, 2.0, 250, 3.0), 0.5);

  d.delta.method = DeltaMethod::kFixed;
  d.delta.fixed_delta = 1.0;
  EXPECT_EQ(RunMonitor::Create(OneChannelRun({d})).status().message(),
            "detectors[0].cusum.target_false_alarms_per_hour: needs a standard-deviation delta (delta = t_det "
            "sigma is what the run-length theory assumes); set lambda instead");
}

}  // namespace
}  // namespace hotfire
