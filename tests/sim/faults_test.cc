// The simulator's faults other than the leak (a blockage of the cooling channel, a drifting p_out
// sensor), the non-fault noise burst, circuit variants (cavity volume) and the commanded arming:
// each checked against values computed independently of the simulator (the section's laws
// restated here and solved by bisection, or the fault's definition evaluated by hand).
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
#include "hotfire/sim/scenario.h"
#include "sim/plant_reference.h"

namespace hotfire::sim {
namespace {

using namespace ::hotfire::sim::test_plant;  // NOLINT(build/namespaces): the shared plant reference

bool SameBytes(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

double SampleStd(const std::vector<double>& x) {
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / static_cast<double>(x.size() - 1));
}

// --- Fault kinds ---------------------------------------------------------------------------------

TEST(FaultKindTest, NamesRoundTripAndUnknownNamesAreRefused) {
  for (FaultKind kind : {FaultKind::kLeak, FaultKind::kBlockage, FaultKind::kSensorDrift}) {
    EXPECT_EQ(ParseFaultKind(FaultKindName(kind)), kind);
  }
  EXPECT_EQ(FaultKindName(FaultKind::kBlockage), "blockage");
  EXPECT_EQ(FaultKindName(FaultKind::kSensorDrift), "sensor_drift");
  EXPECT_FALSE(ParseFaultKind("none").has_value());
}

// --- The blockage --------------------------------------------------------------------------------

class BlockageTest : public ::testing::TestWithParam<double> {};

TEST_P(BlockageTest, LowersCAndP2AndFlowToTheOrificeLawEquilibriumThenRecovers) {
  const double f = GetParam();
  ScenarioOptions o = Quiet(14.0);
  o.blockages = {{6.0, 10.0, 1.0, 0.2, f}};
  const SimulatedRun run = MustSimulate(o);
  const ReferenceSection nominal;
  const ReferenceSection blocked{1.0 - f};
  const double p2_nominal = nominal.EquilibriumP2(60e5);
  const double p2_blocked = blocked.EquilibriumP2(60e5);
  // Less inlet conductance at the same feed: both P2 and the flow fall (the orifice law then
  // ties them: q = CdA sqrt(2 rho (P2 - P_ex))).
  ASSERT_LT(p2_blocked, p2_nominal);
  ASSERT_LT(blocked.Outflow(p2_blocked), nominal.Outflow(p2_nominal));
  const auto& r = run.recording.columns;
  EXPECT_NEAR(r[kPout][IndexAt(run, 5.9)], p2_nominal, 1e-3);
  for (int64_t i = IndexAt(run, 7.5); i < IndexAt(run, 9.7); ++i) {  // fully blocked
    ASSERT_DOUBLE_EQ(run.true_inlet_area_scale[i], 1.0 - f) << i;
    ASSERT_NEAR(run.true_c[i], blocked.C(), 1e-15) << i;
    ASSERT_NEAR(run.true_p2[i], p2_blocked, 1e-3) << i;
    ASSERT_NEAR(r[kPout][i], p2_blocked, 1e-3) << i;
    ASSERT_NEAR(r[kQ][i], blocked.Outflow(p2_blocked), 1e-9) << i;
    ASSERT_EQ(run.true_leak_kg_s[i], 0.0) << i;  // nothing escapes: the flow meter sees it all
  }
  for (int64_t i = IndexAt(run, 11.0); i < run.recording.size(); ++i) {  // removed: nominal
    ASSERT_NEAR(r[kPout][i], p2_nominal, 1e-3) << i;
    ASSERT_EQ(run.true_inlet_area_scale[i], 1.0) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Fractions, BlockageTest, ::testing::Values(0.005, 0.02, 0.1));

class SmallBlockageTest : public ::testing::TestWithParam<double> {};

TEST_P(SmallBlockageTest, MovesP2AndFlowByTheLinearisedLaws) {
  // Linearising q = (c sqrt(P1 - P2))^(8/7) = K sqrt(P2 - P_ex) in c: with x = P1 - P2 and
  // y = P2 - P_ex, dq/q = (8/7) dc/c - (4/7) dP2/x = dP2 / (2 y), so
  //   dP2 = (8/7) (dc/c) / (1/(2y) + 4/(7x)),  dq/q = dP2 / (2y).
  const double f = GetParam();
  ScenarioOptions o = Quiet(10.0);
  o.blockages = {{5.0, 9.9, 1.0, 0.2, f}};
  const SimulatedRun run = MustSimulate(o);
  const double p2 = ReferenceSection{}.EquilibriumP2(60e5);
  const double x = 60e5 - p2, y = p2 - kAmbient;
  const double dp2 = (8.0 / 7.0) * (-f) / (1.0 / (2.0 * y) + 4.0 / (7.0 * x));
  const auto& r = run.recording.columns;
  const int64_t before = IndexAt(run, 4.9), during = IndexAt(run, 8.0);
  EXPECT_NEAR(r[kPout][during] - r[kPout][before], dp2, 0.03 * std::abs(dp2));
  EXPECT_NEAR(r[kQ][during] / r[kQ][before] - 1.0, dp2 / (2.0 * y), 0.03 * std::abs(dp2 / (2.0 * y)));
}

// Second-order terms are ~f relative: 3% covers f <= 0.02.
INSTANTIATE_TEST_SUITE_P(Fractions, SmallBlockageTest, ::testing::Values(0.005, 0.02));

TEST(BlockageTest, HoldsItsFractionAcrossACommandedSetpointChange) {
  ScenarioOptions o = Quiet(16.0);
  o.blockages = {{6.0, 15.0, 1.0, 0.2, 0.02}};
  o.setpoint_changes = {{9.0, 52e5}};  // -13% of the feed while blocked
  const SimulatedRun run = MustSimulate(o);
  const ReferenceSection blocked{0.98};
  const auto& r = run.recording.columns;
  for (int64_t i = IndexAt(run, 7.5); i < IndexAt(run, 8.9); ++i) {
    ASSERT_NEAR(run.true_p2[i], blocked.EquilibriumP2(60e5), 1e-3) << i;
  }
  for (int64_t i = IndexAt(run, 11.0); i < IndexAt(run, 14.7); ++i) {
    ASSERT_NEAR(run.true_p2[i], blocked.EquilibriumP2(52e5), 1e-3) << i;
    ASSERT_NEAR(r[kQ][i], blocked.Outflow(blocked.EquilibriumP2(52e5)), 1e-9) << i;
  }
}

// --- The drifting p_out sensor -------------------------------------------------------------------

TEST(SensorDriftTest, MeasuredMinusTrueP2IsRateTimesElapsedTimeThenSnapsBack) {
  ScenarioOptions o = Quiet(14.0);
  o.p_out_drifts = {{6.0, 10.0, 750.0}};
  const SimulatedRun run = MustSimulate(o);
  const auto& r = run.recording.columns;
  for (int64_t i = IndexAt(run, 5.0); i < run.recording.size(); ++i) {
    const double t = TimeOf(run, i);
    const double expected = (t > 6.0 && t < 10.0) ? 750.0 * (t - 6.0) : 0.0;
    ASSERT_NEAR(r[kPout][i] - run.true_p2[i], expected, 1e-6) << "t = " << t;
    ASSERT_NEAR(run.true_p_out_drift_pa[i], expected, 1e-9) << "t = " << t;
  }
  EXPECT_NEAR(r[kPout][IndexAt(run, 9.999)] - run.true_p2[IndexAt(run, 9.999)], 2999.25, 1e-6);
}

TEST(SensorDriftTest, TouchesOnlyThePOutReadingNotThePlant) {
  ScenarioOptions o;  // noisy reference scenario, without its leak
  o.duration_s = 30.0;
  o.leak_fraction = 0.0;
  const SimulatedRun twin = MustSimulate(o);
  o.p_out_drifts = {{10.0, 20.0, -400.0}};
  o.setpoint_changes = {{14.0, 54e5}};  // with a commanded change during the drift, too
  const SimulatedRun drift = MustSimulate(o);
  o.p_out_drifts.clear();
  const SimulatedRun change_twin = MustSimulate(o);
  EXPECT_TRUE(SameBytes(drift.true_p2, change_twin.true_p2));
  for (int c : {kPin, kQ, kTin, kTout}) {
    EXPECT_TRUE(SameBytes(drift.recording.columns[c], change_twin.recording.columns[c])) << c;
  }
  // Same noise realisation: the difference of the readings is the drift alone.
  const auto& a = drift.recording.columns[kPout];
  const auto& b = change_twin.recording.columns[kPout];
  for (int64_t i = 0; i < drift.recording.size(); ++i) {
    const double t = TimeOf(drift, i);
    const double expected = (t > 10.0 && t < 20.0) ? -400.0 * (t - 10.0) : 0.0;
    ASSERT_NEAR(a[i] - b[i], expected, 1e-6) << "t = " << t;
  }
  EXPECT_FALSE(SameBytes(twin.true_p2, drift.true_p2));  // the set-point change moved the plant
}

TEST(SensorDriftTest, NoisyReadingMinusTrueP2AveragesToTheDriftWithinNoise) {
  ScenarioOptions o;
  o.duration_s = 30.0;
  o.leak_fraction = 0.0;
  o.p_out_drifts = {{10.0, 20.0, 1000.0}};
  const SimulatedRun run = MustSimulate(o);
  // Over 0.5 s windows the drift's mean is rate * (mid - onset); the sensor noise (<= 150 Pa std,
  // 500 samples) leaves < 10 Pa on the mean, the 2 ms lag of a P2 with ripple a few Pa.
  for (double start : {11.0, 14.0, 19.0}) {
    double sum = 0.0;
    const int64_t lo = IndexAt(run, start), hi = IndexAt(run, start + 0.5);
    for (int64_t i = lo; i < hi; ++i) {
      sum += run.recording.columns[kPout][i] - run.true_p2[i] - 1000.0 * (TimeOf(run, i) - 10.0);
    }
    EXPECT_NEAR(sum / static_cast<double>(hi - lo), 0.0, 25.0) << start;
  }
}

// --- The noise burst (not a fault) ---------------------------------------------------------------

TEST(NoiseBurstTest, MultipliesOnlyItsChannelsNoiseByTheFactorOverItsInterval) {
  ScenarioOptions o;
  o.duration_s = 20.0;
  o.leak_fraction = 0.0;
  const SimulatedRun twin = MustSimulate(o);
  o.noise_bursts = {{"p_out", 12.0, 1.0, 4.0}};
  const SimulatedRun burst = MustSimulate(o);
  ScenarioOptions quiet = o;
  quiet.noise_scale = 0.0;
  quiet.noise_bursts.clear();
  const SimulatedRun noise_free = MustSimulate(quiet);

  EXPECT_TRUE(SameBytes(burst.true_p2, twin.true_p2));  // the plant is untouched
  for (int c : {kPin, kQ, kTin, kTout}) {
    EXPECT_TRUE(SameBytes(burst.recording.columns[c], twin.recording.columns[c])) << c;
  }
  const auto& with = burst.recording.columns[kPout];
  const auto& without = twin.recording.columns[kPout];
  const auto& clean = noise_free.recording.columns[kPout];
  std::vector<double> noise_in_burst, noise_before;
  for (int64_t i = IndexAt(burst, 5.0); i < burst.recording.size(); ++i) {
    const double t = TimeOf(burst, i);
    if (t >= 12.0 && t < 13.0) {
      // The same normal from the channel's stream, scaled by the factor: exactly 4x.
      ASSERT_NEAR(with[i] - clean[i], 4.0 * (without[i] - clean[i]), 1e-6) << "t = " << t;
      noise_in_burst.push_back(with[i] - clean[i]);
    } else {
      ASSERT_EQ(with[i], without[i]) << "t = " << t;
      if (t >= 11.0 && t < 12.0) noise_before.push_back(with[i] - clean[i]);
    }
  }
  ASSERT_EQ(noise_in_burst.size(), 1000u);
  // Sample std ratio of 1000 samples each: within ~3 standard errors (2.2% each) of 4.
  EXPECT_NEAR(SampleStd(noise_in_burst) / SampleStd(noise_before), 4.0, 0.4);
}

TEST(NoiseBurstTest, IsLabelledNuisanceNotFault) {
  ScenarioOptions o = Quiet(20.0);
  o.noise_bursts = {{"q", 12.0, 1.0, 3.0}};
  const SimulatedRun run = MustSimulate(o);
  int nuisance = 0;
  for (const LabelInterval& l : run.labels) {
    EXPECT_NE(l.kind, LabelKind::kFault) << l.name;
    if (l.kind == LabelKind::kNuisance) {
      ++nuisance;
      EXPECT_EQ(l.name, "noise_burst");
      EXPECT_EQ(l.start_ns, 12'000'000'000);
      EXPECT_EQ(l.end_ns, 13'000'000'000);
    }
  }
  EXPECT_EQ(nuisance, 1);
}

// --- Labels, arming, determinism -----------------------------------------------------------------

TEST(FaultLabelsTest, EachFaultIsAFaultLabelNamedForItsKindWithItsTimes) {
  ScenarioOptions o = Quiet(40.0);
  o.blockages = {{10.0, 15.0, 1.0, 0.2, 0.02}};
  o.p_out_drifts = {{20.0, 24.5, 300.0}};
  o.noise_bursts = {{"p_in", 30.0, 1.5, 2.0}};
  o.setpoint_changes = {{26.0, 55e5}};
  o.stop_time_s = 36.0;
  const SimulatedRun run = MustSimulate(o);
  struct Expected {
    LabelKind kind;
    std::string name;
    int64_t start_ns, end_ns;
  };
  const std::vector<Expected> expected = {
      {LabelKind::kCommandedTransient, "start-up", 1'000'000'000, 5'500'000'000},
      {LabelKind::kFault, "blockage", 10'000'000'000, 15'000'000'000},
      {LabelKind::kFault, "sensor_drift", 20'000'000'000, 24'500'000'000},
      {LabelKind::kCommandedTransient, "set-point change", 26'000'000'000, 29'000'000'000},
      {LabelKind::kNuisance, "noise_burst", 30'000'000'000, 31'500'000'000},
      {LabelKind::kCommandedTransient, "stop", 36'000'000'000, 39'999'000'000},
  };
  ASSERT_EQ(run.labels.size(), expected.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    EXPECT_EQ(run.labels[k].kind, expected[k].kind) << k;
    EXPECT_EQ(run.labels[k].name, expected[k].name) << k;
    EXPECT_EQ(run.labels[k].start_ns, expected[k].start_ns) << k;
    EXPECT_EQ(run.labels[k].end_ns, expected[k].end_ns) << k;
  }
}

TEST(CommandedArmingTest, ReferenceRunIsArmedFromTheEndOfStartUpToTheStop) {
  const std::vector<ArmingStep> arming = CommandedArming(ScenarioOptions{});
  ASSERT_EQ(arming.size(), 3u);
  EXPECT_EQ(arming[0].t_s, 0.0);
  EXPECT_FALSE(arming[0].armed);
  EXPECT_EQ(arming[1].t_s, 5.5);  // 1 s + 2.5 s ramp + 2 s settle
  EXPECT_TRUE(arming[1].armed);
  EXPECT_EQ(arming[2].t_s, 56.0);
  EXPECT_FALSE(arming[2].armed);
}

TEST(CommandedArmingTest, DisarmsOverSetpointChangesAndMergesOverlappingOnes) {
  ScenarioOptions o;
  // 20 s: disarmed to 23 s; 22 s (inside the first's settle): merged, to 25 s; 40 s: to 43 s.
  o.setpoint_changes = {{20.0, 52e5}, {22.0, 58e5}, {40.0, 60e5}};
  const std::vector<ArmingStep> arming = CommandedArming(o);
  const std::vector<std::pair<double, bool>> expected = {
      {0.0, false}, {5.5, true}, {20.0, false}, {25.0, true}, {40.0, false}, {43.0, true},
      {56.0, false}};
  ASSERT_EQ(arming.size(), expected.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    EXPECT_DOUBLE_EQ(arming[k].t_s, expected[k].first) << k;
    EXPECT_EQ(arming[k].armed, expected[k].second) << k;
  }
  EXPECT_EQ(MustSimulate(o).arming.size(), expected.size());
}

class FaultDeterminismTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(FaultDeterminismTest, SameSeedGivesIdenticalBytesWithEveryFaultAndBurst) {
  ScenarioOptions o;
  o.duration_s = 12.0;
  o.stop_time_s = 11.0;
  o.seed = GetParam();
  o.leak_onset_s = 5.0;
  o.leak_end_s = 7.0;
  o.blockages = {{6.0, 8.0, 0.5, 0.2, 0.05}};
  o.p_out_drifts = {{7.0, 9.0, 200.0}};
  o.noise_bursts = {{"q", 8.0, 1.0, 5.0}};
  const SimulatedRun a = MustSimulate(o);
  const SimulatedRun b = MustSimulate(o);
  for (size_t c = 0; c < a.recording.columns.size(); ++c) {
    EXPECT_TRUE(SameBytes(a.recording.columns[c], b.recording.columns[c])) << c;
  }
  EXPECT_TRUE(SameBytes(a.true_p2, b.true_p2));
  EXPECT_TRUE(SameBytes(a.true_c, b.true_c));
}

INSTANTIATE_TEST_SUITE_P(Seeds, FaultDeterminismTest, ::testing::Values(1u, 42u, 987654321u));

// --- Circuit variants -----------------------------------------------------------------------------

class CavityVolumeTest : public ::testing::TestWithParam<double> {};

TEST_P(CavityVolumeTest, BIsSoundSpeedSquaredOverVolumeAndTheSteadyStateDoesNotDependOnIt) {
  const double volume = GetParam();
  ScenarioOptions o = Quiet(8.0);
  o.circuit.cavity_volume_m3 = volume;
  const SimulatedRun run = MustSimulate(o);
  const double a = WaterSoundSpeed(290.0);
  const double p2 = ReferenceSection{}.EquilibriumP2(60e5);
  for (int64_t i = IndexAt(run, 6.0); i < run.recording.size(); ++i) {
    ASSERT_NEAR(run.true_b[i] / (a * a / volume), 1.0, 1e-12) << i;
    ASSERT_NEAR(run.true_p2[i], p2, 1e-3) << i;  // V only sets how fast P2 gets there
  }
}

INSTANTIATE_TEST_SUITE_P(Volumes, CavityVolumeTest, ::testing::Values(0.3e-3, 1e-3, 5e-3));

// --- Validation ------------------------------------------------------------------------------------

struct BadOption {
  std::string name;
  std::function<void(ScenarioOptions&)> spoil;
  std::string message;  // the whole message
};

void PrintTo(const BadOption& b, std::ostream* os) { *os << b.name; }

class FaultValidationTest : public ::testing::TestWithParam<BadOption> {};

TEST_P(FaultValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  ScenarioOptions o;
  GetParam().spoil(o);
  const absl::Status status = ValidateScenario(o);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(status.message(), GetParam().message);
  EXPECT_EQ(Simulate(o).status(), status);
}

INSTANTIATE_TEST_SUITE_P(
    Fields, FaultValidationTest,
    ::testing::Values(
        BadOption{"blockage_fraction", [](ScenarioOptions& o) { o.blockages = {{10, 20, 1, 0.2, 0.95}}; },
                  "blockages[0].area_fraction: must be in (0, 0.9], got 0.95"},
        BadOption{"blockage_zero", [](ScenarioOptions& o) { o.blockages = {{10, 20, 1, 0.2, 0.0}}; },
                  "blockages[0].area_fraction: must be in (0, 0.9], got 0"},
        BadOption{"blockage_end", [](ScenarioOptions& o) { o.blockages = {{10, 20, 1, 0.2, 0.1}, {10, 11, 1, 0.2, 0.1}}; },
                  "blockages[1].end_s: must be >= 11.2 (onset + opening and closing ramps), got 11"},
        BadOption{"blockage_onset", [](ScenarioOptions& o) { o.blockages = {{70, 80, 1, 0.2, 0.1}}; },
                  "blockages[0].onset_s: must be in [0, 60], got 70"},
        BadOption{"drift_rate", [](ScenarioOptions& o) { o.p_out_drifts = {{10, 20, NAN}}; },
                  "p_out_drifts[0].rate_pa_per_s: must be in [-1e+06, 1e+06], got nan"},
        BadOption{"drift_end", [](ScenarioOptions& o) { o.p_out_drifts = {{10, 10, 100}}; },
                  "p_out_drifts[0].end_s: must be > onset_s = 10, got 10"},
        BadOption{"burst_channel", [](ScenarioOptions& o) { o.noise_bursts = {{"p_x", 10, 1, 5}}; },
                  "noise_bursts[0].channel: must be one of p_in, p_out, q, t_in, t_out, got 'p_x'"},
        BadOption{"burst_duration", [](ScenarioOptions& o) { o.noise_bursts = {{"q", 10, 0, 5}}; },
                  "noise_bursts[0].duration_s: must be in (0, 600], got 0"},
        BadOption{"burst_factor", [](ScenarioOptions& o) { o.noise_bursts = {{"q", 10, 1, -2}}; },
                  "noise_bursts[0].factor: must be in [0, 1000], got -2"}),
    [](const ::testing::TestParamInfo<BadOption>& info) { return info.param.name; });

}  // namespace
}  // namespace hotfire::sim
