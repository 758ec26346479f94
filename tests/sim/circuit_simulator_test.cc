#include "hotfire/sim/circuit_simulator.h"

#include <cmath>
#include <ostream>
#include <string>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/sim/fluid_properties.h"

namespace hotfire::sim {
namespace {

constexpr double kAmbient = 101325.0;

// Independent statement of the section's laws, written from the paper's Eq. (2)-(5) with
// k_p = M q^-0.25, dp = k_p q^2 / (rho S^2): q^1.75 = dp rho S^2 / M.
struct ReferenceSection {
  CircuitParameters p;
  double t_k;
  double Rho() const { return WaterDensity(t_k); }
  double M() const {
    const double pi = std::acos(-1.0);
    return 0.3164 * std::pow(1.0 / (pi * p.inlet_hydraulic_diameter_m / 4.0 * WaterViscosity(t_k)), -0.25) *
           p.inlet_length_m / p.inlet_hydraulic_diameter_m / 2.0;
  }
  double Inflow(double p1, double p2) const {
    if (p1 <= p2) return 0.0;
    return std::pow((p1 - p2) * Rho() * p.inlet_flow_area_m2 * p.inlet_flow_area_m2 / M(), 1.0 / 1.75);
  }
  double Outflow(double p2, double leak_cda) const {
    if (p2 <= kAmbient) return 0.0;
    return (p.outlet_discharge_coefficient * p.outlet_area_m2 + leak_cda) *
           std::sqrt(2.0 * Rho() * (p2 - kAmbient));
  }
  // Equilibrium P2 by bisection on inflow - outflow, which falls with P2.
  double EquilibriumP2(double p1, double leak_cda) const {
    double lo = kAmbient, hi = p1;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (Inflow(p1, mid) - Outflow(mid, leak_cda) > 0.0) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
  }
};

CircuitSimulator MakeAtRest() {
  absl::StatusOr<CircuitSimulator> sim = CircuitSimulator::Create(CircuitParameters{}, kAmbient);
  EXPECT_TRUE(sim.ok()) << sim.status();
  return *sim;
}

TEST(CircuitSimulatorTest, DefaultGeometryGivesDesignCoefficientAndFlow) {
  // c(290 K) by hand: M = 0.3164 (pi 4e-3 1.0861e-3 / 4)^0.25 125 / 2 = 0.8489,
  // c = sqrt(998.80 (8.6e-5)^2 / 0.8489) = 2.9482e-3; q(10 bar) = (2.9482)^(8/7) = 3.4406 kg/s.
  const CircuitParameters p;
  const double c = CircuitSimulator::BlasiusCoefficient(WaterDensity(290.0), WaterViscosity(290.0),
                                                        p.inlet_hydraulic_diameter_m,
                                                        p.inlet_length_m, p.inlet_flow_area_m2);
  EXPECT_NEAR(c, 2.9482e-3, 1e-7);
  EXPECT_NEAR(CircuitSimulator::InletFlow(c, 10e5), 3.4406, 1e-3);
  EXPECT_EQ(CircuitSimulator::InletFlow(c, 0.0), 0.0);
  EXPECT_EQ(CircuitSimulator::InletFlow(c, -5.0), 0.0);
  EXPECT_EQ(CircuitSimulator::OrificeFlow(1e-5, 1000.0, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(CircuitSimulator::OrificeFlow(1e-5, 1000.0, 2e6), 1e-5 * std::sqrt(4e9));
}

TEST(CircuitSimulatorTest, InletFlowSolvesTheImplicitBlasiusLaw) {
  for (double dp : {1e3, 1e5, 1e6, 3e6}) {
    const double c = 2.9e-3;
    const double q = CircuitSimulator::InletFlow(c, dp);
    EXPECT_NEAR(q, c * std::pow(q, 0.125) * std::sqrt(dp), 1e-12 * q) << dp;  // Eq. (5)
  }
}

struct OperatingPoint {
  double p1_pa;
  double leak_cda_m2;
};

void PrintTo(const OperatingPoint& p, std::ostream* os) {
  *os << p.p1_pa << " Pa, leak CdA " << p.leak_cda_m2 << " m^2";
}

class CircuitSteadyStateTest : public ::testing::TestWithParam<OperatingPoint> {};

TEST_P(CircuitSteadyStateTest, SettlesOnTheBisectionEquilibrium) {
  CircuitSimulator sim = MakeAtRest();
  const CircuitInputs in{GetParam().p1_pa, 0.0, GetParam().leak_cda_m2};
  for (int i = 0; i < 5000; ++i) sim.Step(in, 20e-6);  // 0.1 s, ~500 cavity time constants
  const ReferenceSection ref{CircuitParameters{}, 290.0};
  const double p2 = ref.EquilibriumP2(in.p1_pa, in.leak_cda_m2);
  EXPECT_NEAR(sim.p2_pa(), p2, 1e-3);
  EXPECT_NEAR(sim.q_in_kg_s(), ref.Inflow(in.p1_pa, p2), 1e-9);
  EXPECT_NEAR(sim.q_in_kg_s(), sim.q_out_kg_s() + sim.q_leak_kg_s(), 1e-9);
  EXPECT_NEAR(sim.c(), std::sqrt(ref.Rho() * 8.6e-5 * 8.6e-5 / ref.M()), 1e-15);
}

INSTANTIATE_TEST_SUITE_P(Points, CircuitSteadyStateTest,
                         ::testing::Values(OperatingPoint{60e5, 0.0}, OperatingPoint{20e5, 0.0},
                                           OperatingPoint{100e5, 0.0}, OperatingPoint{60e5, 1.7e-7},
                                           OperatingPoint{60e5, 3.5e-6}));

class CircuitBlockageTest : public ::testing::TestWithParam<double> {};

TEST_P(CircuitBlockageTest, OpenAreaFractionScalesCAndSettlesOnTheScaledEquilibrium) {
  // c = sqrt(rho S^2 / M): an open fraction s of the flow area S is the geometry with s S.
  const double open = GetParam();
  CircuitSimulator sim = MakeAtRest();
  CircuitInputs in{60e5, 0.0, 0.0};
  in.inlet_area_scale = open;
  for (int i = 0; i < 5000; ++i) sim.Step(in, 20e-6);
  CircuitParameters narrowed;
  narrowed.inlet_flow_area_m2 *= open;
  const ReferenceSection ref{narrowed, 290.0};
  const double p2 = ref.EquilibriumP2(60e5, 0.0);
  EXPECT_NEAR(sim.c(), open * std::sqrt(ref.Rho() * 8.6e-5 * 8.6e-5 / ref.M()), 1e-15);
  EXPECT_NEAR(sim.p2_pa(), p2, 1e-3);
  EXPECT_NEAR(sim.q_out_kg_s(), ref.Inflow(60e5, p2), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(OpenFractions, CircuitBlockageTest, ::testing::Values(1.0, 0.98, 0.5));

TEST(CircuitSimulatorTest, NominalPointIsFiftyBarAndThreePointFourKgPerSecond) {
  CircuitSimulator sim = MakeAtRest();
  for (int i = 0; i < 5000; ++i) sim.Step({60e5, 0.0, 0.0}, 20e-6);
  EXPECT_NEAR(sim.p2_pa(), 50e5, 0.01e5);
  EXPECT_NEAR(sim.q_out_kg_s(), 3.44, 0.01);
}

TEST(CircuitSimulatorTest, BackwardEulerStepSatisfiesMassBalanceAtTheNewState) {
  CircuitSimulator sim = MakeAtRest();
  for (int i = 0; i < 100; ++i) {  // mid start-up: far from equilibrium
    const double before = sim.p2_pa();
    sim.Step({30e5, 0.0, 1e-6}, 20e-6);
    const double rate = (sim.p2_pa() - before) / 20e-6;
    const double expected = sim.b() * (sim.q_in_kg_s() - sim.q_out_kg_s() - sim.q_leak_kg_s());
    ASSERT_NEAR(rate, expected, 1e-6 * std::abs(expected) + 1e-3) << i;
  }
}

TEST(CircuitSimulatorTest, LargeStepsStayMonotoneWithoutOvershoot) {
  // dt = 1 ms is ~5 cavity time constants: an explicit scheme would oscillate or diverge.
  CircuitSimulator sim = MakeAtRest();
  const double target = ReferenceSection{CircuitParameters{}, 290.0}.EquilibriumP2(60e5, 0.0);
  double previous = sim.p2_pa();
  for (int i = 0; i < 100; ++i) {
    sim.Step({60e5, 0.0, 0.0}, 1e-3);
    ASSERT_GE(sim.p2_pa(), previous - 1e-6) << i;  // the root is found to 1e-7 Pa
    ASSERT_LE(sim.p2_pa(), target + 1e-3) << i;
    previous = sim.p2_pa();
  }
  EXPECT_NEAR(sim.p2_pa(), target, 1e-3);
  for (int i = 0; i < 1000; ++i) {  // supply off: drains to ambient, never below
    sim.Step({kAmbient, 0.0, 0.0}, 1e-3);
    ASSERT_LE(sim.p2_pa(), previous + 1e-6) << i;
    ASSERT_GE(sim.p2_pa(), kAmbient) << i;
    previous = sim.p2_pa();
  }
  EXPECT_NEAR(sim.p2_pa(), kAmbient, 1.0);
  EXPECT_NEAR(sim.q_out_kg_s(), 0.0, 1e-2);
}

TEST(CircuitSimulatorTest, SmallStepResponseHasTheLinearisedTimeConstant) {
  CircuitSimulator sim = MakeAtRest();
  for (int i = 0; i < 5000; ++i) sim.Step({60e5, 0.0, 0.0}, 20e-6);
  const double p2_0 = sim.p2_pa();
  const double q = sim.q_out_kg_s();
  // tau = 1 / (b |df/dP2|), df/dP2 = -(4/7) q / (P1 - P2) - q / (2 (P2 - P_ex)).
  const double slope = (4.0 / 7.0) * q / (60e5 - p2_0) + q / (2.0 * (p2_0 - kAmbient));
  const double tau = 1.0 / (sim.b() * slope);
  EXPECT_GT(tau, 1e-4);
  EXPECT_LT(tau, 5e-4);
  const double p2_1 = ReferenceSection{CircuitParameters{}, 290.0}.EquilibriumP2(60.01e5, 0.0);
  const double dt = 1e-7;
  double t = 0.0;
  while ((sim.p2_pa() - p2_0) < (1.0 - std::exp(-1.0)) * (p2_1 - p2_0)) {
    sim.Step({60.01e5, 0.0, 0.0}, dt);
    t += dt;
    ASSERT_LT(t, 10 * tau);
  }
  EXPECT_NEAR(t, tau, 0.02 * tau);
}

TEST(CircuitSimulatorTest, HeatLoadWarmsTheWaterWithTheWallTimeConstant) {
  CircuitSimulator sim = MakeAtRest();
  for (int i = 0; i < 100; ++i) sim.Step({60e5, 0.0, 0.0}, 1e-3);
  const double q0 = sim.q_in_kg_s();
  const double p2_0 = sim.p2_pa();
  const double c0 = sim.c();
  const double heat = 2.15e5;
  const double rise0 = heat / (q0 * kWaterSpecificHeatJPerKgK);  // 14.9 K
  for (int i = 0; i < 15000; ++i) sim.Step({60e5, heat, 0.0}, 1e-3);  // one time constant
  // The flow rises by < 0.5% as the water warms, so the target hardly moves.
  EXPECT_NEAR(sim.outlet_temperature_k() - 290.0, rise0 * (1.0 - std::exp(-1.0)), 0.01 * rise0);
  for (int i = 0; i < 150000; ++i) sim.Step({60e5, heat, 0.0}, 1e-3);  // 10 more
  // What is left of the initial gap after 11 time constants: rise0 * exp(-11) = 2.5e-4 K.
  EXPECT_NEAR(sim.outlet_temperature_k() - 290.0,
              heat / (sim.q_in_kg_s() * kWaterSpecificHeatJPerKgK), 4e-4);
  EXPECT_NEAR(sim.mean_temperature_k() - 290.0, 0.5 * (sim.outlet_temperature_k() - 290.0), 1e-12);
  // Warmer water is thinner: c grows by (mu(290) / mu(297.5))^(1/8) ~ 2.2%. The outlet orifice
  // takes most of the pressure drop, so that shows mostly as a higher P2 (~ +0.37 bar by
  // linearising both laws) and only a little as more flow.
  EXPECT_NEAR(sim.c() / c0, 1.022, 0.002);
  EXPECT_NEAR(sim.p2_pa() - p2_0, 0.37e5, 0.05e5);
  EXPECT_GT(sim.q_in_kg_s(), q0);
  EXPECT_LT(sim.q_in_kg_s(), q0 * 1.005);
}

struct BadParameter {
  std::string field;
  void (*spoil)(CircuitParameters&);
};

void PrintTo(const BadParameter& b, std::ostream* os) { *os << b.field; }

class CircuitValidationTest : public ::testing::TestWithParam<BadParameter> {};

TEST_P(CircuitValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  CircuitParameters p;
  GetParam().spoil(p);
  absl::StatusOr<CircuitSimulator> sim = CircuitSimulator::Create(p, kAmbient);
  ASSERT_EQ(sim.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(sim.status().message()).rfind(GetParam().field + ":", 0), 0u)
      << sim.status();
}

INSTANTIATE_TEST_SUITE_P(
    Fields, CircuitValidationTest,
    ::testing::Values(
        BadParameter{"inlet_hydraulic_diameter_m", [](CircuitParameters& p) { p.inlet_hydraulic_diameter_m = 0; }},
        BadParameter{"inlet_length_m", [](CircuitParameters& p) { p.inlet_length_m = -1; }},
        BadParameter{"inlet_flow_area_m2", [](CircuitParameters& p) { p.inlet_flow_area_m2 = NAN; }},
        BadParameter{"cavity_volume_m3", [](CircuitParameters& p) { p.cavity_volume_m3 = 0; }},
        BadParameter{"outlet_discharge_coefficient", [](CircuitParameters& p) { p.outlet_discharge_coefficient = 1.5; }},
        BadParameter{"outlet_area_m2", [](CircuitParameters& p) { p.outlet_area_m2 = INFINITY; }},
        BadParameter{"exhaust_pressure_pa", [](CircuitParameters& p) { p.exhaust_pressure_pa = 0; }},
        BadParameter{"supply_temperature_k", [](CircuitParameters& p) { p.supply_temperature_k = 400; }},
        BadParameter{"wall_time_constant_s", [](CircuitParameters& p) { p.wall_time_constant_s = 0; }}),
    [](const ::testing::TestParamInfo<BadParameter>& info) { return info.param.field; });

TEST(CircuitValidationTest, RejectsNonPositiveInitialPressure) {
  absl::StatusOr<CircuitSimulator> sim = CircuitSimulator::Create(CircuitParameters{}, 0.0);
  EXPECT_EQ(sim.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(sim.status().message(), "initial_pressure_pa: must be > 0, got 0");
}

}  // namespace
}  // namespace hotfire::sim
