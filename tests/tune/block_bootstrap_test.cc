#include "hotfire/tune/block_bootstrap.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"
#include "tune/synthetic.h"

namespace hotfire::tune {
namespace {

double Lag1Autocorrelation(const std::vector<double>& x) {
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= x.size();
  double c0 = 0.0, c1 = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    c0 += (x[i] - mean) * (x[i] - mean);
    if (i > 0) c1 += (x[i] - mean) * (x[i - 1] - mean);
  }
  return c1 / c0;
}

class BlockBootstrapTest : public testing::TestWithParam<std::tuple<double, uint64_t>> {};

// Within a block the lag-1 pairs are the original's; one pair in `block` straddles a join and is
// uncorrelated, so the resample's lag-1 autocorrelation is about phi (1 - 1 / block).
TEST_P(BlockBootstrapTest, PreservesLagOneAutocorrelationOfAr1) {
  const auto [phi, seed] = GetParam();
  const Recording r = testing_support::NoiseRecording(100'000, phi, seed);
  const std::vector<double>& x = r.columns[0];
  std::mt19937_64 rng(seed + 100);
  std::vector<double> resample;
  MovingBlockResample(x, 500, rng, &resample);
  ASSERT_EQ(resample.size(), x.size());
  EXPECT_NEAR(Lag1Autocorrelation(resample), phi * (1.0 - 1.0 / 500), 0.02) << "original " << Lag1Autocorrelation(x);
}

INSTANTIATE_TEST_SUITE_P(PhiAndSeeds, BlockBootstrapTest,
                         testing::Combine(testing::Values(0.0, 0.5, 0.9), testing::Values(1u, 2u, 3u)));

TEST(BlockBootstrapTest, ResampleIsMadeOfConsecutiveRunsOfTheOriginal) {
  std::vector<double> x(1000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>(i);
  std::mt19937_64 rng(7);
  std::vector<double> resample;
  MovingBlockResample(x, 10, rng, &resample);
  ASSERT_EQ(resample.size(), 1000u);
  for (size_t i = 0; i < resample.size(); i += 10) {
    for (size_t j = 1; j < 10; ++j) EXPECT_EQ(resample[i + j], resample[i] + j) << "block at " << i;
  }
}

TEST(BlockBootstrapTest, BlockLongerThanTheSeriesCopiesIt) {
  const std::vector<double> x = {1, 2, 3};
  std::mt19937_64 rng(1);
  std::vector<double> resample;
  MovingBlockResample(x, 10, rng, &resample);
  EXPECT_EQ(resample, x);
}

}  // namespace
}  // namespace hotfire::tune

namespace hotfire::tune {
namespace {

// White noise whose std grows from 1 to 3 over the series: the plain block bootstrap scatters
// wide blocks among narrow ones; the locally scaled one keeps the spread of each stretch.
TEST(LocallyScaledResampleTest, KeepsTheSlowChangeOfSpread) {
  testing_support::Gaussian g(3);
  const int64_t n = 200'000;
  std::vector<double> x(n);
  for (int64_t i = 0; i < n; ++i) x[i] = (1.0 + 2.0 * static_cast<double>(i) / n) * g.Next();
  const LocalScale scale = LocalMeanStd(x, 5000);
  std::mt19937_64 rng(4);
  std::vector<double> resample;
  LocallyScaledResample(x, scale, 500, rng, &resample);
  ASSERT_EQ(resample.size(), x.size());
  for (int64_t chunk = 0; chunk < 10; ++chunk) {
    double ss = 0.0;
    for (int64_t i = chunk * n / 10; i < (chunk + 1) * n / 10; ++i) ss += resample[i] * resample[i];
    const double expected = 1.0 + 2.0 * (chunk + 0.5) / 10.0;
    EXPECT_NEAR(std::sqrt(ss / (n / 10)), expected, 0.05 * expected) << "chunk " << chunk;
  }
}

TEST(LocalMeanStdTest, MatchesANaiveCentredWindow) {
  const std::vector<double> x = {1, 4, 2, 8, 5, 7, 3, 3, 9, 0};
  const LocalScale scale = LocalMeanStd(x, 5);  // half-width 2
  for (int i = 0; i < 10; ++i) {
    const int lo = std::max(0, i - 2), hi = std::min(10, i + 3);
    double m = 0.0, ss = 0.0;
    for (int j = lo; j < hi; ++j) m += x[j];
    m /= hi - lo;
    for (int j = lo; j < hi; ++j) ss += (x[j] - m) * (x[j] - m);
    EXPECT_NEAR(scale.mean[i], m, 1e-12) << i;
    EXPECT_NEAR(scale.std[i], std::sqrt(ss / (hi - lo)), 1e-12) << i;
  }
}

}  // namespace
}  // namespace hotfire::tune
