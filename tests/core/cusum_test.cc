#include "hotfire/cusum.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/run_config.h"

namespace hotfire {
namespace {

Cusum MakeCusum(double lambda, bool restart = false) {
  CusumConfig config;
  config.lambda = lambda;
  config.restart_after_detection = restart;
  return *Cusum::Create(config);
}

struct Expected {
  double s1, s2;
  bool flag_s1, flag_s2;
};

void ExpectSequence(Cusum& cusum, const std::vector<double>& r, double delta,
                    const std::vector<Expected>& expected) {
  ASSERT_EQ(r.size(), expected.size());
  for (size_t i = 0; i < r.size(); ++i) {
    const CusumStep step = cusum.Step(r[i], delta);
    EXPECT_DOUBLE_EQ(step.s1, expected[i].s1) << "sample " << i;
    EXPECT_DOUBLE_EQ(step.s2, expected[i].s2) << "sample " << i;
    EXPECT_EQ(step.flag_s1, expected[i].flag_s1) << "sample " << i;
    EXPECT_EQ(step.flag_s2, expected[i].flag_s2) << "sample " << i;
  }
}

// delta = 1, lambda = 2: a flag needs S > 2.
//   r     0.5  2    2    2    -3   -3   0    0
//   S1    0    1    2    3    0    0    0    0
//   S2    0    0    0    0    2    4    3    2
//   flag  -    -    -    S1   -    S2   S2   -     (S = 2 is not > 2)
TEST(CusumTest, RaisesFlagWhenSumExceedsLambdaDelta) {
  Cusum cusum = MakeCusum(2.0);
  ExpectSequence(cusum, {0.5, 2, 2, 2, -3, -3, 0, 0}, 1.0,
                 {{0, 0, false, false},
                  {1, 0, false, false},
                  {2, 0, false, false},
                  {3, 0, true, false},
                  {0, 2, false, false},
                  {0, 4, false, true},
                  {0, 3, false, true},
                  {0, 2, false, false}});
  EXPECT_EQ(cusum.s1(), 0.0);
  EXPECT_EQ(cusum.s2(), 2.0);
}

// Same residuals with restart: the step reports the deciding sum, then that direction restarts.
//   t4: S1 = 3 flagged, stored 0; t5: S1 = max(0-3-1, 0) = 0, S2 = 2; t6: S2 = 4 flagged,
//   stored 0; t7: S2 = max(0-0-1, 0) = 0.
TEST(CusumTest, RestartAfterDetectionRestartsOnlyTheFlaggedSum) {
  Cusum cusum = MakeCusum(2.0, /*restart=*/true);
  ExpectSequence(cusum, {0.5, 2, 2, 2, -3, -3, 0, 0}, 1.0,
                 {{0, 0, false, false},
                  {1, 0, false, false},
                  {2, 0, false, false},
                  {3, 0, true, false},
                  {0, 2, false, false},
                  {0, 4, false, true},
                  {0, 0, false, false},
                  {0, 0, false, false}});
}

TEST(CusumTest, RestartLetsAPersistentFaultFlagPeriodically) {
  // r = 2, delta = 1, lambda = 2: S1 grows by 1 per sample; flagged at 3, restarted, flagged
  // again 3 samples later. Without restart it stays flagged from the 3rd sample on.
  Cusum page = MakeCusum(2.0, true);
  Cusum plain = MakeCusum(2.0, false);
  const bool page_flags[] = {false, false, true, false, false, true, false, false, true};
  for (int i = 0; i < 9; ++i) {
    const CusumStep p = page.Step(2.0, 1.0);
    const CusumStep q = plain.Step(2.0, 1.0);
    EXPECT_EQ(p.flag_s1, page_flags[i]) << i;
    EXPECT_DOUBLE_EQ(p.s1, static_cast<double>(i % 3 + 1)) << i;
    EXPECT_EQ(q.flag_s1, i >= 2) << i;
    EXPECT_DOUBLE_EQ(q.s1, static_cast<double>(i + 1)) << i;
    EXPECT_FALSE(p.flag_s2 || q.flag_s2);
  }
}

TEST(CusumTest, UsesEachSamplesDelta) {
  Cusum cusum = MakeCusum(1.0);
  // S1: 5-1 = 4 (> 1*1 flag); 4 + 5 - 4 = 5 (> 4 flag); 5 + 0 - 10 -> 0.
  CusumStep step = cusum.Step(5.0, 1.0);
  EXPECT_DOUBLE_EQ(step.s1, 4.0);
  EXPECT_TRUE(step.flag_s1);
  step = cusum.Step(5.0, 4.0);
  EXPECT_DOUBLE_EQ(step.s1, 5.0);
  EXPECT_TRUE(step.flag_s1);
  step = cusum.Step(0.0, 10.0);
  EXPECT_EQ(step.s1, 0.0);
  EXPECT_FALSE(step.flag_s1);
}

TEST(CusumTest, ResetZeroesBothSums) {
  Cusum cusum = MakeCusum(2.0);
  cusum.Step(5.0, 1.0);
  cusum.Step(-1.0, 0.5);
  EXPECT_GT(cusum.s1(), 0.0);
  cusum.Reset();
  EXPECT_EQ(cusum.s1(), 0.0);
  EXPECT_EQ(cusum.s2(), 0.0);
  const CusumStep step = cusum.Step(1.5, 1.0);
  EXPECT_DOUBLE_EQ(step.s1, 0.5);
}

TEST(CusumTest, NonFiniteInputLeavesSumsAndRaisesNoFlag) {
  Cusum cusum = MakeCusum(0.5);
  cusum.Step(3.0, 1.0);  // S1 = 2
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [r, delta] : std::vector<std::pair<double, double>>{
           {nan, 1.0}, {1.0, nan}, {inf, 1.0}, {-inf, 1.0}, {1.0, inf}}) {
    const CusumStep step = cusum.Step(r, delta);
    EXPECT_EQ(step.s1, 2.0);
    EXPECT_EQ(step.s2, 0.0);
    EXPECT_FALSE(step.flag_s1);
    EXPECT_FALSE(step.flag_s2);
  }
  EXPECT_EQ(cusum.s1(), 2.0);
}

TEST(CusumTest, CreateRejectsBadLambdaAndMergeGap) {
  for (double lambda : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity()}) {
    CusumConfig config;
    config.lambda = lambda;
    const absl::StatusOr<Cusum> cusum = Cusum::Create(config);
    ASSERT_FALSE(cusum.ok()) << lambda;
    EXPECT_EQ(cusum.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(cusum.status().message().substr(0, 8), "lambda: ") << cusum.status();
  }
  CusumConfig config;
  config.lambda = 0.0;
  EXPECT_EQ(Cusum::Create(config).status().message(), "lambda: must be > 0 and finite, got 0");
  config.lambda = 2.0;
  config.episode_merge_gap_ns = -1;
  const absl::StatusOr<Cusum> cusum = Cusum::Create(config);
  EXPECT_EQ(cusum.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(cusum.status().message(), "episode_merge_gap_ns: must be >= 0, got -1");
  EXPECT_TRUE(Cusum::Create(CusumConfig{}).ok());
}

// Closed form of Eq. (7) for a constant delta: S1(t) = max(0, max_k sum_{i=k..t} (r(i) - delta))
// and S2(t) = max(0, max_k sum_{i=k..t} (-r(i) - delta)), computed naively in O(t^2).
class CusumClosedFormTest : public ::testing::TestWithParam<std::tuple<uint64_t, double>> {};

TEST_P(CusumClosedFormTest, MatchesMaximumOfTrailingPartialSums) {
  const auto [seed, delta] = GetParam();
  uint64_t state = seed;
  auto uniform = [&state]() {  // splitmix64 in [-1, 1)
    uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) / 4503599627370496.0 - 1.0;
  };
  std::vector<double> r;
  double drift = 0.0;
  for (int i = 0; i < 400; ++i) {
    if (i % 50 == 0) drift = 1.5 * uniform();
    r.push_back(drift + uniform());
  }
  Cusum cusum = MakeCusum(3.0);
  int flags = 0;
  for (size_t t = 0; t < r.size(); ++t) {
    long double best_up = 0.0L, best_down = 0.0L, up = 0.0L, down = 0.0L;
    for (size_t k = t + 1; k-- > 0;) {
      up += r[k] - delta;
      down += -r[k] - delta;
      best_up = up > best_up ? up : best_up;
      best_down = down > best_down ? down : best_down;
    }
    const CusumStep step = cusum.Step(r[t], delta);
    ASSERT_NEAR(step.s1, static_cast<double>(best_up), 1e-9) << t;
    ASSERT_NEAR(step.s2, static_cast<double>(best_down), 1e-9) << t;
    const long double threshold = 3.0L * delta;
    if (std::fabs(static_cast<double>(best_up - threshold)) > 1e-9) {
      ASSERT_EQ(step.flag_s1, best_up > threshold) << t;
    }
    if (std::fabs(static_cast<double>(best_down - threshold)) > 1e-9) {
      ASSERT_EQ(step.flag_s2, best_down > threshold) << t;
    }
    flags += step.flag_s1 + step.flag_s2;
  }
  EXPECT_GT(flags, 0);  // the drifts are large enough for some decisions to be faults
}

INSTANTIATE_TEST_SUITE_P(SeedsAndDeltas, CusumClosedFormTest,
                         ::testing::Combine(::testing::Values(1u, 2u, 3u),
                                            ::testing::Values(0.25, 0.5, 1.0)));

}  // namespace
}  // namespace hotfire
