// DiscreteEq6StepRow (circuit_model.h): the filter's per-sample form of the discrete Eq. (6) map.
#include <bit>
#include <cmath>
#include <cstdint>
#include <tuple>

#include "gtest/gtest.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

// Nominal water-circuit point (circuit_model_test.cc): b = a^2 / V, d = b c, P1 = 60 bar, q = 3.
constexpr double kB = 1480.0 * 1480.0 / 1e-3;
constexpr double kD = kB * 2.9914175e-3;
constexpr double kP1 = 60e5;
constexpr double kQ = 3.0;

class DiscreteEq6StepRowTest : public ::testing::TestWithParam<std::tuple<int, double>> {};

// The matrices are the row plus the constant second rows [0 1] (dd'/d(P2, d)) and [0 0]
// (dd'/d(P1, q)), bit for bit, on both branches (inflow, and no inflow when P2 >= P1 + tau b q).
TEST_P(DiscreteEq6StepRowTest, MatchesTheMatrixFormBitForBit) {
  const auto [substeps, h] = GetParam();
  for (double p2 : {kP1 - 3.0e6, kP1 - 1e3, kP1, kP1 + 5e4, 1e5}) {
    for (double d_scale : {0.5, 1.0, 2.0}) {
      const double d = kD * d_scale;
      const Eq6StepRow row = DiscreteEq6StepRow(p2, d, kP1, kQ, kB, h, substeps);
      const Eq6Step step = DiscreteEq6Step(p2, d, kP1, kQ, kB, h, substeps);
      EXPECT_EQ(Bits(row.p2_next), Bits(step.p2_next));
      EXPECT_EQ(Bits(row.dp2_dp2), Bits(step.state_jacobian(0, 0)));
      EXPECT_EQ(Bits(row.dp2_dd), Bits(step.state_jacobian(0, 1)));
      EXPECT_EQ(step.state_jacobian(1, 0), 0.0);
      EXPECT_EQ(step.state_jacobian(1, 1), 1.0);
      EXPECT_EQ(Bits(row.dp2_dp1), Bits(step.input_jacobian(0, 0)));
      EXPECT_EQ(Bits(row.dp2_dq), Bits(step.input_jacobian(0, 1)));
      EXPECT_EQ(step.input_jacobian(1, 0), 0.0);
      EXPECT_EQ(step.input_jacobian(1, 1), 0.0);
    }
  }
}

// One sub-step by hand, from the closed form of the header: A = P1 - P2 + tau b q,
// s = sqrt(tau^2 k^2 + 4A), w = 2A / (s + tau k), P2' = P1 - w^2, dP2'/dP2 = 2w/s.
TEST(DiscreteEq6StepRowTest, OneSubStepFollowsTheClosedForm) {
  const double h = 1e-3;
  const double p2 = kP1 - 1e6;
  const double k = kD * std::pow(kQ, 0.125);
  const double a = kP1 - p2 + h * kB * kQ;
  const double s = std::sqrt(h * h * k * k + 4.0 * a);
  const double w = (s - h * k) / 2.0;
  const Eq6StepRow row = DiscreteEq6StepRow(p2, kD, kP1, kQ, kB, h, 1);
  EXPECT_NEAR(row.p2_next, kP1 - w * w, 1e-9 * kP1);
  EXPECT_NEAR(row.dp2_dp2, 2.0 * w / s, 1e-12);
  EXPECT_NEAR(row.dp2_dp1, 1.0 - 2.0 * w / s, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(SubstepsAndSteps, DiscreteEq6StepRowTest,
                         ::testing::Combine(::testing::Values(1, 2, 5, 64),
                                            ::testing::Values(1e-4, 1e-3, 0.1)));

}  // namespace
}  // namespace hotfire
