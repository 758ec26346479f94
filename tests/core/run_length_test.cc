#include "hotfire/run_length.h"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "gtest/gtest.h"
#include "hotfire/cusum.h"
#include "hotfire/run_config.h"

namespace hotfire {
namespace {

// Standard normal deviates by Box-Muller from a seeded 64-bit Mersenne twister.
class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : engine_(seed) {}
  double Next() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    // u in (0, 1]: 53 random bits, shifted off 0 so that log(u) is finite.
    const double u1 = (static_cast<double>(engine_() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(2.0 * std::numbers::pi * u2);
    have_spare_ = true;
    return radius * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

struct Simulated {
  double mean;
  double standard_error;
};

// Brute force: Hotfire's own Cusum (Eq. 7) on white N(0, 1) residuals with delta = k (sigma = 1,
// t_det = k) and lambda = h / k, restarted from S = 0 after every alarm; the run length is the
// number of samples up to and including the first flagged one.
Simulated SimulateArl(double k, double h, bool two_sided, int runs, uint64_t seed) {
  CusumConfig config;
  config.lambda = h / k;
  Cusum cusum = *Cusum::Create(config);
  Gaussian noise(seed);
  double sum = 0.0;
  double sum_squares = 0.0;
  for (int run = 0; run < runs; ++run) {
    cusum.Reset();
    int64_t length = 0;
    while (true) {
      ++length;
      const CusumStep step = cusum.Step(noise.Next(), k);
      if (step.flag_s1 || (two_sided && step.flag_s2)) break;
    }
    sum += static_cast<double>(length);
    sum_squares += static_cast<double>(length) * static_cast<double>(length);
  }
  const double mean = sum / runs;
  const double variance = (sum_squares - runs * mean * mean) / (runs - 1);
  return {mean, std::sqrt(variance / runs)};
}

// (k, h): one-sided ARLs of about 100 to 4000 samples, so that 10 000 runs take well under a
// second.
class RunLengthSimulationTest : public testing::TestWithParam<std::tuple<double, double>> {};

TEST_P(RunLengthSimulationTest, MarkovChainArlMatchesBruteForceCusumOnWhiteNoise) {
  const auto [k, h] = GetParam();
  const Simulated sim = SimulateArl(k, h, /*two_sided=*/false, 10'000, /*seed=*/1234);
  const double markov = MarkovChainArl(k, h);
  // 4 standard errors of the simulation, plus 0.5 % for the chain's discretisation.
  EXPECT_NEAR(markov, sim.mean, 4.0 * sim.standard_error + 0.005 * sim.mean)
      << "k=" << k << " h=" << h << " simulated " << sim.mean << " +- " << sim.standard_error;
}

TEST_P(RunLengthSimulationTest, TwoSidedArlMatchesBruteForceTwoSidedCusum) {
  const auto [k, h] = GetParam();
  const Simulated sim = SimulateArl(k, h, /*two_sided=*/true, 10'000, /*seed=*/99);
  const double one_sided = MarkovChainArl(k, h);
  // 1/ARL2 = 2/ARL1 is exact only asymptotically: 3 % beyond the simulation's own error.
  EXPECT_NEAR(TwoSidedArl(one_sided, one_sided), sim.mean, 4.0 * sim.standard_error + 0.03 * sim.mean)
      << "k=" << k << " h=" << h << " simulated " << sim.mean << " +- " << sim.standard_error;
}

INSTANTIATE_TEST_SUITE_P(ArlNear100To4000, RunLengthSimulationTest,
                         testing::Values(std::make_tuple(0.25, 6.0), std::make_tuple(0.5, 3.0),
                                         std::make_tuple(0.5, 4.0), std::make_tuple(1.0, 2.0),
                                         std::make_tuple(1.0, 3.0), std::make_tuple(2.0, 0.5),
                                         std::make_tuple(2.0, 1.0), std::make_tuple(3.0, 0.5)));

// Siegmund's Brownian approximation is good for small k (the drift per sample is small beside the
// noise): within 4 standard errors + 8 % of the simulation for k <= 1 and h >= 2.
class SiegmundSimulationTest : public testing::TestWithParam<std::tuple<double, double>> {};

TEST_P(SiegmundSimulationTest, SiegmundArlMatchesBruteForceForSmallReferenceValue) {
  const auto [k, h] = GetParam();
  const Simulated sim = SimulateArl(k, h, /*two_sided=*/false, 10'000, /*seed=*/7);
  EXPECT_NEAR(SiegmundArl(k, h), sim.mean, 4.0 * sim.standard_error + 0.08 * sim.mean)
      << "k=" << k << " h=" << h << " simulated " << sim.mean << " +- " << sim.standard_error;
}

INSTANTIATE_TEST_SUITE_P(SmallK, SiegmundSimulationTest,
                         testing::Values(std::make_tuple(0.25, 6.0), std::make_tuple(0.5, 3.0),
                                         std::make_tuple(0.5, 4.0), std::make_tuple(1.0, 2.0),
                                         std::make_tuple(1.0, 3.0)));

// Over the grid k in {0.25, 0.5, 1}, h in {2 .. 8}: Siegmund and the chain within 8 %.
class SiegmundVersusMarkovTest : public testing::TestWithParam<std::tuple<double, double>> {};

TEST_P(SiegmundVersusMarkovTest, AgreeWithinEightPercentForSmallK) {
  const auto [k, h] = GetParam();
  const double markov = MarkovChainArl(k, h);
  EXPECT_NEAR(SiegmundArl(k, h) / markov, 1.0, 0.08) << "k=" << k << " h=" << h;
}

INSTANTIATE_TEST_SUITE_P(Grid, SiegmundVersusMarkovTest,
                         testing::Combine(testing::Values(0.25, 0.5, 1.0), testing::Values(2.0, 3.0, 4.0, 6.0, 8.0)));

TEST(MarkovChainArlTest, ConvergesAsTheNumberOfStatesGrows) {
  for (double k : {0.5, 1.0, 3.0}) {
    const double fine = MarkovChainArl(k, 3.0, 1600);
    EXPECT_NEAR(MarkovChainArl(k, 3.0, 200) / fine, 1.0, 1e-3) << "k=" << k;
    EXPECT_NEAR(MarkovChainArl(k, 3.0, 800) / fine, 1.0, 1e-4) << "k=" << k;
  }
}

TEST(MarkovChainArlTest, ZeroDecisionIntervalIsOneOverTheTailProbability) {
  // h = 0: alarm on the first z > k, a geometric run length with mean 1 / P(z > k).
  EXPECT_DOUBLE_EQ(MarkovChainArl(1.0, 0.0), 1.0 / (0.5 * std::erfc(1.0 / std::sqrt(2.0))));
}

TEST(SiegmundArlTest, ZeroDriftIsBSquared) {
  EXPECT_DOUBLE_EQ(SiegmundArl(0.0, 2.0), 3.166 * 3.166);
  // k = 0.5, h = 4: (exp(2 * 0.5 * 5.166) - 2 * 0.5 * 5.166 - 1) / (2 * 0.25), by hand.
  EXPECT_NEAR(SiegmundArl(0.5, 4.0), (std::exp(5.166) - 5.166 - 1.0) / 0.5, 1e-9);
}

TEST(SiegmundArlTest, InvalidInputIsNaN) {
  EXPECT_TRUE(std::isnan(SiegmundArl(-1.0, 2.0)));
  EXPECT_TRUE(std::isnan(MarkovChainArl(1.0, -2.0)));
  EXPECT_TRUE(std::isnan(MarkovChainArl(1.0, 2.0, 1)));
  EXPECT_TRUE(std::isnan(PredictedFalseAlarmsPerHour(0.0, 3.0, 1000.0)));
}

TEST(FalseAlarmsPerHourTest, IsSamplesPerHourOverTwoSidedArl) {
  // ARL2 = ARL1 / 2 when the sides are symmetric.
  EXPECT_DOUBLE_EQ(TwoSidedArl(1000.0, 1000.0), 500.0);
  EXPECT_DOUBLE_EQ(FalseAlarmsPerHour(3.6e6, 1000.0), 1.0);
  const double arl = CusumArl(3.0, 6.0 / 3.0);
  EXPECT_DOUBLE_EQ(PredictedFalseAlarmsPerHour(2.0 / 3.0, 3.0, 1000.0), 3600.0 * 1000.0 * 2.0 / arl);
}

TEST(FalseAlarmsPerHourTest, VarianceRatioScalesReferenceAndInterval) {
  // v = 4: k and h are halved.
  const double arl = CusumArl(1.5, 3.0);
  EXPECT_DOUBLE_EQ(PredictedFalseAlarmsPerHour(2.0, 3.0, 500.0, 4.0), 3600.0 * 500.0 * 2.0 / arl);
}

// The inverse: the returned lambda meets the target and a slightly smaller one does not.
class LambdaForFalseAlarmRateTest : public testing::TestWithParam<std::tuple<double, double, double>> {};

TEST_P(LambdaForFalseAlarmRateTest, RoundTripsThroughThePrediction) {
  const auto [target, t_det, ratio] = GetParam();
  const absl::StatusOr<double> lambda = LambdaForFalseAlarmRate(target, 1000.0, t_det, ratio);
  ASSERT_TRUE(lambda.ok()) << lambda.status();
  EXPECT_LE(PredictedFalseAlarmsPerHour(*lambda, t_det, 1000.0, ratio), target);
  if (*lambda > kMinLambda) {
    EXPECT_GT(PredictedFalseAlarmsPerHour(*lambda * (1.0 - 1e-5), t_det, 1000.0, ratio), target);
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, LambdaForFalseAlarmRateTest,
                         testing::Combine(testing::Values(0.1, 1.0, 10.0), testing::Values(0.5, 1.0, 2.0, 3.0),
                                          testing::Values(1.0, 3.0)));

TEST(LambdaForFalseAlarmRateTest, ReturnsTheLowerBoundWhenEveryLambdaMeetsTheTarget) {
  // t_det = 6: P(z > 6) ~ 1e-9 per sample, 0.007 alarms per hour at 1 kHz even at lambda -> 0.
  EXPECT_EQ(*LambdaForFalseAlarmRate(1.0, 1000.0, 6.0), kMinLambda);
}

TEST(LambdaForFalseAlarmRateTest, ErrorsNameTheField) {
  EXPECT_EQ(LambdaForFalseAlarmRate(0.0, 1000.0, 3.0).status(),
            absl::InvalidArgumentError("target_false_alarms_per_hour: must be > 0 and finite, got 0"));
  EXPECT_EQ(LambdaForFalseAlarmRate(1.0, -5.0, 3.0).status(),
            absl::InvalidArgumentError("sample_rate_hz: must be > 0 and finite, got -5"));
  EXPECT_EQ(LambdaForFalseAlarmRate(1.0, 1000.0, NAN).status(),
            absl::InvalidArgumentError("t_det: must be > 0 and finite, got nan"));
  EXPECT_EQ(LambdaForFalseAlarmRate(1.0, 1000.0, 3.0, 0.0).status(),
            absl::InvalidArgumentError("variance_ratio: must be > 0 and finite, got 0"));
  const absl::Status unreachable = LambdaForFalseAlarmRate(1e-6, 1e6, 0.001).status();
  EXPECT_EQ(unreachable.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StartsWith(unreachable.message(), "target_false_alarms_per_hour: 1e-06 per hour")) << unreachable;
}

// AR(1) x(t) = phi x(t-1) + e(t): rho_j = phi^j, so v = 1 + 2 phi / (1 - phi) = (1 + phi) / (1 - phi).
class LongRunVarianceTest : public testing::TestWithParam<std::tuple<double, uint64_t>> {};

TEST_P(LongRunVarianceTest, RatioOfAr1IsOnePlusPhiOverOneMinusPhi) {
  const auto [phi, seed] = GetParam();
  Gaussian noise(seed);
  std::vector<double> x(200'000);
  double state = 0.0;
  for (int i = 0; i < 1000; ++i) state = phi * state + noise.Next();  // burn-in to stationarity
  for (double& v : x) v = state = phi * state + noise.Next();
  const double expected = (1.0 + phi) / (1.0 - phi);
  // Bartlett's bias (~ 2 phi / ((1 - phi)^2 (L + 1))) and sampling error are a few % here.
  EXPECT_NEAR(LongRunVarianceRatio(x) / expected, 1.0, 0.1) << "phi=" << phi << " L=" << BartlettBandwidth(x);
}

INSTANTIATE_TEST_SUITE_P(PhiAndSeeds, LongRunVarianceTest,
                         testing::Combine(testing::Values(-0.5, 0.0, 0.3, 0.5, 0.8), testing::Values(1u, 2u)));

TEST(LongRunVarianceTest, ShortOrConstantSeriesGiveOne) {
  EXPECT_EQ(LongRunVarianceRatio(std::vector<double>(10, 1.0)), 1.0);
  EXPECT_EQ(LongRunVarianceRatio(std::vector<double>(1000, 2.5)), 1.0);
  EXPECT_EQ(LongRunVarianceRatio(std::vector<double>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}, 0), 1.0);
}

TEST(LongRunVarianceTest, SkipsNonFiniteValues) {
  Gaussian noise(5);
  std::vector<double> x(5000);
  for (double& v : x) v = noise.Next();
  std::vector<double> with_gaps = x;
  with_gaps.insert(with_gaps.begin() + 100, NAN);
  with_gaps.insert(with_gaps.begin() + 2000, INFINITY);
  EXPECT_DOUBLE_EQ(LongRunVarianceRatio(with_gaps), LongRunVarianceRatio(x));
}

TEST(LongRunVarianceTest, ExplicitBandwidthIsTheBartlettSum) {
  // x = 1, -1, 1, -1, ... (n = 16): mean 0, gamma_0 = 1, gamma_1 = -15/16; L = 1: weight 1/2.
  std::vector<double> x(16);
  for (int i = 0; i < 16; ++i) x[i] = i % 2 == 0 ? 1.0 : -1.0;
  EXPECT_DOUBLE_EQ(LongRunVarianceRatio(x, 1), std::max(1.0 + 2.0 * 0.5 * (-15.0 / 16.0), kMinVarianceRatio));
}

}  // namespace
}  // namespace hotfire
