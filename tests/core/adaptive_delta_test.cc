#include "hotfire/adaptive_delta.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/cusum.h"
#include "hotfire/run_config.h"

namespace hotfire {
namespace {

using ::testing::StartsWith;

const double kSqrt2 = std::sqrt(2.0);

DeltaConfig StdConfig(int64_t theta, double t_det, double alpha) {
  DeltaConfig config;
  config.method = DeltaMethod::kStandardDeviation;
  config.theta_samples = theta;
  config.t_det = t_det;
  config.alpha = alpha;
  return config;
}

// Runs the residuals through a fresh AdaptiveDelta; flags[i] is flag_up_on_previous_sample.
std::vector<DeltaStep> RunDelta(const DeltaConfig& config, const std::vector<double>& r,
                           const std::vector<bool>& flags = {}) {
  AdaptiveDelta delta = *AdaptiveDelta::Create(config);
  std::vector<DeltaStep> out;
  for (size_t i = 0; i < r.size(); ++i) out.push_back(delta.Step(r[i], i < flags.size() && flags[i]));
  return out;
}

void ExpectNotReady(const DeltaStep& step) {
  EXPECT_FALSE(step.ready);
  EXPECT_TRUE(std::isnan(step.delta));
  EXPECT_FALSE(step.calibrating);
  EXPECT_FALSE(step.at_floor);
}

// Residuals whose 3-windows have hand-computable population variances:
//   {0,0,3}: mean 1, deviations -1,-1,2 -> 6/3 = 2      {0,3,3}: mean 2 -> 2
//   {3,3,3}: 0                                           {3,3,9}: mean 5, -2,-2,4 -> 24/3 = 8
//   {3,9,9}: mean 7, -4,2,2 -> 8                         {9,9,9}: 0
const std::vector<double> kResiduals = {0, 0, 3, 3, 3, 9, 9, 9};

TEST(AdaptiveDeltaTest, StdMethodStartsAtFirstRawValueThenFilters) {
  // theta = 3, t_det = 2, alpha = 0.5: raw = 2*sqrt(var) = 2v2, 2v2, 0, 4v2, 4v2, 0.
  const std::vector<DeltaStep> steps = RunDelta(StdConfig(3, 2.0, 0.5), kResiduals);
  ExpectNotReady(steps[0]);
  ExpectNotReady(steps[1]);
  const double expected[] = {2 * kSqrt2, 2 * kSqrt2, kSqrt2, 2.5 * kSqrt2, 3.25 * kSqrt2,
                             1.625 * kSqrt2};
  for (int i = 0; i < 6; ++i) {
    const DeltaStep& step = steps[static_cast<size_t>(i + 2)];
    EXPECT_TRUE(step.ready) << i;
    EXPECT_NEAR(step.delta, expected[i], 1e-12) << i;
    EXPECT_FALSE(step.calibrating);
    EXPECT_FALSE(step.at_floor);
  }
}

TEST(AdaptiveDeltaTest, AlphaZeroIsTheRawEquation8) {
  const std::vector<DeltaStep> steps = RunDelta(StdConfig(3, 3.0, 0.0), kResiduals);
  const double expected[] = {3 * kSqrt2, 3 * kSqrt2, 0.0, 6 * kSqrt2, 6 * kSqrt2, 0.0};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(steps[static_cast<size_t>(i + 2)].delta, expected[i], 1e-12) << i;
  }
}

TEST(AdaptiveDeltaTest, MaxMethodUsesLargestAbsoluteResidualOfTheWindow) {
  DeltaConfig config = StdConfig(3, 2.0, 0.5);
  config.method = DeltaMethod::kMaxAbs;
  // Windows: {1,-4,2} -> 4, {-4,2,1} -> 4, {2,1,0.5} -> 2, {1,0.5,-0.25} -> 1.
  // raw = 8, 8, 4, 2; filtered 8, 8, 6, 4.
  const std::vector<DeltaStep> steps = RunDelta(config, {1, -4, 2, 1, 0.5, -0.25});
  ExpectNotReady(steps[0]);
  ExpectNotReady(steps[1]);
  const double expected[] = {8, 8, 6, 4};
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(steps[static_cast<size_t>(i + 2)].ready);
    EXPECT_DOUBLE_EQ(steps[static_cast<size_t>(i + 2)].delta, expected[i]) << i;
  }
}

TEST(AdaptiveDeltaTest, GuardGapShiftsTheWindowBackAndLengthensWarmUp) {
  DeltaConfig config = StdConfig(3, 2.0, 0.5);
  config.guard_samples = 2;
  // The window at call k holds r(k-4)..r(k-2) (0-based k): the two 100s at the end are still in
  // the guard and must not raise delta.
  const std::vector<double> r = {0, 0, 3, 3, 3, 9, 100, 100};
  const std::vector<DeltaStep> steps = RunDelta(config, r);
  EXPECT_EQ(AdaptiveDelta::Create(config)->warmup_samples(), 4);
  for (int i = 0; i < 4; ++i) ExpectNotReady(steps[static_cast<size_t>(i)]);
  const double expected[] = {2 * kSqrt2, 2 * kSqrt2, kSqrt2, 2.5 * kSqrt2};
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(steps[static_cast<size_t>(i + 4)].ready);
    EXPECT_NEAR(steps[static_cast<size_t>(i + 4)].delta, expected[i], 1e-12) << i;
  }
}

TEST(AdaptiveDeltaTest, FloorRaisesDeltaButFilterKeepsUnflooredValue) {
  DeltaConfig config = StdConfig(3, 1.0, 0.5);
  config.floor = 1.0;
  // raw: {0,0,0} -> 0, {0,0,3} -> v2, {0,3,3} -> v2.
  // filtered: 0, v2/2 = 0.707, 0.707/2 + 0.707 = 1.0607. (Filtering the floored value would
  // give 0.5 + 0.707 = 1.207 on the second ready sample.)
  const std::vector<DeltaStep> steps = RunDelta(config, {0, 0, 0, 3, 3});
  EXPECT_DOUBLE_EQ(steps[2].delta, 1.0);
  EXPECT_TRUE(steps[2].at_floor);
  EXPECT_DOUBLE_EQ(steps[3].delta, 1.0);
  EXPECT_TRUE(steps[3].at_floor);
  EXPECT_NEAR(steps[4].delta, 0.75 * kSqrt2, 1e-12);
  EXPECT_FALSE(steps[4].at_floor);
}

TEST(AdaptiveDeltaTest, ZeroFloorNeverReportsAtFloor) {
  const std::vector<DeltaStep> steps = RunDelta(StdConfig(3, 1.0, 0.5), {5, 5, 5, 5});
  EXPECT_EQ(steps[2].delta, 0.0);  // a constant window: exactly zero
  EXPECT_FALSE(steps[2].at_floor);
  EXPECT_FALSE(steps[3].at_floor);
}

TEST(AdaptiveDeltaTest, FreezeHoldsDeltaWhileFlaggedAndForHoldoffButWindowKeepsIngesting) {
  DeltaConfig config = StdConfig(3, 2.0, 0.5);
  config.freeze_while_flagged = true;
  config.holdoff_samples = 1;
  // Flag up on the previous sample for call 4 (0-based): calls 4 and 5 (holdoff) hold delta at
  // 2v2; call 6 adapts with the current window {3,9,9} (raw 4v2): 0.5*2v2 + 0.5*4v2 = 3v2; call
  // 7 with {9,9,9}: 1.5v2.
  const std::vector<bool> flags = {false, false, false, false, true, false, false, false};
  const std::vector<DeltaStep> steps = RunDelta(config, kResiduals, flags);
  const double expected[] = {2 * kSqrt2, 2 * kSqrt2, 2 * kSqrt2, 2 * kSqrt2, 3 * kSqrt2,
                             1.5 * kSqrt2};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(steps[static_cast<size_t>(i + 2)].delta, expected[i], 1e-12) << i;
  }
}

TEST(AdaptiveDeltaTest, FreezeHoldsForEveryFlaggedSampleAndRestartsHoldoff) {
  DeltaConfig config = StdConfig(3, 2.0, 0.5);
  config.freeze_while_flagged = true;
  config.holdoff_samples = 2;
  // Flags before calls 3 and 5: held on 3, 4 (holdoff 1), 5 (flag), 6, 7 (holdoff): the delta
  // stays at the first value 2v2 throughout.
  const std::vector<bool> flags = {false, false, false, true, false, true, false, false};
  const std::vector<DeltaStep> steps = RunDelta(config, kResiduals, flags);
  for (size_t i = 2; i < steps.size(); ++i) EXPECT_NEAR(steps[i].delta, 2 * kSqrt2, 1e-12) << i;
}

TEST(AdaptiveDeltaTest, FlagsAreIgnoredWithoutFreezeWhileFlagged) {
  const std::vector<bool> flags(8, true);
  const std::vector<DeltaStep> with_flags = RunDelta(StdConfig(3, 2.0, 0.5), kResiduals, flags);
  EXPECT_NEAR(with_flags[4].delta, kSqrt2, 1e-12);
  EXPECT_NEAR(with_flags[7].delta, 1.625 * kSqrt2, 1e-12);
}

TEST(AdaptiveDeltaTest, CalibrationLearnsThenFreezesForTheRestOfTheRun) {
  DeltaConfig config = StdConfig(3, 2.0, 0.5);
  config.calibration_samples = 3;
  std::vector<double> r = kResiduals;
  r.push_back(1000.0);  // a huge residual after calibration changes nothing
  const std::vector<DeltaStep> steps = RunDelta(config, r);
  ExpectNotReady(steps[0]);
  ExpectNotReady(steps[1]);
  const double learned[] = {2 * kSqrt2, 2 * kSqrt2, kSqrt2};
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(steps[static_cast<size_t>(i + 2)].calibrating) << i;
    EXPECT_NEAR(steps[static_cast<size_t>(i + 2)].delta, learned[i], 1e-12) << i;
  }
  for (size_t i = 5; i < steps.size(); ++i) {
    EXPECT_TRUE(steps[i].ready);
    EXPECT_FALSE(steps[i].calibrating) << i;
    EXPECT_NEAR(steps[i].delta, kSqrt2, 1e-12) << i;
  }
}

TEST(AdaptiveDeltaTest, FixedDeltaIsReadyAtOnceAndConstant) {
  DeltaConfig config;
  config.method = DeltaMethod::kFixed;
  config.fixed_delta = 0.7;
  config.theta_samples = 0;  // unused by kFixed: not validated
  AdaptiveDelta delta = *AdaptiveDelta::Create(config);
  EXPECT_EQ(delta.warmup_samples(), 0);
  for (double r : {0.0, 100.0, -5.0, 3.0}) {
    const DeltaStep step = delta.Step(r, false);
    EXPECT_TRUE(step.ready);
    EXPECT_EQ(step.delta, 0.7);  // exactly: no filter arithmetic on a constant
    EXPECT_FALSE(step.calibrating);
    EXPECT_FALSE(step.at_floor);
  }
}

TEST(AdaptiveDeltaTest, FixedDeltaHonoursFloorAndCalibrationCount) {
  DeltaConfig config;
  config.method = DeltaMethod::kFixed;
  config.fixed_delta = 0.7;
  config.floor = 1.0;
  config.calibration_samples = 2;
  const std::vector<DeltaStep> steps = RunDelta(config, {1, 2, 3});
  for (const DeltaStep& step : steps) {
    EXPECT_EQ(step.delta, 1.0);
    EXPECT_TRUE(step.at_floor);
  }
  EXPECT_TRUE(steps[0].calibrating);
  EXPECT_TRUE(steps[1].calibrating);
  EXPECT_FALSE(steps[2].calibrating);
}

class AdaptiveDeltaWarmUpTest
    : public ::testing::TestWithParam<std::tuple<DeltaMethod, int64_t, int64_t>> {};

TEST_P(AdaptiveDeltaWarmUpTest, FirstDeltaAfterThetaPlusGuardMinusOneCalls) {
  const auto [method, theta, guard] = GetParam();
  DeltaConfig config = StdConfig(theta, 3.0, 0.97);
  config.method = method;
  config.guard_samples = guard;
  AdaptiveDelta delta = *AdaptiveDelta::Create(config);
  EXPECT_EQ(delta.warmup_samples(), theta + guard - 1);
  // r(i) = i + 1, so the first window r(1)..r(theta) is 1..theta: population std of 1..n is
  // sqrt((n^2 - 1) / 12), max is theta.
  for (int64_t i = 0; i < theta + guard - 1; ++i) {
    const DeltaStep step = delta.Step(static_cast<double>(i + 1), false);
    ASSERT_FALSE(step.ready) << i;
    ASSERT_TRUE(std::isnan(step.delta)) << i;
  }
  const DeltaStep first = delta.Step(static_cast<double>(theta + guard), false);
  ASSERT_TRUE(first.ready);
  const double n = static_cast<double>(theta);
  const double expected =
      method == DeltaMethod::kMaxAbs ? 3.0 * n : 3.0 * std::sqrt((n * n - 1.0) / 12.0);
  EXPECT_NEAR(first.delta, expected, 1e-9 * expected);
}

INSTANTIATE_TEST_SUITE_P(MethodsThetasGuards, AdaptiveDeltaWarmUpTest,
                         ::testing::Combine(::testing::Values(DeltaMethod::kStandardDeviation,
                                                              DeltaMethod::kMaxAbs),
                                            ::testing::Values(2, 3, 10, 500),
                                            ::testing::Values(0, 1, 7)));

struct BadConfig {
  std::string name;
  DeltaConfig config;
  std::string message_prefix;
};

DeltaConfig With(void (*edit)(DeltaConfig&)) {
  DeltaConfig config;
  edit(config);
  return config;
}

class AdaptiveDeltaValidationTest : public ::testing::TestWithParam<BadConfig> {};

TEST_P(AdaptiveDeltaValidationTest, RejectsWithInvalidArgumentNamingTheField) {
  const absl::StatusOr<AdaptiveDelta> delta = AdaptiveDelta::Create(GetParam().config);
  ASSERT_FALSE(delta.ok());
  EXPECT_EQ(delta.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(delta.status().message()), StartsWith(GetParam().message_prefix));
}

const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

INSTANTIATE_TEST_SUITE_P(
    Fields, AdaptiveDeltaValidationTest,
    ::testing::Values(
        BadConfig{"theta1", With([](DeltaConfig& c) { c.theta_samples = 1; }),
                  "theta_samples: must be >= 2, got 1"},
        BadConfig{"theta1max", With([](DeltaConfig& c) {
                    c.method = DeltaMethod::kMaxAbs;
                    c.theta_samples = 1;
                  }),
                  "theta_samples: must be >= 2, got 1"},
        BadConfig{"thetaHuge", With([](DeltaConfig& c) { c.theta_samples = 10'000'001; }),
                  "theta_samples: must be <= 10000000, got 10000001"},
        BadConfig{"thetaPlusGuardHuge", With([](DeltaConfig& c) {
                    c.theta_samples = 9'000'000;
                    c.guard_samples = 1'000'001;
                  }),
                  "guard_samples: theta_samples + guard_samples must be <= 10000000"},
        BadConfig{"guardOverflow", With([](DeltaConfig& c) {
                    c.guard_samples = std::numeric_limits<int64_t>::max();
                  }),
                  "guard_samples:"},
        BadConfig{"tdetZero", With([](DeltaConfig& c) { c.t_det = 0.0; }), "t_det: must be > 0"},
        BadConfig{"tdetNaN", With([](DeltaConfig& c) { c.t_det = kNaN; }), "t_det:"},
        BadConfig{"tdetInf", With([](DeltaConfig& c) { c.t_det = kInf; }), "t_det:"},
        BadConfig{"alphaOne", With([](DeltaConfig& c) { c.alpha = 1.0; }),
                  "alpha: must be in [0, 1), got 1"},
        BadConfig{"alphaNegative", With([](DeltaConfig& c) { c.alpha = -0.1; }), "alpha:"},
        BadConfig{"alphaNaN", With([](DeltaConfig& c) { c.alpha = kNaN; }), "alpha:"},
        BadConfig{"fixedZero", With([](DeltaConfig& c) { c.method = DeltaMethod::kFixed; }),
                  "fixed_delta: must be > 0 and finite, got 0"},
        BadConfig{"fixedInf", With([](DeltaConfig& c) {
                    c.method = DeltaMethod::kFixed;
                    c.fixed_delta = kInf;
                  }),
                  "fixed_delta:"},
        BadConfig{"guardNegative", With([](DeltaConfig& c) { c.guard_samples = -1; }),
                  "guard_samples: must be >= 0, got -1"},
        BadConfig{"floorNegative", With([](DeltaConfig& c) { c.floor = -1.0; }),
                  "floor: must be >= 0 and finite, got -1"},
        BadConfig{"floorInf", With([](DeltaConfig& c) { c.floor = kInf; }), "floor:"},
        BadConfig{"floorNaN", With([](DeltaConfig& c) { c.floor = kNaN; }), "floor:"},
        BadConfig{"holdoffNegative", With([](DeltaConfig& c) { c.holdoff_samples = -2; }),
                  "holdoff_samples: must be >= 0, got -2"},
        BadConfig{"calibrationNegative",
                  With([](DeltaConfig& c) { c.calibration_samples = -3; }),
                  "calibration_samples: must be >= 0, got -3"},
        BadConfig{"unknownMethod",
                  With([](DeltaConfig& c) { c.method = static_cast<DeltaMethod>(7); }),
                  "method:"}),
    [](const ::testing::TestParamInfo<BadConfig>& info) { return info.param.name; });

TEST(AdaptiveDeltaTest, DefaultConfigIsValidAndReproducesThePaper) {
  const absl::StatusOr<AdaptiveDelta> delta = AdaptiveDelta::Create(DeltaConfig{});
  ASSERT_TRUE(delta.ok()) << delta.status();
  EXPECT_EQ(delta->warmup_samples(), 499);  // theta = 500
}

// Splitmix64 + Box-Muller: deterministic residuals for the property test below.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Normal() {
    const double u1 = (static_cast<double>(Next() >> 11) + 1.0) / 9007199254740992.0;
    const double u2 = (static_cast<double>(Next() >> 11) + 1.0) / 9007199254740992.0;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_;
};

class MaxMethodPropertyTest
    : public ::testing::TestWithParam<std::tuple<int64_t, double, uint64_t>> {};

// With the max method, t_det >= 1 and alpha = 0, delta(t) >= |r(t)| because the window includes
// the current residual, so S + r - delta <= S and from S = 0 the CUSUM sums never leave 0: the
// max method cannot detect anything inside its own window (why the paper needs lambda = 7).
TEST_P(MaxMethodPropertyTest, CusumSumsStayZero) {
  const auto [theta, t_det, seed] = GetParam();
  DeltaConfig config = StdConfig(theta, t_det, 0.0);
  config.method = DeltaMethod::kMaxAbs;
  AdaptiveDelta delta = *AdaptiveDelta::Create(config);
  CusumConfig cusum_config;
  cusum_config.lambda = 2.0;
  Cusum cusum = *Cusum::Create(cusum_config);
  Rng rng(seed);
  double offset = 0.0;
  int64_t decided = 0;
  for (int64_t i = 0; i < 100000; ++i) {
    if (rng.Next() % 2000 == 0) offset = (rng.Next() & 1 ? 1.0 : -1.0) * 1e4 * rng.Normal();
    const double r = offset + 50.0 * rng.Normal();
    const DeltaStep step = delta.Step(r, false);
    if (!step.ready) continue;
    ++decided;
    ASSERT_GE(step.delta, std::fabs(r)) << i;
    const CusumStep sums = cusum.Step(r, step.delta);
    ASSERT_EQ(sums.s1, 0.0) << i;
    ASSERT_EQ(sums.s2, 0.0) << i;
    ASSERT_FALSE(sums.flag_s1 || sums.flag_s2) << i;
  }
  EXPECT_EQ(decided, 100000 - (theta - 1));
}

INSTANTIATE_TEST_SUITE_P(ThetasTdetsSeeds, MaxMethodPropertyTest,
                         ::testing::Combine(::testing::Values(2, 10, 500),
                                            ::testing::Values(1.0, 1.5),
                                            ::testing::Values(1u, 2u)));

}  // namespace
}  // namespace hotfire
