#include "hotfire/sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/sim/fluid_properties.h"
#include "sim/plant_reference.h"

namespace hotfire::sim {
namespace {

using namespace ::hotfire::sim::test_plant;  // NOLINT(build/namespaces): the shared plant reference

bool SameBytes(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// --- Determinism -------------------------------------------------------------------------------

class ScenarioSeedTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(ScenarioSeedTest, SameSeedGivesIdenticalBytesAndAnotherSeedDiffers) {
  ScenarioOptions o;
  o.duration_s = 8.0;
  o.leak_onset_s = 5.0;
  o.leak_end_s = 7.0;
  o.stop_time_s = 7.5;
  o.seed = GetParam();
  const SimulatedRun a = MustSimulate(o);
  const SimulatedRun b = MustSimulate(o);
  o.seed = GetParam() + 1;
  const SimulatedRun c = MustSimulate(o);
  ASSERT_EQ(a.recording.size(), 8000);
  EXPECT_EQ(a.recording.time_ns, b.recording.time_ns);
  for (size_t ch = 0; ch < a.recording.columns.size(); ++ch) {
    EXPECT_TRUE(SameBytes(a.recording.columns[ch], b.recording.columns[ch])) << ch;
    int equal = 0;
    for (int64_t i = 0; i < a.recording.size(); ++i) {
      equal += a.recording.columns[ch][i] == c.recording.columns[ch][i];
    }
    EXPECT_LT(equal, 10) << "channel " << ch << " hardly depends on the seed";
  }
  EXPECT_TRUE(SameBytes(a.true_p2, b.true_p2));
  EXPECT_TRUE(SameBytes(a.true_leak_kg_s, b.true_leak_kg_s));
  EXPECT_TRUE(SameBytes(a.true_c, b.true_c));
  EXPECT_FALSE(SameBytes(a.true_p2, c.true_p2));  // the supply ripple is random too
}

INSTANTIATE_TEST_SUITE_P(Seeds, ScenarioSeedTest, ::testing::Values(1u, 2u, 987654321u));

TEST(ScenarioTest, LeakDoesNotChangeTheNoiseOrRippleRealisation) {
  // Streams per purpose: the fault-free twin of a run differs from it only through the leak.
  ScenarioOptions o;
  o.duration_s = 8.0;
  o.leak_onset_s = 5.0;
  o.leak_end_s = 7.0;
  const SimulatedRun leaky = MustSimulate(o);
  o.leak_fraction = 0.0;
  const SimulatedRun clean = MustSimulate(o);
  const int64_t onset = IndexAt(leaky, 5.0);
  for (size_t ch = 0; ch < leaky.recording.columns.size(); ++ch) {
    for (int64_t i = 0; i <= onset; ++i) {
      ASSERT_EQ(leaky.recording.columns[ch][i], clean.recording.columns[ch][i]) << ch << " " << i;
    }
  }
  EXPECT_NE(leaky.recording.columns[kPout][IndexAt(leaky, 6.5)],
            clean.recording.columns[kPout][IndexAt(leaky, 6.5)]);
}

// --- Steady state against the closed form ------------------------------------------------------

struct OperatingPoint {
  double setpoint_pa;
  double outlet_area_scale;
};

void PrintTo(const OperatingPoint& p, std::ostream* os) {
  *os << p.setpoint_pa << " Pa, outlet area x" << p.outlet_area_scale;
}

class ScenarioEquilibriumTest : public ::testing::TestWithParam<OperatingPoint> {};

TEST_P(ScenarioEquilibriumTest, FaultFreeSteadyStateMatchesTheBisectionEquilibrium) {
  ScenarioOptions o = Quiet(9.0);
  o.setpoint_pa = GetParam().setpoint_pa;
  o.outlet_area_scale = GetParam().outlet_area_scale;
  const SimulatedRun run = MustSimulate(o);
  ReferenceSection ref;
  ref.outlet_cda *= GetParam().outlet_area_scale;
  const double p2 = ref.EquilibriumP2(GetParam().setpoint_pa);
  const double q = ref.Outflow(p2);
  for (int64_t i = IndexAt(run, 7.0); i < run.recording.size(); ++i) {
    ASSERT_NEAR(run.true_p2[i], p2, 1e-3) << i;
    ASSERT_NEAR(run.recording.columns[kPout][i], p2, 1e-3) << i;
    ASSERT_NEAR(run.recording.columns[kPin][i], GetParam().setpoint_pa, 1e-3) << i;
    ASSERT_NEAR(run.recording.columns[kQ][i], q, 1e-9) << i;
    ASSERT_NEAR(run.true_c[i], ref.C(), 1e-15) << i;
    ASSERT_EQ(run.true_leak_kg_s[i], 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Points, ScenarioEquilibriumTest,
                         ::testing::Values(OperatingPoint{60e5, 1.0}, OperatingPoint{40e5, 1.0},
                                           OperatingPoint{80e5, 1.0}, OperatingPoint{60e5, 0.8},
                                           OperatingPoint{60e5, 1.3}));

// --- Richer than the detectors' model ----------------------------------------------------------

TEST(ScenarioTest, NoiseFreeSteadyStateSatisfiesEq5WithTheTrueDriftingC) {
  ScenarioOptions o = Quiet(30.0);
  o.heat_load_w = ScenarioOptions{}.heat_load_w;  // c drifts by ~2% over the run
  const SimulatedRun run = MustSimulate(o);
  const auto& r = run.recording.columns;
  const int64_t first = IndexAt(run, 6.0);
  EXPECT_GT(run.true_c.back() / run.true_c[first], 1.01);
  for (int64_t i = first; i < run.recording.size(); ++i) {
    const double q = r[kQ][i];
    const double eq5 = run.true_c[i] * std::pow(q, 0.125) * std::sqrt(r[kPin][i] - r[kPout][i]);
    // The 20 ms flow-meter lag on a flow drifting < 0.1%/s leaves < 2e-5 relative.
    ASSERT_NEAR(eq5 / q, 1.0, 5e-5) << "t = " << run.recording.time_ns[i] * 1e-9;
  }
}

TEST(ScenarioTest, PressureDynamicsDepartFromEq6DuringASetpointChange) {
  // Lag-free sensors so that only the model differs. Eq. (6) takes the measured outlet flow for
  // the inflow's q^0.125 (and has no outlet law), so during a transient its net inflow
  // c q_out^0.125 sqrt(P1 - P2) - q_out is (q_out / q_in)^(1/8) off: about 7/8 of the true
  // net inflow (q_in - q_out) = (dP2/dt) / b.
  ScenarioOptions o = Quiet(12.0);
  o.setpoint_changes = {{7.0, 50e5}};
  o.p_in.time_constant_s = o.p_out.time_constant_s = o.q.time_constant_s = 0.0;
  o.t_out.time_constant_s = 0.0;
  const SimulatedRun run = MustSimulate(o);
  const auto& r = run.recording.columns;
  auto rates = [&](int64_t i, double* eq6_net, double* true_net) {
    const double b = std::pow(WaterSoundSpeed(r[kTout][i]), 2) / 1e-3;
    const double dp2_dt = (run.true_p2[i + 1] - run.true_p2[i - 1]) / 2e-3;
    *true_net = dp2_dt / b;
    *eq6_net = run.true_c[i] * std::pow(r[kQ][i], 0.125) * std::sqrt(r[kPin][i] - r[kPout][i]) - r[kQ][i];
  };
  double eq6_net, true_net;
  // Steady before the change: both vanish.
  for (int64_t i = IndexAt(run, 5.0); i < IndexAt(run, 7.0); ++i) {
    rates(i, &eq6_net, &true_net);
    ASSERT_NEAR(true_net, 0.0, 1e-7);
    ASSERT_NEAR(eq6_net, 0.0, 1e-7);
  }
  // Mid-ramp (steepest at 7.5 s, P2 falling by ~ pi/2 * 8.3 bar/s).
  const int64_t mid = IndexAt(run, 7.5);
  rates(mid, &eq6_net, &true_net);
  EXPECT_LT(true_net, -2e-4);
  EXPECT_NEAR(eq6_net / true_net, 0.875, 0.02);
}

// --- The leak -----------------------------------------------------------------------------------

class ScenarioLeakTest : public ::testing::TestWithParam<double> {};

TEST_P(ScenarioLeakTest, LeakLowersP2AndMeasuredFlowToTheNewEquilibrium) {
  const double f = GetParam();
  ScenarioOptions o = Quiet(12.0);
  o.leak_fraction = f;
  o.leak_onset_s = 6.0;
  o.leak_end_s = 10.0;
  o.leak_fluctuation_scale = 0.0;
  const SimulatedRun run = MustSimulate(o);
  const ReferenceSection ref;
  const double p2_nominal = ref.EquilibriumP2(60e5);
  const double p2_leak = ref.EquilibriumP2(60e5, f);
  const double q_leak_outlet = ref.Outflow(p2_leak);
  // A 0.5% leak: P2 about 7 kPa lower, the measured (outlet) flow about 0.1% lower.
  EXPECT_LT(p2_leak, p2_nominal - f * 1.2e6);
  EXPECT_LT(q_leak_outlet, ref.Outflow(p2_nominal));
  const auto& r = run.recording.columns;
  EXPECT_NEAR(r[kPout][IndexAt(run, 5.9)], p2_nominal, 1e-3);
  for (int64_t i = IndexAt(run, 7.5); i < IndexAt(run, 9.7); ++i) {  // fully open
    ASSERT_NEAR(run.true_p2[i], p2_leak, 1e-3) << i;
    ASSERT_NEAR(r[kQ][i], q_leak_outlet, 1e-9) << i;
    ASSERT_NEAR(run.true_leak_kg_s[i], f * q_leak_outlet, 1e-9) << i;
  }
  for (int64_t i = IndexAt(run, 11.0); i < run.recording.size(); ++i) {  // closed: back to nominal
    ASSERT_NEAR(r[kPout][i], p2_nominal, 1e-3) << i;
    ASSERT_EQ(run.true_leak_kg_s[i], 0.0) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Fractions, ScenarioLeakTest, ::testing::Values(0.005, 0.01, 0.05));

TEST(ScenarioTest, LeakAreaFluctuatesAroundItsMeanAndNeverGoesNegative) {
  ScenarioOptions o = Quiet(12.0);
  o.leak_onset_s = 4.0;
  o.leak_end_s = 11.5;
  o.leak_fraction = 0.01;
  const SimulatedRun run = MustSimulate(o);
  double sum = 0, sum2 = 0, n = 0;
  for (int64_t i = 0; i < run.recording.size(); ++i) {
    ASSERT_GE(run.true_leak_kg_s[i], 0.0);
    const double t = run.recording.time_ns[i] * 1e-9;
    if (t < 4.0 || t > 11.5) {
      ASSERT_EQ(run.true_leak_kg_s[i], 0.0) << t;
    }
    if (t < 5.5 || t > 11.0) continue;
    const double x = run.true_leak_kg_s[i] / (0.01 * run.recording.columns[kQ][i]);  // m(t)
    sum += x;
    sum2 += x * x;
    ++n;
  }
  const double mean = sum / n, std = std::sqrt(sum2 / n - mean * mean);
  // m = 1 + sines (variance sum a^2 / 2 = 0.0675) + OU noise (0.0225): std 0.30 in theory, over
  // 5.5 s of a 1.3 Hz sine the sample std wanders by some 10%.
  EXPECT_NEAR(mean, 1.0, 0.1);
  EXPECT_NEAR(std, 0.30, 0.06);
}

// --- Sensor noise -------------------------------------------------------------------------------

// Pooled std over [t0, t1] of a std growing linearly from s0 at 0 to s1 at duration:
// sqrt of the mean of sigma(t)^2.
double PooledStd(double s0, double s1, double duration, double t0, double t1) {
  auto sigma = [&](double t) { return s0 + (s1 - s0) * t / duration; };
  const double a = sigma(t0), b = sigma(t1);
  return std::sqrt((a * a + a * b + b * b) / 3.0);
}

double MeasuredStd(const SimulatedRun& noisy, const SimulatedRun& clean, int ch, double t0, double t1) {
  double sum = 0, sum2 = 0;
  int64_t n = 0;
  for (int64_t i = IndexAt(noisy, t0); i < IndexAt(noisy, t1); ++i, ++n) {
    const double d = noisy.recording.columns[ch][i] - clean.recording.columns[ch][i];
    sum += d;
    sum2 += d * d;
  }
  return std::sqrt(sum2 / n - (sum / n) * (sum / n));
}

TEST(ScenarioTest, SensorNoiseStdGrowsLinearlyFromItsStartToItsEndValue) {
  // The noise-free twin (noise_scale = 0) has the same plant trajectory and the same lagged
  // readings, so the difference of the two runs is the sensor noise alone.
  ScenarioOptions o;
  o.duration_s = 20.0;
  o.stop_time_s = 15.0;
  o.leak_fraction = 0.0;
  o.noise_scale = 1.5;
  const SimulatedRun noisy = MustSimulate(o);
  o.noise_scale = 0.0;
  const SimulatedRun clean = MustSimulate(o);
  const struct {
    int channel;
    SensorModel model;
  } channels[] = {{kPin, o.p_in}, {kPout, o.p_out}, {kQ, o.q}, {kTin, o.t_in}, {kTout, o.t_out}};
  for (const auto& c : channels) {
    // 4000 samples: the std's standard error is 1.1%; 4% is ~3.5 sigma.
    EXPECT_NEAR(MeasuredStd(noisy, clean, c.channel, 0.0, 4.0) /
                    (1.5 * PooledStd(c.model.noise_std_start, c.model.noise_std_end, 20.0, 0.0, 4.0)),
                1.0, 0.04) << c.channel;
    EXPECT_NEAR(MeasuredStd(noisy, clean, c.channel, 16.0, 20.0) /
                    (1.5 * PooledStd(c.model.noise_std_start, c.model.noise_std_end, 20.0, 16.0, 20.0)),
                1.0, 0.04) << c.channel;
  }
}

TEST(ScenarioTest, LeakAddsP2SensorNoiseInQuadrature) {
  ScenarioOptions o;
  o.duration_s = 12.0;
  o.leak_onset_s = 4.0;
  o.leak_end_s = 11.5;
  o.leak_onset_ramp_s = 0.1;
  o.leak_close_ramp_s = 0.1;
  const SimulatedRun noisy = MustSimulate(o);
  o.noise_scale = 0.0;
  const SimulatedRun clean = MustSimulate(o);  // same plant, the leak's own fluctuations included
  const double base = PooledStd(50.0, 150.0, 12.0, 5.0, 11.0);
  EXPECT_NEAR(MeasuredStd(noisy, clean, kPout, 5.0, 11.0) / std::hypot(base, 80.0), 1.0, 0.04);
  EXPECT_NEAR(MeasuredStd(noisy, clean, kPout, 0.0, 3.9) / PooledStd(50.0, 150.0, 12.0, 0.0, 3.9),
              1.0, 0.05);
}

TEST(ScenarioTest, QuantizationRoundsReadingsToTheStep) {
  ScenarioOptions o = Quiet(3.0);
  o.noise_scale = 1.0;
  o.p_out.quantization = 100.0;
  o.q.quantization = 0.01;
  const SimulatedRun run = MustSimulate(o);
  for (int64_t i = 0; i < run.recording.size(); ++i) {
    const double p = run.recording.columns[kPout][i];
    ASSERT_EQ(p, 100.0 * std::round(p / 100.0));
    const double q = run.recording.columns[kQ][i];
    ASSERT_NEAR(q / 0.01, std::round(q / 0.01), 1e-9);
  }
}

// --- Time base, labels, integration ------------------------------------------------------------

TEST(ScenarioTest, SampleIIsAtIOverTheSampleRate) {
  ScenarioOptions o = Quiet(2.0);
  o.sample_rate_hz = 300.0;
  const SimulatedRun run = MustSimulate(o);
  ASSERT_EQ(run.recording.size(), 600);
  for (int64_t i = 0; i < run.recording.size(); ++i) {
    ASSERT_EQ(run.recording.time_ns[i], std::llround(i * 1e9 / 300.0));
  }
  o.sample_rate_hz = 1000.0;
  const SimulatedRun at_khz = MustSimulate(o);
  for (int64_t i = 0; i < at_khz.recording.size(); ++i) ASSERT_EQ(at_khz.recording.time_ns[i], i * 1'000'000);
}

TEST(ScenarioTest, LabelsCoverStartupSetpointChangesLeakAndStop) {
  ScenarioOptions o;
  o.sample_rate_hz = 100.0;
  o.internal_step_s = 1e-3;  // labels do not depend on the physics: keep the test quick
  o.setpoint_changes = {{20.0, 50e5}, {28.0, 60e5}};
  const SimulatedRun run = MustSimulate(o);
  ASSERT_EQ(run.labels.size(), 5u);
  auto expect = [](const LabelInterval& l, int64_t start, int64_t end, LabelKind kind, const char* name) {
    EXPECT_EQ(l.start_ns, start) << name;
    EXPECT_EQ(l.end_ns, end) << name;
    EXPECT_EQ(l.kind, kind) << name;
    EXPECT_EQ(l.name, name);
  };
  expect(run.labels[0], 1'000'000'000, 5'500'000'000, LabelKind::kCommandedTransient, "start-up");
  expect(run.labels[1], 20'000'000'000, 23'000'000'000, LabelKind::kCommandedTransient, "set-point change");
  expect(run.labels[2], 28'000'000'000, 31'000'000'000, LabelKind::kCommandedTransient, "set-point change");
  expect(run.labels[3], 37'000'000'000, 48'500'000'000, LabelKind::kFault, "leak");
  expect(run.labels[4], 56'000'000'000, 59'990'000'000, LabelKind::kCommandedTransient, "stop");
  EXPECT_EQ(run.labels[4].end_ns, run.recording.time_ns.back());
  // And the signals agree: P1 set-point 50 bar between the changes, ambient after the stop.
  EXPECT_NEAR(run.recording.columns[kPin][IndexAt(run, 25.0)], 50e5, 5e3);
  EXPECT_NEAR(run.recording.columns[kPin][IndexAt(run, 59.0)], kAmbient, 5e3);
}

TEST(ScenarioTest, FaultFreeRunHasNoLeakLabelAndClipsLabelsToTheRun) {
  ScenarioOptions o = Quiet(4.0);
  const SimulatedRun run = MustSimulate(o);
  ASSERT_EQ(run.labels.size(), 1u);
  EXPECT_EQ(run.labels[0].name, "start-up");
  EXPECT_EQ(run.labels[0].end_ns, run.recording.time_ns.back());  // 5.5 s clipped to 3.999 s
}

TEST(ScenarioTest, HalvingTheInternalStepChangesLittle) {
  ScenarioOptions o = Quiet(6.0);
  o.supply_ripple_scale = 1.0;
  const SimulatedRun coarse = MustSimulate(o);
  o.internal_step_s = 10e-6;
  const SimulatedRun fine = MustSimulate(o);
  double worst_ramp = 0.0, worst_steady = 0.0;
  for (int64_t i = 0; i < coarse.recording.size(); ++i) {
    const double d = std::abs(coarse.true_p2[i] - fine.true_p2[i]);
    (i < IndexAt(coarse, 4.0) ? worst_ramp : worst_steady) =
        std::max(i < IndexAt(coarse, 4.0) ? worst_ramp : worst_steady, d);
  }
  // Backward Euler lags by ~h/2 * dP2/dt: 5 us * 3.3e6 Pa/s = 17 Pa at the steepest start-up.
  EXPECT_LT(worst_ramp, 40.0);
  EXPECT_LT(worst_steady, 1.0);  // ripple: ~1e3 Pa/s
}

TEST(ScenarioTest, ProgressIsReportedInOrderUpToOne) {
  ScenarioOptions o = Quiet(3.0);
  std::vector<double> seen;
  ASSERT_TRUE(Simulate(o, [&](double f) { seen.push_back(f); }).ok());
  ASSERT_GE(seen.size(), 3u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 1.0);
}

// --- The reference run --------------------------------------------------------------------------

class ReferenceRunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { run_ = new SimulatedRun(MustSimulate(ScenarioOptions{})); }
  static void TearDownTestSuite() { delete run_; }
  static SimulatedRun* run_;
};
SimulatedRun* ReferenceRunTest::run_ = nullptr;

TEST_F(ReferenceRunTest, IsSixtySecondsAtOneKilohertz) {
  ASSERT_EQ(run_->recording.size(), 60000);
  EXPECT_EQ(run_->recording.channel_names,
            (std::vector<std::string>{"p_in", "p_out", "q", "t_in", "t_out"}));
  EXPECT_EQ(run_->true_p2.size(), 60000u);
}

TEST_F(ReferenceRunTest, FiresAtSixtyBarWithFiftyBarAndThreePointFourKgPerSecondAtTheOutlet) {
  const auto& r = run_->recording.columns;
  for (double t : {10.0, 30.0, 50.0}) {
    const int64_t i = IndexAt(*run_, t);
    EXPECT_NEAR(r[kPin][i], 60e5, 0.1e5) << t;
    EXPECT_NEAR(run_->true_p2[i], 50.2e5, 0.25e5) << t;
    EXPECT_NEAR(r[kQ][i], 3.445, 0.03) << t;
  }
  EXPECT_NEAR(r[kPin][IndexAt(*run_, 0.5)], kAmbient, 3e3);
  EXPECT_NEAR(r[kQ][IndexAt(*run_, 59.5)], 0.0, 0.03);
}

TEST_F(ReferenceRunTest, WaterWarmsFromTwoNinetyToAboutThreeOFiveKelvin) {
  const auto& r = run_->recording.columns;
  EXPECT_NEAR(r[kTout][IndexAt(*run_, 2.0)], 290.0, 0.5);
  EXPECT_NEAR(r[kTout][IndexAt(*run_, 55.9)], 304.5, 1.0);
  EXPECT_NEAR(r[kTin][IndexAt(*run_, 55.9)], 290.0, 0.5);
  EXPECT_GT(run_->true_c[IndexAt(*run_, 55.9)] / run_->true_c[IndexAt(*run_, 2.0)], 1.015);
}

TEST_F(ReferenceRunTest, LeakIsHalfAPercentOfTheFlowBetweenTheEvents) {
  double sum = 0;
  int64_t n = 0;
  for (int64_t i = IndexAt(*run_, 38.5); i < IndexAt(*run_, 48.2); ++i, ++n) {
    sum += run_->true_leak_kg_s[i];
  }
  EXPECT_NEAR(sum / n / 3.445, 0.005, 0.0008);
  EXPECT_EQ(run_->true_leak_kg_s[IndexAt(*run_, 36.9)], 0.0);
  EXPECT_EQ(run_->true_leak_kg_s[IndexAt(*run_, 48.6)], 0.0);
}

TEST_F(ReferenceRunTest, EverySampleIsFiniteAndPhysical) {
  const auto& r = run_->recording.columns;
  for (int64_t i = 0; i < run_->recording.size(); ++i) {
    for (const auto& column : r) ASSERT_TRUE(std::isfinite(column[i])) << i;
    ASSERT_GE(run_->true_p2[i], kAmbient) << i;
    ASSERT_LE(run_->true_p2[i], 61e5) << i;
  }
}

// --- Validation ---------------------------------------------------------------------------------

struct BadOption {
  std::string name;
  std::function<void(ScenarioOptions&)> spoil;
  std::string message_prefix;
};

void PrintTo(const BadOption& b, std::ostream* os) { *os << b.name; }

class ScenarioValidationTest : public ::testing::TestWithParam<BadOption> {};

TEST_P(ScenarioValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  ScenarioOptions o;
  GetParam().spoil(o);
  const absl::Status status = ValidateScenario(o);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()).rfind(GetParam().message_prefix, 0), 0u) << status;
  EXPECT_EQ(Simulate(o).status(), status);
}

INSTANTIATE_TEST_SUITE_P(
    Fields, ScenarioValidationTest,
    ::testing::Values(
        BadOption{"duration", [](ScenarioOptions& o) { o.duration_s = 0; }, "duration_s: must be in (0, 3600], got 0"},
        BadOption{"too_few_samples", [](ScenarioOptions& o) { o.duration_s = 0.001; }, "duration_s: duration_s * sample_rate_hz"},
        BadOption{"sample_rate", [](ScenarioOptions& o) { o.sample_rate_hz = NAN; }, "sample_rate_hz:"},
        BadOption{"internal_step", [](ScenarioOptions& o) { o.internal_step_s = 0.01; }, "internal_step_s:"},
        BadOption{"setpoint", [](ScenarioOptions& o) { o.setpoint_pa = 1e5; }, "setpoint_pa: must be in [500000, 2e+07], got 100000"},
        BadOption{"outlet_area_scale", [](ScenarioOptions& o) { o.outlet_area_scale = 0; }, "outlet_area_scale:"},
        BadOption{"stop_before_startup", [](ScenarioOptions& o) { o.stop_time_s = 3.0; }, "stop_time_s: must be >= 3.5"},
        BadOption{"leak_fraction", [](ScenarioOptions& o) { o.leak_fraction = 0.5; }, "leak_fraction: must be in [0, 0.2], got 0.5"},
        BadOption{"leak_end", [](ScenarioOptions& o) { o.leak_end_s = 37.5; }, "leak_end_s: must be >= 38.2"},
        BadOption{"noise_scale", [](ScenarioOptions& o) { o.noise_scale = -1; }, "noise_scale:"},
        BadOption{"sensor", [](ScenarioOptions& o) { o.q.noise_std_end = -0.1; }, "q.noise_std_end:"},
        BadOption{"change_in_startup", [](ScenarioOptions& o) { o.setpoint_changes = {{2.0, 50e5}}; },
                  "setpoint_changes[0].time_s: must be >= 3.5"},
        BadOption{"changes_out_of_order", [](ScenarioOptions& o) { o.setpoint_changes = {{20.0, 50e5}, {20.5, 60e5}}; },
                  "setpoint_changes[1].time_s: must be >= 21"},
        BadOption{"change_after_stop", [](ScenarioOptions& o) { o.setpoint_changes = {{55.5, 50e5}}; },
                  "setpoint_changes[0].time_s: its ramp must end by stop_time_s"},
        BadOption{"change_setpoint", [](ScenarioOptions& o) { o.setpoint_changes = {{20.0, 3e7}}; },
                  "setpoint_changes[0].setpoint_pa:"},
        BadOption{"circuit", [](ScenarioOptions& o) { o.circuit.cavity_volume_m3 = 0; },
                  "circuit.cavity_volume_m3: must be > 0, got 0"}),
    [](const ::testing::TestParamInfo<BadOption>& info) { return info.param.name; });

TEST(ScenarioValidationTest, DefaultsAreValid) { EXPECT_TRUE(ValidateScenario(ScenarioOptions{}).ok()); }

}  // namespace
}  // namespace hotfire::sim
