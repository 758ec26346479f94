#include "hotfire/rls.h"

#include <cmath>
#include <functional>
#include <limits>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

constexpr double kTrueC = 2.9914175e-3;  // the test geometry of circuit_model_test

RlsResidualConfig Config(double forgetting, double initial_c) {
  RlsResidualConfig config;
  config.forgetting_factor = forgetting;
  config.initial_c = initial_c;
  config.initial_covariance = 1.0;
  config.min_regressor = 1e-6;
  config.max_covariance = 1e3;
  return config;
}

CoefficientRls MakeRls(const RlsResidualConfig& config) {
  absl::StatusOr<CoefficientRls> rls = CoefficientRls::Create(config);
  EXPECT_TRUE(rls.ok()) << rls.status();
  return *std::move(rls);
}

// An operating point moving over 5-15 bar of pressure drop; q from Eq. (5) with the true c.
struct Sample {
  double p1, p2, q;
};
Sample TrueSample(int k) {
  const double t = k * 1e-3;
  const double p1 = 60e5 + 3e5 * std::sin(0.7 * t);
  const double dp = 10e5 + 5e5 * std::sin(2.1 * t + 0.3);
  return {p1, p1 - dp, SteadyStateFlow(kTrueC, p1, p1 - dp)};
}

struct RlsCase {
  uint64_t seed;
  double forgetting;
};
std::ostream& operator<<(std::ostream& os, const RlsCase& c) {
  return os << "seed" << c.seed << "_f" << c.forgetting;
}

class RlsConvergenceTest : public ::testing::TestWithParam<RlsCase> {};

TEST_P(RlsConvergenceTest, ConvergesToTrueCOnNoiseFreeDataFromAWrongStart) {
  CoefficientRls rls = MakeRls(Config(GetParam().forgetting, 0.7 * kTrueC));
  ASSERT_TRUE(rls.initialized());
  RlsStep step{};
  for (int k = 0; k < 3000; ++k) {
    const Sample s = TrueSample(k + static_cast<int>(GetParam().seed) * 1000);
    step = rls.Step(s.p1, s.p2, s.q);
    ASSERT_TRUE(step.updated);
    ASSERT_EQ(step.fault, InputFault::kNone);
  }
  // Noise-free, the estimate is c + (c0 - c) (f^n / P0) / (f^n / P0 + sum f^(n-i) phi_i^2); with
  // P0 = 1 and phi^2 >= 5e5 per sample, that is <= 0.3 c / 1.5e9 = 2e-10 c after 3000 samples
  // even without forgetting (and far less with it).
  EXPECT_NEAR(step.c_hat, kTrueC, 1e-9 * kTrueC);
  EXPECT_LT(step.covariance, 1e-6);
}

// The closed form of exponentially weighted least squares with a prior, which RLS computes
// recursively: c_n = (f^n c0 / P0 + sum f^(n-i) phi_i q_i) / (f^n / P0 + sum f^(n-i) phi_i^2),
// P_n = 1 / (f^n / P0 + sum f^(n-i) phi_i^2).
TEST_P(RlsConvergenceTest, EqualsWeightedBatchLeastSquaresOnNoisyData) {
  const double f = GetParam().forgetting;
  const double c0 = 1.3 * kTrueC, p0 = 1e-6;
  RlsResidualConfig config = Config(f, c0);
  config.initial_covariance = p0;
  CoefficientRls rls = MakeRls(config);
  std::mt19937_64 rng(GetParam().seed);
  std::normal_distribution<double> p_noise(0.0, 100.0), q_noise(0.0, 0.005);
  double numerator = c0 / p0, denominator = 1.0 / p0;
  for (int k = 0; k < 2000; ++k) {
    const Sample s = TrueSample(k);
    const double p1 = s.p1 + p_noise(rng), p2 = s.p2 + p_noise(rng), q = s.q + q_noise(rng);
    const RlsStep step = rls.Step(p1, p2, q);
    const double phi = std::pow(q, 0.125) * std::sqrt(p1 - p2);
    numerator = f * numerator + phi * q;
    denominator = f * denominator + phi * phi;
    ASSERT_NEAR(step.c_hat, numerator / denominator, 1e-9 * kTrueC) << "k=" << k;
    ASSERT_NEAR(step.covariance, 1.0 / denominator, 1e-9 / denominator) << "k=" << k;
  }
}

TEST_P(RlsConvergenceTest, ConvergesCloseToTrueCOnNoisyData) {
  const double f = GetParam().forgetting;
  CoefficientRls rls = MakeRls(Config(f, 0.0));
  std::mt19937_64 rng(GetParam().seed);
  const double sigma_p = 100.0, sigma_q = 0.005;
  std::normal_distribution<double> p_noise(0.0, sigma_p), q_noise(0.0, sigma_q);
  // Per sample, q / phi = c q^0.875 / sqrt(P1 - P2) carries a relative error of
  // sqrt((0.875 sigma_q / q)^2 + (0.5 sqrt(2) sigma_p / dp)^2) <= 2.2e-3 at the smallest
  // q = 2.0 kg/s, dp = 5 bar. Forgetting averages over an effective window of (1 + f) / (1 - f)
  // samples, so the std of c_hat is <= 2.2e-3 sqrt((1 - f) / (1 + f)) relative (f = 1: the whole
  // run). Errors-in-variables bias is O(2.2e-3^2), negligible. Allow 6 sigma at every sample.
  const int samples = 20000, burn_in = 5000;
  const double window = f < 1.0 ? (1.0 + f) / (1.0 - f) : burn_in;
  const double bound = 6.0 * 2.2e-3 / std::sqrt(window) * kTrueC;
  double worst = 0.0;
  for (int k = 0; k < samples; ++k) {
    const Sample s = TrueSample(k);
    const RlsStep step = rls.Step(s.p1 + p_noise(rng), s.p2 + p_noise(rng), s.q + q_noise(rng));
    ASSERT_EQ(step.fault, InputFault::kNone);
    if (k >= burn_in) worst = std::max(worst, std::abs(step.c_hat - kTrueC));
  }
  EXPECT_LT(worst, bound);
  EXPECT_GT(bound, 0.0);
}

INSTANTIATE_TEST_SUITE_P(SeedsAndForgetting, RlsConvergenceTest,
                         ::testing::Values(RlsCase{1, 1.0}, RlsCase{2, 0.999}, RlsCase{3, 0.999},
                                           RlsCase{4, 0.99}, RlsCase{5, 0.9995}),
                         [](const ::testing::TestParamInfo<RlsCase>& info) {
                           std::string name = "seed" + std::to_string(info.param.seed) + "_f" +
                                              std::to_string(info.param.forgetting);
                           for (char& ch : name) {
                             if (ch == '.') ch = '_';
                           }
                           return name;
                         });

TEST(RlsTest, FirstValidSampleInitialisesCFromZero) {
  CoefficientRls rls = MakeRls(Config(0.999, 0.0));
  EXPECT_FALSE(rls.initialized());
  EXPECT_TRUE(std::isnan(rls.c_hat()));
  // An invalid sample does not initialise.
  RlsStep step = rls.Step(50e5, 60e5, 3.0);
  EXPECT_EQ(step.fault, InputFault::kNegativePressureDrop);
  EXPECT_FALSE(step.initialized);
  EXPECT_TRUE(std::isnan(step.c_hat));
  // q = 3, dp = 1e6: c0 = 3 / (3^0.125 * 1000) = 3 / 1147.2 = 2.6151e-3.
  step = rls.Step(60e5, 50e5, 3.0);
  EXPECT_TRUE(step.initialized);
  EXPECT_FALSE(step.updated);
  EXPECT_NEAR(step.c_hat, 3.0 / (std::pow(3.0, 0.125) * 1000.0), 1e-15);
  EXPECT_NEAR(step.c_hat, 2.6151e-3, 1e-7);
  EXPECT_EQ(step.covariance, 1.0);
  step = rls.Step(60e5, 50e5, 3.0);
  EXPECT_TRUE(step.updated);
}

TEST(RlsTest, HoldsStillWithoutExcitationForManySamplesDespiteForgetting) {
  RlsResidualConfig config = Config(0.99, 0.0);
  config.min_regressor = 10.0;  // nominal phi ~ 1100
  CoefficientRls rls = MakeRls(config);
  for (int k = 0; k < 500; ++k) {
    const Sample s = TrueSample(k);
    rls.Step(s.p1, s.p2, s.q);
  }
  const double c_before = rls.c_hat(), p_before = rls.covariance();
  ASSERT_NEAR(c_before, kTrueC, 1e-9 * kTrueC);
  const Sample quiet[] = {
      {60e5, 60e5, 3.0},          // P1 == P2: phi = 0
      {1.01325e5, 1.0e5, 1e-5},   // shutdown: phi = 0.237 * 36.4 = 8.6
      {1.01325e5, 1.01e5, 1e-4},  // phi = 0.316 * 18.0 = 5.7
      {60e5, 59.9999e5, 2.0},     // dp = 10 Pa: phi = 1.09 * 3.16 = 3.4
  };
  for (const Sample& s : quiet) ASSERT_LT(Regressor(s.q, s.p1, s.p2), config.min_regressor);
  for (int k = 0; k < 20000; ++k) {
    const Sample& s = quiet[k % 4];
    const RlsStep step = rls.Step(s.p1, s.p2, s.q);
    ASSERT_FALSE(step.updated);
    ASSERT_EQ(step.fault, InputFault::kNone);
    ASSERT_EQ(step.c_hat, c_before);
    ASSERT_EQ(step.covariance, p_before);
  }
  // Without the skip, 0.99^-20000 would have blown the covariance up to max_covariance.
  EXPECT_LE(rls.covariance(), config.max_covariance);
}

TEST(RlsTest, CovarianceIsClampedUnderWeakExcitation) {
  RlsResidualConfig config = Config(0.9, kTrueC);
  config.initial_covariance = 1.0;
  config.max_covariance = 50.0;
  config.min_regressor = 1e-3;
  CoefficientRls rls = MakeRls(config);
  // phi = 1e-2, just above min_regressor: P / (f + phi^2 P) grows by ~1/f per sample until
  // phi^2 P ~ 1 - f, i.e. P ~ 1000 > max_covariance: the clamp must hold it at 50.
  const double q = 1e-2;
  const double dp = std::pow(1e-2 / std::pow(q, 0.125), 2);
  double max_seen = 0.0;
  for (int k = 0; k < 500; ++k) {
    const RlsStep step = rls.Step(1e5 + dp, 1e5, q);
    ASSERT_TRUE(step.updated);
    ASSERT_LE(step.covariance, config.max_covariance);
    max_seen = std::max(max_seen, step.covariance);
  }
  EXPECT_EQ(max_seen, config.max_covariance);
}

struct InvalidCase {
  std::string name;
  double p1, p2, q;
  InputFault fault;
};
std::ostream& operator<<(std::ostream& os, const InvalidCase& c) { return os << c.name; }

class RlsInvalidSampleTest : public ::testing::TestWithParam<InvalidCase> {};

TEST_P(RlsInvalidSampleTest, HoldsStateAndReportsTheFault) {
  CoefficientRls rls = MakeRls(Config(0.999, 0.0));
  for (int k = 0; k < 100; ++k) {
    const Sample s = TrueSample(k);
    rls.Step(s.p1, s.p2, s.q);
  }
  const double c_before = rls.c_hat(), p_before = rls.covariance();
  const InvalidCase& c = GetParam();
  const RlsStep step = rls.Step(c.p1, c.p2, c.q);
  EXPECT_EQ(step.fault, c.fault);
  EXPECT_FALSE(step.updated);
  EXPECT_EQ(step.c_hat, c_before);
  EXPECT_EQ(step.covariance, p_before);
  EXPECT_EQ(rls.c_hat(), c_before);
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

INSTANTIATE_TEST_SUITE_P(
    Faults, RlsInvalidSampleTest,
    ::testing::Values(InvalidCase{"nan_p1", kNaN, 50e5, 3.0, InputFault::kNotFinite},
                      InvalidCase{"nan_p2", 60e5, kNaN, 3.0, InputFault::kNotFinite},
                      InvalidCase{"inf_q", 60e5, 50e5, kInf, InputFault::kNotFinite},
                      InvalidCase{"nan_wins_over_bad_drop", 40e5, 50e5, kNaN,
                                  InputFault::kNotFinite},
                      InvalidCase{"p1_below_p2", 49e5, 50e5, 3.0,
                                  InputFault::kNegativePressureDrop},
                      InvalidCase{"drop_before_flow", 49e5, 50e5, -1.0,
                                  InputFault::kNegativePressureDrop},
                      InvalidCase{"zero_flow", 60e5, 50e5, 0.0, InputFault::kNonPositiveFlow},
                      InvalidCase{"negative_flow", 60e5, 50e5, -0.1,
                                  InputFault::kNonPositiveFlow}),
    [](const ::testing::TestParamInfo<InvalidCase>& info) { return info.param.name; });

struct ValidationCase {
  std::string field;
  std::function<void(RlsResidualConfig&)> mutate;
};
std::ostream& operator<<(std::ostream& os, const ValidationCase& c) { return os << c.field; }

class RlsValidationTest : public ::testing::TestWithParam<ValidationCase> {};

TEST_P(RlsValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  RlsResidualConfig config;  // the defaults are valid
  ASSERT_TRUE(CoefficientRls::Create(config).ok());
  GetParam().mutate(config);
  const absl::StatusOr<CoefficientRls> rls = CoefficientRls::Create(config);
  EXPECT_EQ(rls.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(rls.status().message().substr(0, GetParam().field.size() + 1),
            GetParam().field + ":")
      << rls.status();
}

INSTANTIATE_TEST_SUITE_P(
    Fields, RlsValidationTest,
    ::testing::Values(
        ValidationCase{"forgetting_factor", [](auto& c) { c.forgetting_factor = 0.0; }},
        ValidationCase{"forgetting_factor", [](auto& c) { c.forgetting_factor = 1.0001; }},
        ValidationCase{"forgetting_factor", [](auto& c) { c.forgetting_factor = kNaN; }},
        ValidationCase{"initial_c", [](auto& c) { c.initial_c = -1e-3; }},
        ValidationCase{"initial_c", [](auto& c) { c.initial_c = kInf; }},
        ValidationCase{"initial_covariance", [](auto& c) { c.initial_covariance = 0.0; }},
        ValidationCase{"initial_covariance", [](auto& c) { c.initial_covariance = kNaN; }},
        ValidationCase{"min_regressor", [](auto& c) { c.min_regressor = 0.0; }},
        ValidationCase{"min_regressor", [](auto& c) { c.min_regressor = kInf; }},
        ValidationCase{"max_covariance", [](auto& c) { c.max_covariance = 0.5; }},
        ValidationCase{"max_covariance", [](auto& c) { c.max_covariance = kInf; }}),
    [](const ::testing::TestParamInfo<ValidationCase>& info) {
      return info.param.field + "_" + std::to_string(info.index);
    });

TEST(RlsTest, ValidationMessageQuotesTheValue) {
  RlsResidualConfig config;
  config.forgetting_factor = 1.5;
  EXPECT_EQ(CoefficientRls::Create(config).status().message(),
            "forgetting_factor: must be in (0, 1], got 1.5");
}

}  // namespace
}  // namespace hotfire
