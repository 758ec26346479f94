#include "hotfire/window_stats.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <ostream>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire {
namespace {

// Deterministic test signal: splitmix64 for uniform bits, Box-Muller for normal noise.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() {  // in (0, 1]
    return (static_cast<double>(Next() >> 11) + 1.0) * (1.0 / 9007199254740992.0);
  }
  double Normal() {
    const double u1 = Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_;
};

// A bench-like signal: 6e6 Pa with 50 Pa of noise and sudden +/-2e4 Pa steps every 2000-4999
// samples.
class StepSignal {
 public:
  explicit StepSignal(uint64_t seed) : rng_(seed) { next_step_ = 2000 + rng_.Next() % 3000; }
  double Next() {
    if (index_++ == next_step_) {
      offset_ += (rng_.Next() & 1) ? 2e4 : -2e4;
      next_step_ = index_ + 2000 + static_cast<int64_t>(rng_.Next() % 3000);
    }
    return 6e6 + offset_ + 50.0 * rng_.Normal();
  }

 private:
  SplitMix64 rng_;
  int64_t index_ = 0;
  int64_t next_step_ = 0;
  double offset_ = 0.0;
};

// Keeps the last `window` values so that the naive reference can look at them.
class History {
 public:
  explicit History(int64_t window) : values_(static_cast<size_t>(window)) {}
  void Push(double x) {
    values_[static_cast<size_t>(pushed_ % static_cast<int64_t>(values_.size()))] = x;
    ++pushed_;
  }
  std::vector<double> Window() const {
    const int64_t w = static_cast<int64_t>(values_.size());
    const int64_t n = pushed_ < w ? pushed_ : w;
    std::vector<double> out;
    out.reserve(static_cast<size_t>(n));
    for (int64_t i = pushed_ - n; i < pushed_; ++i) out.push_back(values_[static_cast<size_t>(i % w)]);
    return out;
  }

 private:
  std::vector<double> values_;
  int64_t pushed_ = 0;
};

struct NaiveMoments {
  long double mean;
  long double variance;
};

// Two-pass mean and population variance in long double: the independent reference.
NaiveMoments Naive(const std::vector<double>& window) {
  long double sum = 0.0L;
  for (double x : window) sum += x;
  const long double mean = sum / static_cast<long double>(window.size());
  long double sq = 0.0L;
  for (double x : window) sq += (x - mean) * (x - mean);
  return {mean, sq / static_cast<long double>(window.size())};
}

double NaiveMaxAbs(const std::vector<double>& window) {
  double m = 0.0;
  for (double x : window) m = std::fabs(x) > m ? std::fabs(x) : m;
  return m;
}

TEST(RollingMeanVarianceTest, CreateRejectsWindowBelowOne) {
  for (int64_t window : {0, -1, -100}) {
    absl::StatusOr<RollingMeanVariance> stats = RollingMeanVariance::Create(window);
    ASSERT_FALSE(stats.ok());
    EXPECT_EQ(stats.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(stats.status().message(), absl::StrCat("window: must be >= 1, got ", window));
  }
}

TEST(RollingMeanVarianceTest, EmptyWindowIsNaNAndCountsUpToWindow) {
  RollingMeanVariance stats = *RollingMeanVariance::Create(3);
  EXPECT_TRUE(std::isnan(stats.Mean()));
  EXPECT_TRUE(std::isnan(stats.Variance()));
  EXPECT_EQ(stats.count(), 0);
  EXPECT_EQ(stats.window(), 3);
  stats.Push(1.0);
  stats.Push(2.0);
  EXPECT_EQ(stats.count(), 2);
  EXPECT_FALSE(stats.full());
  EXPECT_DOUBLE_EQ(stats.Mean(), 1.5);
  EXPECT_DOUBLE_EQ(stats.Variance(), 0.25);
  stats.Push(6.0);
  EXPECT_TRUE(stats.full());
  EXPECT_DOUBLE_EQ(stats.Mean(), 3.0);
  EXPECT_DOUBLE_EQ(stats.Variance(), 14.0 / 3.0);  // deviations -2, -1, 3
  stats.Push(-2.0);                                // window {2, 6, -2}
  EXPECT_EQ(stats.count(), 3);
  EXPECT_DOUBLE_EQ(stats.Mean(), 2.0);
  EXPECT_DOUBLE_EQ(stats.Variance(), 32.0 / 3.0);  // deviations 0, 4, -4
  stats.Clear();
  EXPECT_EQ(stats.count(), 0);
  EXPECT_TRUE(std::isnan(stats.Mean()));
  stats.Push(5.0);
  EXPECT_EQ(stats.Mean(), 5.0);
  EXPECT_EQ(stats.Variance(), 0.0);
}

TEST(RollingMeanVarianceTest, ConstantWindowHasExactlyZeroVarianceAndExactMean) {
  RollingMeanVariance stats = *RollingMeanVariance::Create(7);
  // Non-constant history first, so the running sums are not trivially zero.
  for (double x : {1.0, 1e6, -3.5, 42.0, 0.3}) stats.Push(x);
  for (int i = 0; i < 50; ++i) {
    stats.Push(0.1);  // 0.1 is not a sum of powers of two: 7 * 0.1 / 7 is not exact
    if (i >= 6) {
      EXPECT_EQ(stats.Variance(), 0.0) << i;
      EXPECT_EQ(stats.Mean(), 0.1) << i;
    } else {
      EXPECT_GT(stats.Variance(), 0.0) << i;
    }
  }
}

TEST(RollingMeanVarianceTest, WindowOfOneIsTheLastValue) {
  RollingMeanVariance stats = *RollingMeanVariance::Create(1);
  for (double x : {3.0, -7.25, 6e6 + 0.125}) {
    stats.Push(x);
    EXPECT_EQ(stats.Mean(), x);
    EXPECT_EQ(stats.Variance(), 0.0);
  }
}

// A quantised signal (3 levels held for random runs): flat windows must read exactly 0 with the
// level as mean, the others must match the naive reference.
class RollingMeanVarianceQuantisedTest : public ::testing::TestWithParam<std::tuple<int64_t, uint64_t>> {};

TEST_P(RollingMeanVarianceQuantisedTest, FlatWindowsReadExactlyZero) {
  const auto [window, seed] = GetParam();
  const double levels[3] = {6e6 - 0.3, 6e6 + 0.1, 6e6 + 0.7};
  SplitMix64 rng(seed);
  RollingMeanVariance stats = *RollingMeanVariance::Create(window);
  History history(window);
  double level = levels[0];
  int64_t run_left = 0;
  int64_t flat_windows = 0;
  for (int64_t i = 0; i < 20000; ++i) {
    if (run_left-- <= 0) {
      level = levels[rng.Next() % 3];
      run_left = static_cast<int64_t>(rng.Next() % static_cast<uint64_t>(3 * window));
    }
    stats.Push(level);
    history.Push(level);
    const std::vector<double> w = history.Window();
    bool flat = true;
    for (double x : w) flat = flat && x == w.back();
    if (flat) {
      ++flat_windows;
      ASSERT_EQ(stats.Variance(), 0.0) << i;
      ASSERT_EQ(stats.Mean(), w.back()) << i;
    } else {
      const NaiveMoments naive = Naive(w);
      const double v = static_cast<double>(naive.variance);
      ASSERT_NEAR(stats.Variance(), v, 1e-9 * v + 1e-6) << i;
      ASSERT_GT(stats.Variance(), 0.0) << i;
    }
  }
  EXPECT_GT(flat_windows, 1000);  // the test exercised flat windows
}

INSTANTIATE_TEST_SUITE_P(WindowsAndSeeds, RollingMeanVarianceQuantisedTest,
                         ::testing::Combine(::testing::Values(2, 10, 64),
                                            ::testing::Values(1u, 2u)));

struct LongRunCase {
  int64_t window;
  int64_t samples;
  int64_t check_every;  // naive comparisons at every check_every-th index (and the first ones)
  uint64_t seed;
};

void PrintTo(const LongRunCase& c, std::ostream* os) {
  *os << "window=" << c.window << " samples=" << c.samples << " seed=" << c.seed;
}

class RollingMeanVarianceLongRunTest : public ::testing::TestWithParam<LongRunCase> {};

// The O(1) structure runs over every sample; the naive two-pass reference in long double is
// evaluated at a sparse subset of indices. Tolerances:
// - mean: the result is shift + sum/n; that final addition rounds to half an ulp of 6e6
//   (4.7e-10) and the compensated sum adds ~1e-16 of the largest |x - shift| (< 1e5): 1e-9
//   absolute covers both; 1e-15 relative covers other magnitudes.
// - variance: E[d^2] - E[d]^2 with d = x - shift loses about eps * D^2 where D is the distance of
//   the shift from the window's mean, up to a few 2e4 steps between re-bases: 2.2e-16 * (6e4)^2
//   = 8e-7, hence 1e-6 absolute; 1e-9 relative allows for windows with large variance.
// Measured: the worst error is below 1/20 of these tolerances; with the re-base disabled every
// case fails (the shift stays 6e6 away), and without the compensation the margin drops to ~2x.
TEST_P(RollingMeanVarianceLongRunTest, MatchesTwoPassLongDoubleReference) {
  const LongRunCase c = GetParam();
  StepSignal signal(c.seed);
  RollingMeanVariance stats = *RollingMeanVariance::Create(c.window);
  History history(c.window);
  double worst_mean_ratio = 0.0;  // error / tolerance, for the record
  double worst_variance_ratio = 0.0;
  int64_t checks = 0;
  for (int64_t i = 0; i < c.samples; ++i) {
    const double x = signal.Next();
    stats.Push(x);
    history.Push(x);
    if (!(i < 3 || i % c.check_every == 0 || i == c.samples - 1)) continue;
    ++checks;
    const NaiveMoments naive = Naive(history.Window());
    const double mean = static_cast<double>(naive.mean);
    const double variance = static_cast<double>(naive.variance);
    const double mean_error = std::fabs(stats.Mean() - mean);
    const double variance_error = std::fabs(stats.Variance() - variance);
    const double mean_tolerance = 1e-15 * std::fabs(mean) + 1e-9;
    const double variance_tolerance = 1e-9 * variance + 1e-6;
    worst_mean_ratio = std::fmax(worst_mean_ratio, mean_error / mean_tolerance);
    worst_variance_ratio = std::fmax(worst_variance_ratio, variance_error / variance_tolerance);
    ASSERT_LE(mean_error, mean_tolerance) << "index " << i;
    ASSERT_LE(variance_error, variance_tolerance) << "index " << i << " variance " << variance;
    ASSERT_EQ(stats.count(), i + 1 < c.window ? i + 1 : c.window);
  }
  EXPECT_GT(checks, 100);
  RecordProperty("worst_mean_error_over_tolerance", absl::StrCat(worst_mean_ratio));
  RecordProperty("worst_variance_error_over_tolerance", absl::StrCat(worst_variance_ratio));
}

INSTANTIATE_TEST_SUITE_P(
    Windows, RollingMeanVarianceLongRunTest,
    ::testing::Values(LongRunCase{2, 2'000'000, 1, 11}, LongRunCase{10, 2'000'000, 7, 12},
                      LongRunCase{500, 10'000'000, 997, 13}, LongRunCase{500, 1'000'000, 101, 14},
                      LongRunCase{10000, 2'000'000, 9973, 15}),
    [](const ::testing::TestParamInfo<LongRunCase>& info) {
      return absl::StrCat("window", info.param.window, "_samples", info.param.samples, "_seed",
                          info.param.seed);
    });

// The re-base sums the ring in four lanes (slots 4j, 4j + 1 and 4j + 2, 4j + 3, the last
// window % 4 slots in the first lane). Right after each re-base, for every remainder of the window
// by 4 and on both sides of kMinRebasePeriod, the mean and the variance read the naive two-pass
// values (a slot dropped or counted twice would be off by about 50 / window), and RollingMean's
// mean is RollingMeanVariance's bit for bit (both sum the deviations in the same lanes).
class RollingMeanRebaseLanesTest : public ::testing::TestWithParam<int64_t> {};

TEST_P(RollingMeanRebaseLanesTest, MomentsRightAfterEachRebaseMatchTheNaiveReference) {
  const int64_t window = GetParam();
  StepSignal signal(static_cast<uint64_t>(window));
  RollingMeanVariance stats = *RollingMeanVariance::Create(window);
  RollingMean mean_only = *RollingMean::Create(window);
  History history(window);
  const int64_t period = stats.rebase_period();
  int64_t rebases = 0;
  for (int64_t i = 1; i <= 5 * period; ++i) {
    const double x = signal.Next();
    stats.Push(x);
    mean_only.Push(x);
    history.Push(x);
    if (i % period != 0) continue;  // the push that just re-based
    ++rebases;
    const NaiveMoments naive = Naive(history.Window());
    const double mean = static_cast<double>(naive.mean);
    const double variance = static_cast<double>(naive.variance);
    EXPECT_NEAR(stats.Mean(), mean, 1e-15 * std::fabs(mean) + 1e-9) << "push " << i;
    EXPECT_NEAR(stats.Variance(), variance, 1e-9 * variance + 1e-6) << "push " << i;
    EXPECT_EQ(std::bit_cast<uint64_t>(mean_only.Mean()), std::bit_cast<uint64_t>(stats.Mean())) << "push " << i;
  }
  EXPECT_EQ(rebases, 5);
}

INSTANTIATE_TEST_SUITE_P(EveryLaneRemainder, RollingMeanRebaseLanesTest,
                         ::testing::Values<int64_t>(1, 2, 3, 4, 5, 6, 7, 9, 63, 65, 66, 67, 1001));

TEST(RollingMaxAbsTest, CreateRejectsWindowBelowOne) {
  absl::StatusOr<RollingMaxAbs> stats = RollingMaxAbs::Create(0);
  ASSERT_FALSE(stats.ok());
  EXPECT_EQ(stats.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(stats.status().message(), "window: must be >= 1, got 0");
}

TEST(RollingMaxAbsTest, TracksMaxAbsOfLastValuesByHand) {
  RollingMaxAbs stats = *RollingMaxAbs::Create(3);
  EXPECT_TRUE(std::isnan(stats.MaxAbs()));
  EXPECT_EQ(stats.count(), 0);
  const double values[] = {1.0, -5.0, 2.0, 1.0, 0.5, -0.25, 7.0, 7.0, -7.0, 0.0, 0.0, 0.0};
  const double expected[] = {1.0, 5.0, 5.0, 5.0, 2.0, 1.0, 7.0, 7.0, 7.0, 7.0, 7.0, 0.0};
  for (int i = 0; i < 12; ++i) {
    stats.Push(values[i]);
    EXPECT_EQ(stats.MaxAbs(), expected[i]) << i;
    EXPECT_EQ(stats.count(), i + 1 < 3 ? i + 1 : 3);
    EXPECT_EQ(stats.full(), i >= 2);
  }
  stats.Clear();
  EXPECT_TRUE(std::isnan(stats.MaxAbs()));
  stats.Push(-2.0);
  EXPECT_EQ(stats.MaxAbs(), 2.0);
}

TEST(RollingMaxAbsTest, DecreasingSequenceFillsTheRingAndWraps) {
  // Strictly decreasing |x| keeps every value in the deque: the ring runs at capacity.
  RollingMaxAbs stats = *RollingMaxAbs::Create(4);
  for (int i = 0; i < 40; ++i) {
    stats.Push(static_cast<double>(100 - i));
    const int oldest = i < 3 ? 0 : i - 3;
    EXPECT_EQ(stats.MaxAbs(), static_cast<double>(100 - oldest)) << i;
  }
}

class RollingMaxAbsNaiveTest : public ::testing::TestWithParam<std::tuple<int64_t, uint64_t>> {};

TEST_P(RollingMaxAbsNaiveTest, MatchesNaiveMax) {
  const auto [window, seed] = GetParam();
  SplitMix64 rng(seed);
  RollingMaxAbs stats = *RollingMaxAbs::Create(window);
  History history(window);
  const int64_t check_every = window > 100 ? 37 : 1;
  for (int64_t i = 0; i < 200000; ++i) {
    // Residual-like values with occasional large spikes and runs of slowly decaying values.
    double x = 50.0 * rng.Normal();
    if (rng.Next() % 500 == 0) x *= 100.0;
    if ((i / 1000) % 3 == 2) x = 1000.0 - static_cast<double>(i % 1000);
    stats.Push(x);
    history.Push(x);
    if (i % check_every == 0) {
      ASSERT_EQ(stats.MaxAbs(), NaiveMaxAbs(history.Window())) << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(WindowsAndSeeds, RollingMaxAbsNaiveTest,
                         ::testing::Combine(::testing::Values(1, 2, 10, 500),
                                            ::testing::Values(21u, 22u)));

}  // namespace
}  // namespace hotfire
