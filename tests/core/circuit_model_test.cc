#include "hotfire/circuit_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace hotfire {
namespace {

// D_h = 4 mm, L = 0.5 m, water at 20 C, S = 86.4 mm^2, V = 1 l, a = 1480 m/s.
CircuitGeometry TestGeometry() {
  return CircuitGeometry{.density_kg_m3 = 998.0,
                         .viscosity_pa_s = 1e-3,
                         .sound_speed_m_s = 1480.0,
                         .volume_m3 = 1e-3,
                         .orifice_area_m2 = 8.64e-5,
                         .hydraulic_diameter_m = 4e-3,
                         .length_m = 0.5};
}

// By hand: pi D_h / 4 mu = pi * 1e-6 = 3.14159265e-6; its inverse to the power -0.25 is
// (3.14159265e-6)^0.25 = 0.0421010; L / D_h / 2 = 62.5; M = 0.3164 * 0.0421010 * 62.5.
constexpr double kHandM = 0.83253780;
// c = S sqrt(rho / M) = 8.64e-5 * sqrt(998 / 0.8325378) = 8.64e-5 * 34.6233.
constexpr double kHandC = 2.9914175e-3;
// q = 3 kg/s: Re = 3 / 3.14159265e-6 = 954929.66, Re^-0.25 = 0.0319897, k_p = M * 3^-0.25.
constexpr double kHandKp = 0.63259193;

TEST(CircuitModelTest, BlasiusMMatchesHandComputation) {
  EXPECT_NEAR(BlasiusM(TestGeometry()), kHandM, 1e-7);
}

TEST(CircuitModelTest, BlasiusPressureDropCoefficientMatchesHandComputation) {
  const CircuitGeometry g = TestGeometry();
  EXPECT_NEAR(BlasiusPressureDropCoefficient(g, 3.0), kHandKp, 1e-7);
  // Eq. (3) is Eq. (2) with the q^-0.25 factored out.
  for (double q : {0.5, 2.0, 5.0}) {
    EXPECT_NEAR(BlasiusPressureDropCoefficient(g, q), kHandM / std::sqrt(std::sqrt(q)), 1e-7)
        << "q=" << q;
  }
}

TEST(CircuitModelTest, SteadyStateCoefficientMatchesHandComputation) {
  EXPECT_NEAR(SteadyStateCoefficient(TestGeometry()), kHandC, 1e-10);
}

TEST(CircuitModelTest, SteadyStateFlowSatisfiesEq5) {
  const double c = kHandC;
  for (double dp : {1e5, 1e6, 2e6}) {
    const double p1 = 60e5;
    const double p2 = p1 - dp;
    const double q = SteadyStateFlow(c, p1, p2);
    ASSERT_GT(q, 0.0);
    EXPECT_NEAR(q, c * std::pow(q, 0.125) * std::sqrt(dp), 1e-12 * q) << "dp=" << dp;
    EXPECT_NEAR(Regressor(q, p1, p2), std::pow(q, 0.125) * std::sqrt(dp), 1e-12 * q);
  }
  // 10 bar across the section: q = (2.9914e-3 * 1000)^(8/7) = 3.4983 kg/s.
  EXPECT_NEAR(SteadyStateFlow(c, 60e5, 50e5), 3.4983195, 1e-6);
}

TEST(CircuitModelTest, CavityPressureRateIsEq1WithBlasiusCoefficient) {
  const CircuitGeometry g = TestGeometry();
  const double p1 = 60e5, p2 = 51e5, q = 2.5;
  const double kp = BlasiusPressureDropCoefficient(g, q);
  const double s = g.orifice_area_m2;
  const double eq1 = (std::sqrt((p1 - p2) / kp * g.density_kg_m3 * s * s) - q) *
                     g.sound_speed_m_s * g.sound_speed_m_s / g.volume_m3;
  EXPECT_NEAR(CavityPressureRate(g, p1, p2, q), eq1, 1e-9 * std::abs(eq1));
  EXPECT_GT(std::abs(eq1), 1e8);  // far from rest: the comparison is not 0 == 0
}

TEST(CircuitModelTest, CavityPressureRateIsZeroAtSteadyState) {
  const CircuitGeometry g = TestGeometry();
  const double p1 = 60e5, p2 = 50e5;
  const double q = SteadyStateFlow(SteadyStateCoefficient(g), p1, p2);
  const double inflow_scale = PressureRateCoefficient(g) * q;  // each term of Eq. (4), ~7.7e9 Pa/s
  EXPECT_NEAR(CavityPressureRate(g, p1, p2, q), 0.0, 1e-12 * inflow_scale);
  EXPECT_GT(CavityPressureRate(g, p1, p2 - 1e4, q), 0.0);  // below rest: fills
  EXPECT_LT(CavityPressureRate(g, p1, p2 + 1e4, q), 0.0);  // above rest: empties
}

TEST(CircuitModelTest, PressureRateCoefficientIsSoundSpeedSquaredOverVolume) {
  EXPECT_DOUBLE_EQ(PressureRateCoefficient(TestGeometry()), 1480.0 * 1480.0 / 1e-3);
}

TEST(CircuitModelTest, Eq6RateWithDEqualsBcIsEq4) {
  const CircuitGeometry g = TestGeometry();
  const double b = PressureRateCoefficient(g);
  const double d = b * SteadyStateCoefficient(g);
  for (double p2 : {40e5, 50e5, 59e5}) {
    const double expected = CavityPressureRate(g, 60e5, p2, 3.0);
    EXPECT_NEAR(Eq6PressureRate(p2, d, 60e5, 3.0, b), expected, 1e-9 * b * 3.0);
  }
}

TEST(CircuitModelTest, ValidateCircuitGeometryNamesTheBadField) {
  EXPECT_TRUE(ValidateCircuitGeometry(TestGeometry()).ok());
  CircuitGeometry g = TestGeometry();
  g.viscosity_pa_s = 0.0;
  absl::Status s = ValidateCircuitGeometry(g);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("viscosity_pa_s"), std::string::npos) << s.message();
  g = TestGeometry();
  g.length_m = std::nan("");
  s = ValidateCircuitGeometry(g);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("length_m"), std::string::npos) << s.message();
}

// The nominal operating point of the test bench section.
struct Nominal {
  CircuitGeometry g = TestGeometry();
  double b = PressureRateCoefficient(g);
  double d = b * SteadyStateCoefficient(g);  // 6.55e6
  double p1 = 60e5;
  double q = 3.0;
  double p2_rest = SteadyStateOutletPressure(d, p1, q, b);
};

TEST(DiscreteEq6StepTest, SteadyStateIsAFixedPoint) {
  const Nominal n;
  EXPECT_NEAR(Eq6PressureRate(n.p2_rest, n.d, n.p1, n.q, n.b), 0.0, 1e-12 * n.b * n.q);
  for (int substeps : {1, 4, 64}) {
    for (double h : {1e-4, 1e-3, 1e-1}) {
      const Eq6Step step = DiscreteEq6Step(n.p2_rest, n.d, n.p1, n.q, n.b, h, substeps);
      EXPECT_NEAR(step.p2_next, n.p2_rest, 1e-9 * n.p1) << "substeps=" << substeps << " h=" << h;
    }
  }
}

TEST(DiscreteEq6StepTest, ConvergesMonotonicallyAtOneKilohertzWhereExplicitEulerDiverges) {
  const Nominal n;
  const double h = 1e-3;
  // Linearised Eq. (6): df/dP2 = -d q^0.125 / (2 sqrt(P1 - P2)) at rest. By hand: sqrt(P1 - P2)
  // = q^0.875 / c = 2.6147 / 2.9914e-3 = 874.1 Pa^0.5, so df/dP2 = -6.5524e6 * 1.1472 / 1748.2
  // = -4300 1/s (time constant 0.23 ms) and 1 + h df/dP2 = -3.30.
  const double df_dp2 = -n.d * std::pow(n.q, 0.125) / (2.0 * std::sqrt(n.p1 - n.p2_rest));
  const double explicit_factor = 1.0 + h * df_dp2;
  EXPECT_GT(std::abs(explicit_factor), 1.0) << "explicit Euler would be stable: test is moot";
  EXPECT_NEAR(explicit_factor, -3.30, 0.01);

  // Explicit Euler from 1 kPa off rest: the error grows by ~3.3 per step.
  double p2_explicit = n.p2_rest + 1e3;
  for (int i = 0; i < 3; ++i) {
    p2_explicit += h * Eq6PressureRate(p2_explicit, n.d, n.p1, n.q, n.b);
  }
  EXPECT_GT(std::abs(p2_explicit - n.p2_rest), 10.0 * 1e3);

  // Backward Euler from below and from above rest: never crosses it, error shrinks every step.
  for (double start : {n.p2_rest - 10e5, n.p2_rest - 1e3, n.p2_rest + 1e3, n.p2_rest + 5e5}) {
    double p2 = start;
    double error = std::abs(start - n.p2_rest);
    for (int i = 0; i < 40; ++i) {
      const double next = DiscreteEq6Step(p2, n.d, n.p1, n.q, n.b, h, 1).p2_next;
      const double next_error = std::abs(next - n.p2_rest);
      if (next_error > 1e-3) {  // above round-off of the rest pressure (~1e-9 Pa per step)
        EXPECT_EQ(next > n.p2_rest, start > n.p2_rest)
            << "overshoot at step " << i << " from " << start;
        EXPECT_LT(next_error, error) << "step " << i << " from " << start;
      }
      error = next_error;
      p2 = next;
    }
    EXPECT_LT(error, 1e-6 * n.p1) << "from " << start;
  }
}

// A slow, realistic input history: P1 swings 4 bar at 0.5 Hz, q 0.6 kg/s at 0.3 Hz. Cosines, so
// that the inputs start at rest (u'(0) = 0) and both integrations start on the same trajectory.
double SlowP1(double t) { return 60e5 - 2e5 * std::cos(2.0 * std::numbers::pi * 0.5 * t); }
double SlowQ(double t) { return 3.0 - 0.3 * std::cos(2.0 * std::numbers::pi * 0.3 * t); }

// The cavity's time constant 1 / |df/dP2| of Eq. (6) at rest.
double CavityTimeConstant(double d, double p1, double q, double b) {
  return 2.0 * std::sqrt(p1 - SteadyStateOutletPressure(d, p1, q, b)) / (d * std::pow(q, 0.125));
}

TEST(DiscreteEq6StepTest, MatchesFineRungeKuttaIntegrationForSlowInputs) {
  const Nominal n;
  const double h = 1e-3;
  const int samples = 2000;
  // RK4 at 1e-5 s: |lambda| dt = 0.04, deep inside RK4's stability region, local error
  // ~(0.04)^5 / 120 of the deviation from rest: the truth to far below 1 mPa.
  const int rk4_per_sample = 100;
  const double dt = h / rk4_per_sample;
  auto rate = [&](double t, double p2) {
    return Eq6PressureRate(p2, n.d, SlowP1(t), SlowQ(t), n.b);
  };
  auto rest = [&](double t) { return SteadyStateOutletPressure(n.d, SlowP1(t), SlowQ(t), n.b); };

  double truth = rest(0.0);
  double implicit1 = truth, implicit4 = truth;
  double max_error1 = 0.0, max_error4 = 0.0, max_lag = 0.0, max_predicted4 = 0.0;
  for (int k = 1; k <= samples; ++k) {
    const double t0 = (k - 1) * h;
    for (int i = 0; i < rk4_per_sample; ++i) {
      const double t = t0 + i * dt;
      const double k1 = rate(t, truth);
      const double k2 = rate(t + dt / 2, truth + dt / 2 * k1);
      const double k3 = rate(t + dt / 2, truth + dt / 2 * k2);
      const double k4 = rate(t + dt, truth + dt * k3);
      truth += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    const double t = k * h;  // inputs sampled at the end of the interval, held over it
    implicit1 = DiscreteEq6Step(implicit1, n.d, SlowP1(t), SlowQ(t), n.b, h, 1).p2_next;
    implicit4 = DiscreteEq6Step(implicit4, n.d, SlowP1(t), SlowQ(t), n.b, h, 4).p2_next;
    max_error1 = std::max(max_error1, std::abs(implicit1 - truth));
    max_error4 = std::max(max_error4, std::abs(implicit4 - truth));
    max_lag = std::max(max_lag, std::abs(rest(t) - truth));
    // Linearised, the cavity is x' = -(x - u) / tau_c with u the rest pressure. The truth lags u
    // by tau_c u'; n held-input sub-steps of r = h / (n tau_c) each lag it by h u' / ((1+r)^n - 1).
    const double tau_c = CavityTimeConstant(n.d, SlowP1(t), SlowQ(t), n.b);
    const double u_rate = (rest(t) - rest(t - h)) / h;
    const double lag4 = h / (std::pow(1.0 + h / (4.0 * tau_c), 4) - 1.0);
    max_predicted4 = std::max(max_predicted4, std::abs((tau_c - lag4) * u_rate));
  }
  // The cavity lags its rest pressure by tau_c u' (tau_c ~ 0.23 ms, |u'| up to ~9e5 Pa/s): ~200
  // Pa. One backward-Euler step with the inputs of the sample's end reproduces that lag exactly
  // to first order (x_k = u_k - tau_c u'_k + (tau_c^2 + tau_c h / 2) u''_k + ...); what remains
  // is tau_c h / 2 |u''| <= 1.2e-7 s^2 * 2.5e6 Pa/s^2 = 0.3 Pa. 2 Pa leaves margin for the
  // nonlinearity and is 25x below the 50 Pa sensor noise.
  EXPECT_GT(max_lag, 100.0) << "inputs too slow for the comparison to mean anything";
  EXPECT_LT(max_error1, 2.0);
  // Held-input sub-steps are *less* accurate for continuously varying inputs: they settle within
  // the sample and lose most of the lag. The error is the lag mismatch predicted above.
  EXPECT_GT(max_error4, 0.9 * max_predicted4);
  EXPECT_LT(max_error4, 1.1 * max_predicted4);
}

// One operating point for the Jacobian checks. a_offset set: P2 is placed so that the first
// sub-step has A = P1 - P2 + tau b q = a_offset (near the no-inflow switch).
struct JacobianCase {
  std::string name;
  double p2, d, p1, q, b, h;
  int substeps;
  bool place_by_a = false;
  double a_offset = 0.0;
};

std::ostream& operator<<(std::ostream& os, const JacobianCase& c) { return os << c.name; }

class DiscreteEq6JacobianTest : public ::testing::TestWithParam<JacobianCase> {};

TEST_P(DiscreteEq6JacobianTest, MatchesCentralFiniteDifferences) {
  JacobianCase c = GetParam();
  if (c.place_by_a) c.p2 = c.p1 + c.h / c.substeps * c.b * c.q - c.a_offset;
  const Eq6Step step = DiscreteEq6Step(c.p2, c.d, c.p1, c.q, c.b, c.h, c.substeps);
  auto next = [&](double p2, double d, double p1, double q) {
    return DiscreteEq6Step(p2, d, p1, q, c.b, c.h, c.substeps).p2_next;
  };
  // Steps small enough not to cross A = 0 (|a_offset| >= 50 Pa) and large enough that the
  // round-off |P2| 1e-16 / step stays below 1e-9 of the derivatives.
  const double e_p = 1.0, e_d = 1e-6 * c.d, e_q = 1e-6 * c.q;
  const double fd[4] = {
      (next(c.p2 + e_p, c.d, c.p1, c.q) - next(c.p2 - e_p, c.d, c.p1, c.q)) / (2 * e_p),
      (next(c.p2, c.d + e_d, c.p1, c.q) - next(c.p2, c.d - e_d, c.p1, c.q)) / (2 * e_d),
      (next(c.p2, c.d, c.p1 + e_p, c.q) - next(c.p2, c.d, c.p1 - e_p, c.q)) / (2 * e_p),
      (next(c.p2, c.d, c.p1, c.q + e_q) - next(c.p2, c.d, c.p1, c.q - e_q)) / (2 * e_q),
  };
  const double analytic[4] = {step.state_jacobian(0, 0), step.state_jacobian(0, 1),
                              step.input_jacobian(0, 0), step.input_jacobian(0, 1)};
  const char* names[4] = {"dP2'/dP2", "dP2'/dd", "dP2'/dP1", "dP2'/dq"};
  // Truncation error of the central difference well below 1e-6 relative; round-off of P2_next
  // (|P2| * 2^-52 per evaluation) divided by the step, with a factor 4 of margin.
  const double steps[4] = {e_p, e_d, e_p, e_q};
  const double ulp = std::ldexp(std::max(std::abs(c.p1), std::abs(c.p2)), -52);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(analytic[i], fd[i], 1e-6 * std::abs(fd[i]) + 4.0 * ulp / steps[i]) << names[i];
  }
  EXPECT_EQ(step.state_jacobian(1, 0), 0.0);
  EXPECT_EQ(step.state_jacobian(1, 1), 1.0);
  EXPECT_EQ(step.input_jacobian(1, 0), 0.0);
  EXPECT_EQ(step.input_jacobian(1, 1), 0.0);
}

std::vector<JacobianCase> JacobianCases() {
  const double b = 2.1904e9, d = 6.5524e6;
  std::vector<JacobianCase> cases;
  for (int n : {1, 4}) {
    const std::string sfx = "_substeps" + std::to_string(n);
    cases.push_back({"nominal" + sfx, 50e5, d, 60e5, 3.0, b, 1e-3, n});
    cases.push_back({"off_rest_low" + sfx, 35e5, d, 60e5, 3.0, b, 1e-3, n});
    cases.push_back({"off_rest_high" + sfx, 59.5e5, d * 0.9, 60e5, 3.0, b, 1e-3, n});
    cases.push_back({"low_flow" + sfx, 59e5, d, 60e5, 0.5, b, 1e-3, n});
    cases.push_back({"high_flow" + sfx, 40e5, d * 1.2, 62e5, 5.0, b, 1e-3, n});
    cases.push_back({"long_sample" + sfx, 50e5, d, 60e5, 3.0, b, 2e-2, n});
    cases.push_back({"above_p1" + sfx, 61e5, d, 60e5, 3.0, b, 1e-3, n});
    cases.push_back({"a_near_zero_plus" + sfx, 0, d, 60e5, 3.0, b, 1e-3, n, true, 200.0});
    cases.push_back({"a_tiny_plus" + sfx, 0, d, 60e5, 3.0, b, 1e-3, n, true, 50.0});
    cases.push_back({"a_near_zero_minus" + sfx, 0, d, 60e5, 3.0, b, 1e-3, n, true, -200.0});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(OperatingPoints, DiscreteEq6JacobianTest,
                         ::testing::ValuesIn(JacobianCases()),
                         [](const ::testing::TestParamInfo<JacobianCase>& info) {
                           return info.param.name;
                         });

TEST(DiscreteEq6StepTest, NoInflowBranchDrainsAtBQAndIsContinuousAtTheSwitch) {
  const double b = 2.1904e9, d = 6.5524e6, p1 = 60e5, q = 3.0, h = 1e-3;
  const double p2_switch = p1 + h * b * q;  // A = 0
  const Eq6Step at = DiscreteEq6Step(p2_switch, d, p1, q, b, h, 1);
  EXPECT_NEAR(at.p2_next, p1, 1e-9 * p1);
  const Eq6Step above = DiscreteEq6Step(p2_switch + 1e5, d, p1, q, b, h, 1);
  EXPECT_NEAR(above.p2_next, p2_switch + 1e5 - h * b * q, 1e-9 * p1);
  const Eq6Step just_below = DiscreteEq6Step(p2_switch - 1e-3, d, p1, q, b, h, 1);
  EXPECT_NEAR(just_below.p2_next, p1, 1.0);
}

}  // namespace
}  // namespace hotfire
