// RollingMaxAbs (window_stats.h) at the boundary between its two forms (a scanned ring up to
// kScanWindow, van Herk / Gil-Werman blocks above), its treatment of non-finite values, and
// the re-base period of the rolling means.
#include <cmath>
#include <cstdint>
#include <limits>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"
#include "hotfire/window_stats.h"

namespace hotfire {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The maximum of |x| over the last `window` values of `values` up to index i (naive, O(window)).
double NaiveMaxAbs(const std::vector<double>& values, int64_t i, int64_t window) {
  double m = 0.0;
  for (int64_t j = i; j >= 0 && j > i - window; --j) m = std::fabs(values[j]) > m ? std::fabs(values[j]) : m;
  return m;
}

class RollingMaxAbsFormsTest : public ::testing::TestWithParam<std::tuple<int64_t, uint64_t>> {};

// Windows on both sides of kScanWindow, with Clear in the middle: the maximum is exact, so it
// must equal the naive one at every push, also while the window fills.
TEST_P(RollingMaxAbsFormsTest, MatchesNaiveMaxAtEveryPush) {
  const auto [window, seed] = GetParam();
  uint64_t state = seed;
  auto uniform = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  RollingMaxAbs stats = *RollingMaxAbs::Create(window);
  std::vector<double> values;
  for (int64_t i = 0; i < 5000; ++i) {
    if (i == 2500) {
      stats.Clear();
      values.clear();
      EXPECT_TRUE(std::isnan(stats.MaxAbs()));
    }
    double x = 100.0 * (uniform() - 0.5);
    if (i % 97 == 0) x = -1e4;                        // spikes of both signs
    if ((i / 300) % 4 == 3) x = 500.0 - static_cast<double>(i % 300);  // a decreasing run
    if (i % 211 == 0) x = 0.0;
    stats.Push(x);
    values.push_back(x);
    const int64_t last = static_cast<int64_t>(values.size()) - 1;
    ASSERT_EQ(stats.MaxAbs(), NaiveMaxAbs(values, last, window)) << "push " << i;
    ASSERT_EQ(stats.count(), last + 1 < window ? last + 1 : window);
    ASSERT_EQ(stats.full(), last + 1 >= window);
  }
}

INSTANTIATE_TEST_SUITE_P(AroundTheScanLimit, RollingMaxAbsFormsTest,
                         ::testing::Combine(::testing::Values<int64_t>(1, 3, RollingMaxAbs::kScanWindow - 1,
                                                                       RollingMaxAbs::kScanWindow,
                                                                       RollingMaxAbs::kScanWindow + 1, 37),
                                            ::testing::Values<uint64_t>(5, 6)));

class RollingMaxAbsNonFiniteTest : public ::testing::TestWithParam<int64_t> {};

// A NaN counts as +inf while it is in the window, like an infinity; once both have left, the
// maximum is that of the finite values again.
TEST_P(RollingMaxAbsNonFiniteTest, NaNAndInfinityReadAsInfinityWhileInTheWindow) {
  const int64_t window = GetParam();
  RollingMaxAbs stats = *RollingMaxAbs::Create(window);
  for (int i = 0; i < 3 * window; ++i) stats.Push(i % 2 ? 1.0 : -2.0);
  stats.Push(-2.0);
  EXPECT_EQ(stats.MaxAbs(), 2.0);
  for (double bad : {kNaN, -kInf}) {
    stats.Push(bad);
    for (int64_t k = 0; k < window; ++k) {
      ASSERT_EQ(stats.MaxAbs(), kInf) << bad << " pushed " << k << " values ago";
      stats.Push(0.5);
    }
    EXPECT_EQ(stats.MaxAbs(), 0.5) << bad << " has left the window";
  }
}

INSTANTIATE_TEST_SUITE_P(BothForms, RollingMaxAbsNonFiniteTest,
                         ::testing::Values<int64_t>(1, 2, 10, RollingMaxAbs::kScanWindow + 1, 500));

// The re-base period is the window, or its smallest multiple reaching kMinRebasePeriod.
TEST(RollingMeanRebaseTest, PeriodIsTheSmallestMultipleOfTheWindowReachingTheMinimum) {
  constexpr int64_t kMin = RollingMeanVariance::kMinRebasePeriod;
  struct Case {
    int64_t window, period;
  };
  for (const Case c : {Case{1, kMin}, Case{2, kMin}, Case{10, 70}, Case{kMin - 1, 2 * (kMin - 1)}, Case{kMin, kMin},
                       Case{1000, 1000}}) {
    EXPECT_EQ(RollingMeanVariance::Create(c.window)->rebase_period(), c.period) << c.window;
    EXPECT_EQ(RollingMean::Create(c.window)->rebase_period(), c.period) << c.window;
  }
}

}  // namespace
}  // namespace hotfire
