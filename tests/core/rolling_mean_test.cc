// RollingMean (window_stats.h): the mean-only window a residual's reference uses, and the
// branch-free correction term of the compensated sums behind both rolling means.
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "hotfire/window_stats.h"

namespace hotfire {
namespace {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)

 private:
  uint64_t state_;
};

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

// Values that stress the compensated sums: bench-like offsets with noise, exact zeros of both
// signs, magnitudes over 200 binary orders, repeated values (flat windows).
double Adversarial(SplitMix64& rng, int64_t i) {
  switch ((i / 1000) % 5) {
    case 0: return 6e6 + 50.0 * (rng.Uniform() - 0.5);
    case 1: return rng.Next() % 4 == 0 ? ((rng.Next() & 1) ? 0.0 : -0.0) : rng.Uniform() - 0.5;
    case 2: return std::ldexp(rng.Uniform() - 0.5, static_cast<int>(rng.Next() % 200) - 100);
    case 3: return static_cast<double>(rng.Next() % 3) * 0.1;
    default: return (rng.Next() & 1) ? 1e15 : 1.0 + rng.Uniform();
  }
}

TEST(RollingMeanTest, CreateRejectsWindowBelowOne) {
  for (int64_t window : {0, -1, -100}) {
    absl::StatusOr<RollingMean> mean = RollingMean::Create(window);
    ASSERT_FALSE(mean.ok());
    EXPECT_EQ(mean.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(mean.status().message(), absl::StrCat("window: must be >= 1, got ", window));
  }
}

TEST(RollingMeanTest, MeanOfTheLastValuesByHand) {
  RollingMean mean = *RollingMean::Create(3);
  EXPECT_TRUE(std::isnan(mean.Mean()));
  mean.Push(1.0);
  mean.Push(2.0);
  EXPECT_FALSE(mean.full());
  EXPECT_EQ(mean.count(), 2);
  EXPECT_EQ(mean.Mean(), 1.5);
  mean.Push(6.0);
  EXPECT_TRUE(mean.full());
  EXPECT_EQ(mean.Mean(), 3.0);
  mean.Push(-2.0);  // {2, 6, -2}
  EXPECT_EQ(mean.Mean(), 2.0);
  mean.Clear();
  EXPECT_EQ(mean.count(), 0);
  EXPECT_TRUE(std::isnan(mean.Mean()));
}

// The mean never reads the sum of squares, so dropping it must not change a single bit.
class RollingMeanAgreesTest : public ::testing::TestWithParam<std::tuple<int64_t, uint64_t>> {};

TEST_P(RollingMeanAgreesTest, MeanIsBitIdenticalToRollingMeanVarianceMean) {
  const auto [window, seed] = GetParam();
  SplitMix64 rng(seed);
  RollingMean mean = *RollingMean::Create(window);
  RollingMeanVariance both = *RollingMeanVariance::Create(window);
  for (int64_t i = 0; i < 20000; ++i) {
    const double x = Adversarial(rng, i);
    mean.Push(x);
    both.Push(x);
    if (i == 12345) {
      mean.Clear();
      both.Clear();
    }
    ASSERT_EQ(mean.count(), both.count()) << i;
    ASSERT_EQ(Bits(mean.Mean()), Bits(both.Mean())) << i << ": " << mean.Mean() << " vs " << both.Mean();
  }
}

INSTANTIATE_TEST_SUITE_P(WindowsAndSeeds, RollingMeanAgreesTest,
                         ::testing::Combine(::testing::Values<int64_t>(1, 2, 7, 64, 1000),
                                            ::testing::Values<uint64_t>(1, 2, 3)));

// Neumaier's correction as first written: a branch on which operand is larger.
double NeumaierCorrection(double sum, double x) {
  const double t = sum + x;
  return std::fabs(sum) >= std::fabs(x) ? (sum - t) + x : (x - t) + sum;
}

class CompensatedSumTest : public ::testing::TestWithParam<uint64_t> {};

// CompensatedSum::Add uses Knuth's TwoSum, which yields the exact rounding error like Neumaier's
// branch does, hence the same double, +0 included when the addition is exact.
TEST_P(CompensatedSumTest, TwoSumCorrectionIsNeumaiersBitForBit) {
  SplitMix64 rng(GetParam());
  window_stats_internal::CompensatedSum sum;
  double reference_sum = 0.0;
  double reference_compensation = 0.0;
  int64_t exact_additions = 0;
  for (int64_t i = 0; i < 50000; ++i) {
    double x = Adversarial(rng, i);
    if (rng.Next() % 3 == 0) x = -x;
    if (rng.Next() % 50 == 0) x = -reference_sum;  // cancels exactly
    const double correction = NeumaierCorrection(reference_sum, x);
    exact_additions += correction == 0.0;
    reference_compensation += correction;
    reference_sum += x;
    sum.Add(x);
    ASSERT_EQ(Bits(sum.sum), Bits(reference_sum)) << i;
    ASSERT_EQ(Bits(sum.compensation), Bits(reference_compensation)) << i;
  }
  EXPECT_GT(exact_additions, 1000);  // the +0 case was exercised
}

TEST(CompensatedSumTest, SignedZerosGiveAPositiveZeroCorrection) {
  for (double a : {0.0, -0.0, 1.0, -3.5}) {
    for (double b : {0.0, -0.0}) {
      window_stats_internal::CompensatedSum sum;
      sum.sum = a;
      sum.Add(b);
      EXPECT_EQ(Bits(sum.compensation), Bits(0.0)) << a << " + " << b;
      EXPECT_EQ(Bits(sum.compensation), Bits(NeumaierCorrection(a, b))) << a << " + " << b;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, CompensatedSumTest, ::testing::Values<uint64_t>(1, 7, 42, 1234));

}  // namespace
}  // namespace hotfire
