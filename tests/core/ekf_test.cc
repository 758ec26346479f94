#include "hotfire/ekf.h"

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <ostream>
#include <random>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The test geometry of circuit_model_test: b = a^2 / V, d = b c.
constexpr double kB = 1480.0 * 1480.0 / 1e-3;
constexpr double kTrueD = kB * 2.9914175e-3;  // 6.5524e6
constexpr double kH = 1e-3;                   // 1 kHz

// A bench section simulated from Eq. (6) itself: smooth true inputs, the cavity integrated by
// RK4 at 20 sub-steps per sample (|lambda| dt = 0.2: error ~0.2^5 / 120 of the deviation from
// rest per sub-step, far below the noise), and seeded Gaussian noise on the three sensors.
class Section {
 public:
  struct Measured {
    double p1, q, p2;
  };

  Section(uint64_t seed, double sigma_p1, double sigma_q, double sigma_p2)
      : rng_(seed), p1_noise_(0.0, sigma_p1), q_noise_(0.0, sigma_q), p2_noise_(0.0, sigma_p2) {
    p2_ = SteadyStateOutletPressure(kTrueD, P1(0.0), Q(0.0), kB);
  }

  // Slow set-point wander: P1 +-3 bar at 0.2 Hz, q +-0.5 kg/s at 0.13 Hz (cosines: start at rest).
  static double P1(double t) { return 60e5 - 3e5 * std::cos(2.0 * std::numbers::pi * 0.2 * t); }
  static double Q(double t) { return 3.0 - 0.5 * std::cos(2.0 * std::numbers::pi * 0.13 * t); }

  // Advances one sample and returns the noisy measurements at its end.
  Measured Next() {
    constexpr int kSub = 20;
    const double dt = kH / kSub;
    auto rate = [](double t, double p2) { return Eq6PressureRate(p2, kTrueD, P1(t), Q(t), kB); };
    for (int i = 0; i < kSub; ++i) {
      const double t = t_ + i * dt;
      const double k1 = rate(t, p2_);
      const double k2 = rate(t + dt / 2, p2_ + dt / 2 * k1);
      const double k3 = rate(t + dt / 2, p2_ + dt / 2 * k2);
      const double k4 = rate(t + dt, p2_ + dt * k3);
      p2_ += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    ++k_;
    t_ = k_ * kH;
    return {P1(t_) + p1_noise_(rng_), Q(t_) + q_noise_(rng_), p2_ + p2_noise_(rng_)};
  }

  double true_p2() const { return p2_; }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> p1_noise_, q_noise_, p2_noise_;
  double p2_;
  int64_t k_ = 0;
  double t_ = 0.0;
};

EkfResidualConfig Config(double initial_d) {
  EkfResidualConfig config;  // the noise defaults: P1 100 Pa, q 5 g/s, P2 50 Pa
  config.b = kB;
  config.initial_d = initial_d;
  return config;
}

OutletPressureEkf MakeEkf(const EkfResidualConfig& config) {
  absl::StatusOr<OutletPressureEkf> ekf = OutletPressureEkf::Create(config);
  EXPECT_TRUE(ekf.ok()) << ekf.status();
  return *std::move(ekf);
}

Section DefaultSection(uint64_t seed) {
  const EkfResidualConfig d;
  return Section(seed, d.inlet_pressure_noise_pa, d.mass_flow_noise_kg_s,
                 d.outlet_pressure_noise_pa);
}

// A detector holding a fault steps the filter with adapt_d = false: d is neither walked nor
// updated, exactly, while P2's estimate still follows the measurements.
TEST(EkfTest, WithoutAdaptingDKeepsDExactlyAndStillTracksP2) {
  OutletPressureEkf ekf = MakeEkf(Config(1.1 * kTrueD));
  Section section = DefaultSection(7);
  EkfStep step{};
  for (int k = 0; k < 200; ++k) {
    const auto s = section.Next();
    step = ekf.Step(s.p1, s.q, s.p2, kH);
  }
  const double d_before = ekf.state()(1);
  const double p11_before = ekf.covariance()(1, 1);
  for (int k = 0; k < 200; ++k) {
    const auto s = section.Next();
    step = ekf.Step(s.p1, s.q, s.p2 - 20000.0, kH, /*adapt_d=*/false);  // a 20 kPa fault on P2
  }
  EXPECT_EQ(ekf.state()(1), d_before);
  EXPECT_EQ(ekf.covariance()(1, 1), p11_before);
  // The filter's P2 follows the measurement (its gain on P2 is unchanged), so the prediction
  // sits about 20 kPa above it for as long as d is held.
  EXPECT_GT(-step.innovation, 10000.0);
}

class EkfSeedTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(EkfSeedTest, ConvergesToTrueDFromTenPercentOff) {
  OutletPressureEkf ekf = MakeEkf(Config(1.1 * kTrueD));
  Section section = DefaultSection(GetParam());
  EkfStep step{};
  for (int k = 0; k < 5000; ++k) {
    const Section::Measured m = section.Next();
    step = ekf.Step(m.p1, m.q, m.p2, kH);
    ASSERT_EQ(step.fault, InputFault::kNone);
  }
  // Sensitivity of P2 at rest to d: 2 (P1 - P2) / d = 0.23 Pa per unit d, so one sample with
  // ~2 kPa of input-driven prediction noise pins d to ~9e3 (0.13%); the random walk of 1e-5 d per
  // sample then balances at a posterior std of about sqrt(65 * 9e3) ~ 770 (0.012%).
  const double d_std = std::sqrt(step.d_variance);
  EXPECT_LT(d_std, 2e-3 * kTrueD);
  EXPECT_NEAR(step.d_estimate, kTrueD, 5.0 * d_std);
  EXPECT_NEAR(step.d_estimate, kTrueD, 2e-3 * kTrueD);
}

TEST_P(EkfSeedTest, StaysStableAndConsistentOverSixtySecondsAtOneKilohertz) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));  // d0 from the first sample's steady state
  Section section = DefaultSection(GetParam());
  int checked = 0;
  for (int k = 0; k < 60000; ++k) {
    const Section::Measured m = section.Next();
    const EkfStep step = ekf.Step(m.p1, m.q, m.p2, kH);
    ASSERT_EQ(step.fault, InputFault::kNone);
    const Eigen::Matrix2d& p = ekf.covariance();
    ASSERT_EQ(p(0, 1), p(1, 0)) << "k=" << k;  // symmetrised every step
    ASSERT_EQ(Eigen::LLT<Eigen::Matrix2d>(p).info(), Eigen::Success) << "not PD at k=" << k;
    ASSERT_GT(p(0, 0) * p(1, 1) - p(0, 1) * p(1, 0), 0.0) << "k=" << k;
    if (k < 1000) continue;
    // Bounded: the estimates stay within 6 posterior sigmas of the truth, and d within 0.5%.
    ++checked;
    ASSERT_NEAR(step.p2_estimate, section.true_p2(), 6.0 * std::sqrt(step.p2_variance)) << k;
    ASSERT_NEAR(step.d_estimate, kTrueD, 6.0 * std::sqrt(step.d_variance)) << k;
    ASSERT_NEAR(step.d_estimate, kTrueD, 5e-3 * kTrueD) << k;
  }
  EXPECT_EQ(checked, 59000);
}

TEST_P(EkfSeedTest, AverageNisIsNearOneOnConsistentData) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));
  Section section = DefaultSection(GetParam());
  double nis_sum = 0.0;
  int n = 0;
  for (int k = 0; k < 12000; ++k) {
    const Section::Measured m = section.Next();
    const EkfStep step = ekf.Step(m.p1, m.q, m.p2, kH);
    if (k < 2000) continue;  // let d converge from its one-sample estimate
    ASSERT_TRUE(step.initialized);
    ASSERT_NEAR(step.nis, step.innovation * step.innovation / step.innovation_variance,
                1e-12 * step.nis);
    nis_sum += step.nis;
    ++n;
  }
  // On data that follow the filter's model, innovation / sqrt(S) is white N(0, 1): NIS ~ chi^2(1)
  // has mean 1 and variance 2, so the mean of 10^4 values is 1 +- 0.014 (1 sigma). What the model
  // adds beyond the simulation (10 Pa of P2 process noise and d's random walk, ~200 Pa against
  // S ~ (2 kPa)^2) lowers it by about 1%, the linearisation of 2 kPa of input-driven error on a
  // 7.6 bar drop by less. [0.9, 1.1] holds those with a 5 sigma margin, well inside the
  // [0.7, 1.3] of a usable filter.
  ASSERT_EQ(n, 10000);
  const double mean_nis = nis_sum / n;
  EXPECT_GT(mean_nis, 0.9);
  EXPECT_LT(mean_nis, 1.1);
}

TEST_P(EkfSeedTest, NisIsFarAboveOneWhenInputNoiseIsNotCarriedThroughTheModel) {
  // The counter-example that makes the test above meaningful: a filter that believes its inputs
  // exactly sees ~2 kPa innovations against S ~ (50 Pa)^2 + small.
  EkfResidualConfig config = Config(0.0);
  config.inlet_pressure_noise_pa = 0.0;
  config.mass_flow_noise_kg_s = 0.0;
  OutletPressureEkf ekf = MakeEkf(config);
  Section section = DefaultSection(GetParam());
  double nis_sum = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const Section::Measured m = section.Next();
    const EkfStep step = ekf.Step(m.p1, m.q, m.p2, kH);
    if (k >= 1000) nis_sum += step.nis;
  }
  EXPECT_GT(nis_sum / 2000, 10.0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, EkfSeedTest, ::testing::Values(1, 2, 3));

TEST(EkfTest, FirstSampleInitialisesFromTheSteadyStateOfEq6) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));
  EXPECT_FALSE(ekf.initialized());
  const double p1 = 60e5, q = 3.0, z = 51e5;
  const EkfStep step = ekf.Step(p1, q, z, kH);
  EXPECT_FALSE(step.initialized);
  EXPECT_EQ(step.fault, InputFault::kNone);
  EXPECT_TRUE(ekf.initialized());
  EXPECT_TRUE(std::isnan(step.innovation));
  EXPECT_TRUE(std::isnan(step.nis));
  // d0 = b q / (q^0.125 sqrt(P1 - z)) = 2.1904e9 * 3 / (1.147203 * 948.683) = 6.0379e6.
  const double d0 = kB * q / (std::pow(q, 0.125) * std::sqrt(p1 - z));
  EXPECT_NEAR(step.d_estimate, d0, 1e-9 * d0);
  EXPECT_NEAR(step.d_estimate, 6.0379e6, 1e2);
  EXPECT_EQ(step.p2_estimate, z);
  EXPECT_NEAR(step.d_variance, (0.1 * d0) * (0.1 * d0), 1e-9 * d0 * d0);
  EXPECT_EQ(step.p2_variance, 1e4 * 1e4);
  EXPECT_EQ(ekf.covariance()(0, 1), 0.0);
  // That d0 makes z a rest point of Eq. (6).
  EXPECT_NEAR(Eq6PressureRate(z, step.d_estimate, p1, q, kB), 0.0, 1e-9 * kB * q);
}

TEST(EkfTest, SteadyStateStartWaitsForTheRegressorToReachMinRegressor) {
  EkfResidualConfig config = Config(0.0);
  config.min_regressor = 500.0;  // phi at 60 bar / 51 bar / 3 kg/s is 1.147 * 948.7 = 1088
  OutletPressureEkf ekf = MakeEkf(config);
  // A bench at rest: 0.002 kg/s and 300 Pa of noise give phi = 0.46 * 17.3 = 8, far below.
  const EkfStep rest = ekf.Step(101625.0, 0.002, 101325.0, kH);
  EXPECT_EQ(rest.fault, InputFault::kNone);
  EXPECT_FALSE(rest.initialized);
  EXPECT_FALSE(ekf.initialized());
  EXPECT_TRUE(std::isnan(rest.d_estimate));
  // With flow, d0 comes from that sample's steady state, not from the noise at rest.
  const double p1 = 60e5, q = 3.0, z = 51e5;
  const EkfStep first = ekf.Step(p1, q, z, kH);
  EXPECT_TRUE(ekf.initialized());
  const double d0 = kB * q / (std::pow(q, 0.125) * std::sqrt(p1 - z));
  EXPECT_NEAR(first.d_estimate, d0, 1e-9 * d0);
}

TEST(EkfTest, NegativeMinRegressorIsRefused) {
  EkfResidualConfig config = Config(0.0);
  config.min_regressor = -1.0;
  const auto ekf = OutletPressureEkf::Create(config);
  EXPECT_EQ(ekf.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(ekf.status().message().find("min_regressor"), absl::string_view::npos);
}

TEST(EkfTest, ConfiguredInitialDIsUsedAsIs) {
  OutletPressureEkf ekf = MakeEkf(Config(7e6));
  const EkfStep step = ekf.Step(60e5, 3.0, 60e5, kH);  // P1 == z is fine when d0 is given
  EXPECT_EQ(step.fault, InputFault::kNone);
  EXPECT_EQ(step.d_estimate, 7e6);
  EXPECT_TRUE(ekf.initialized());
}

TEST(EkfTest, ZeroPressureDropCannotInitialiseDFromSteadyState) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));
  const EkfStep step = ekf.Step(60e5, 3.0, 60e5, kH);
  EXPECT_EQ(step.fault, InputFault::kNegativePressureDrop);
  EXPECT_FALSE(ekf.initialized());
}

// Steps recomputed from the textbook equations with Eigen, the covariance in the plain (not
// Joseph) form P = (I - K H) P^-, algebraically equal for the optimal gain.
class EkfEquationsTest : public ::testing::TestWithParam<int> {};

TEST_P(EkfEquationsTest, StepMatchesTheKalmanEquationsComputedByHand) {
  const int substeps = GetParam();
  EkfResidualConfig config = Config(6.5e6);  // a known d0 pins the random-walk term
  config.substeps = substeps;
  OutletPressureEkf ekf = MakeEkf(config);
  ekf.Step(60e5, 3.0, 52.3e5, kH);

  Eigen::Matrix2d sigma_u = Eigen::Matrix2d::Zero();
  sigma_u(0, 0) = 100.0 * 100.0;   // P1 noise
  sigma_u(1, 1) = 0.005 * 0.005;   // q noise
  Eigen::Matrix2d q_model = Eigen::Matrix2d::Zero();
  q_model(0, 0) = 10.0 * 10.0;                 // p2_process_noise_pa
  q_model(1, 1) = std::pow(1e-5 * 6.5e6, 2);   // d_relative_random_walk * |d0|
  const double r = 50.0 * 50.0;

  // A few steps with different inputs and innovations of both signs.
  const double inputs[][3] = {{60.1e5, 3.05, -800.0}, {59.8e5, 2.9, 1500.0}, {60e5, 3.0, 20.0}};
  for (const auto& in : inputs) {
    const double p1 = in[0], q = in[1];
    const Eigen::Vector2d x = ekf.state();
    const Eigen::Matrix2d p = ekf.covariance();
    const Eq6Step m = DiscreteEq6Step(x(0), x(1), p1, q, kB, kH, substeps);
    const Eigen::Matrix2d p_prior = m.state_jacobian * p * m.state_jacobian.transpose() +
                                    m.input_jacobian * sigma_u * m.input_jacobian.transpose() +
                                    q_model;
    const double z = m.p2_next + in[2];
    const double s = p_prior(0, 0) + r;
    const Eigen::Vector2d gain = p_prior.col(0) / s;
    const Eigen::Vector2d x_post = Eigen::Vector2d(m.p2_next, x(1)) + gain * in[2];
    Eigen::Matrix2d i_kh = Eigen::Matrix2d::Identity();
    i_kh(0, 0) -= gain(0);
    i_kh(1, 0) -= gain(1);
    const Eigen::Matrix2d p_post = i_kh * p_prior;

    const EkfStep step = ekf.Step(p1, q, z, kH);
    ASSERT_TRUE(step.initialized);
    EXPECT_NEAR(step.predicted_p2, m.p2_next, 1e-9 * p1);
    EXPECT_NEAR(step.innovation, in[2], 1e-6);
    EXPECT_NEAR(step.innovation_variance, s, 1e-9 * s);
    EXPECT_NEAR(step.nis, in[2] * in[2] / s, 1e-9 * (1.0 + step.nis));
    EXPECT_NEAR(step.p2_estimate, x_post(0), 1e-6);
    EXPECT_NEAR(step.d_estimate, x_post(1), 1e-9 * x_post(1));
    EXPECT_NEAR(step.p2_variance, p_post(0, 0), 1e-7 * p_post(0, 0));
    EXPECT_NEAR(step.d_variance, p_post(1, 1), 1e-7 * p_post(1, 1));
    EXPECT_NEAR(ekf.covariance()(0, 1), 0.5 * (p_post(0, 1) + p_post(1, 0)),
                1e-7 * std::sqrt(p_post(0, 0) * p_post(1, 1)));
  }
}

INSTANTIATE_TEST_SUITE_P(Substeps, EkfEquationsTest, ::testing::Values(1, 4));

struct InvalidCase {
  std::string name;
  double p1, q, z, h;
  InputFault fault;
};
std::ostream& operator<<(std::ostream& os, const InvalidCase& c) { return os << c.name; }

class EkfInvalidSampleTest : public ::testing::TestWithParam<InvalidCase> {};

TEST_P(EkfInvalidSampleTest, HoldsStateAndReportsTheFault) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));
  Section section = DefaultSection(11);
  for (int k = 0; k < 200; ++k) {
    const Section::Measured m = section.Next();
    ekf.Step(m.p1, m.q, m.p2, kH);
  }
  const Eigen::Vector2d x = ekf.state();
  const Eigen::Matrix2d p = ekf.covariance();
  const InvalidCase& c = GetParam();
  const EkfStep step = ekf.Step(c.p1, c.q, c.z, c.h);
  EXPECT_EQ(step.fault, c.fault);
  EXPECT_TRUE(step.initialized);
  EXPECT_TRUE(std::isnan(step.innovation));
  EXPECT_TRUE(std::isnan(step.nis));
  EXPECT_EQ(step.p2_estimate, x(0));
  EXPECT_EQ(step.d_estimate, x(1));
  EXPECT_EQ(ekf.state(), x);
  EXPECT_EQ(ekf.covariance(), p);
}

INSTANTIATE_TEST_SUITE_P(
    Faults, EkfInvalidSampleTest,
    ::testing::Values(
        InvalidCase{"nan_p1", kNaN, 3.0, 52e5, kH, InputFault::kNotFinite},
        InvalidCase{"inf_q", 60e5, kInf, 52e5, kH, InputFault::kNotFinite},
        InvalidCase{"nan_z", 60e5, 3.0, kNaN, kH, InputFault::kNotFinite},
        InvalidCase{"nan_h", 60e5, 3.0, 52e5, kNaN, InputFault::kNotFinite},
        InvalidCase{"zero_h", 60e5, 3.0, 52e5, 0.0, InputFault::kTimeNotIncreasing},
        InvalidCase{"p1_below_z", 51e5, 3.0, 52e5, kH, InputFault::kNegativePressureDrop},
        InvalidCase{"drop_before_flow", 51e5, 0.0, 52e5, kH, InputFault::kNegativePressureDrop},
        InvalidCase{"zero_flow", 60e5, 0.0, 52e5, kH, InputFault::kNonPositiveFlow},
        InvalidCase{"negative_flow", 60e5, -1.0, 52e5, kH, InputFault::kNonPositiveFlow}),
    [](const ::testing::TestParamInfo<InvalidCase>& info) { return info.param.name; });

TEST(EkfTest, PredictsOverTheHeldSamplesWhenInputsComeBack) {
  OutletPressureEkf ekf = MakeEkf(Config(0.0));
  Section section = DefaultSection(5);
  for (int k = 0; k < 200; ++k) {
    const Section::Measured m = section.Next();
    ekf.Step(m.p1, m.q, m.p2, kH);
  }
  const Eigen::Vector2d x = ekf.state();
  for (int k = 0; k < 4; ++k) ekf.Step(kNaN, 3.0, 52e5, kH);
  const double p1 = 60.2e5, q = 3.1;
  const double expected = DiscreteEq6Step(x(0), x(1), p1, q, kB, 5 * kH, 1).p2_next;
  const EkfStep step = ekf.Step(p1, q, 52e5, kH);
  EXPECT_EQ(step.fault, InputFault::kNone);
  EXPECT_NEAR(step.predicted_p2, expected, 1e-9 * p1);
}

struct ValidationCase {
  std::string field;
  std::function<void(EkfResidualConfig&)> mutate;
};
std::ostream& operator<<(std::ostream& os, const ValidationCase& c) { return os << c.field; }

class EkfValidationTest : public ::testing::TestWithParam<ValidationCase> {};

TEST_P(EkfValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  EkfResidualConfig config = Config(0.0);
  ASSERT_TRUE(OutletPressureEkf::Create(config).ok());
  GetParam().mutate(config);
  const absl::StatusOr<OutletPressureEkf> ekf = OutletPressureEkf::Create(config);
  EXPECT_EQ(ekf.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ekf.status().message().substr(0, GetParam().field.size() + 1), GetParam().field + ":")
      << ekf.status();
}

INSTANTIATE_TEST_SUITE_P(
    Fields, EkfValidationTest,
    ::testing::Values(
        ValidationCase{"b", [](auto& c) { c.b = 0.0; }},  // the struct's default: must be set
        ValidationCase{"b", [](auto& c) { c.b = kInf; }},
        ValidationCase{"initial_d", [](auto& c) { c.initial_d = -1.0; }},
        ValidationCase{"initial_d", [](auto& c) { c.initial_d = kNaN; }},
        ValidationCase{"initial_p2_std_pa", [](auto& c) { c.initial_p2_std_pa = 0.0; }},
        ValidationCase{"initial_d_relative_std", [](auto& c) { c.initial_d_relative_std = -0.1; }},
        ValidationCase{"inlet_pressure_noise_pa", [](auto& c) { c.inlet_pressure_noise_pa = -1; }},
        ValidationCase{"mass_flow_noise_kg_s", [](auto& c) { c.mass_flow_noise_kg_s = kNaN; }},
        ValidationCase{"outlet_pressure_noise_pa", [](auto& c) { c.outlet_pressure_noise_pa = 0; }},
        ValidationCase{"p2_process_noise_pa", [](auto& c) { c.p2_process_noise_pa = -1.0; }},
        ValidationCase{"d_relative_random_walk", [](auto& c) { c.d_relative_random_walk = kInf; }},
        ValidationCase{"substeps", [](auto& c) { c.substeps = 0; }},
        ValidationCase{"substeps", [](auto& c) { c.substeps = 65; }}),
    [](const ::testing::TestParamInfo<ValidationCase>& info) {
      return info.param.field + "_" + std::to_string(info.index);
    });

TEST(EkfTest, ValidationMessageQuotesTheValue) {
  EkfResidualConfig config = Config(0.0);
  config.substeps = 100;
  EXPECT_EQ(OutletPressureEkf::Create(config).status().message(),
            "substeps: must be in [1, 64], got 100");
  config = Config(0.0);
  config.b = 0.0;
  EXPECT_EQ(OutletPressureEkf::Create(config).status().message(),
            "b: must be finite and > 0, got 0");
}

TEST(EkfTest, ZeroInputNoiseAndZeroProcessNoiseAreAccepted) {
  EkfResidualConfig config = Config(0.0);
  config.inlet_pressure_noise_pa = 0.0;
  config.mass_flow_noise_kg_s = 0.0;
  config.p2_process_noise_pa = 0.0;
  config.d_relative_random_walk = 0.0;
  config.substeps = 64;
  EXPECT_TRUE(OutletPressureEkf::Create(config).ok());
}

}  // namespace
}  // namespace hotfire
