// The CUSUM's variance guard (CusumConfig::variance_guard_samples, cusum.h): a change of the
// residual's spread drives both sums and is not flagged; a change of its mean drives one sum and is
// flagged, at most w - 1 samples later than Eq. (7) alone would flag it.
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hotfire/cusum.h"
#include "hotfire/run_monitor.h"
#include "support/one_channel_run.h"

namespace hotfire {
namespace {

Cusum Guarded(int64_t w) {
  CusumConfig config;
  config.lambda = 2.0;
  config.variance_guard_samples = w;
  return *Cusum::Create(config);
}

// delta = 1, lambda = 2: h = 2, h / 2 = 1; w = 2.
//   r        2    2    2    2
//   S1       1    2    3    4        S2 stays 0 (quiet)
//   S1 > h   -    -    y    y        Eq. (7) flags t = 2 and 3
//   above1   0    0    1    2        the guard flags t = 3 only (two samples above h)
TEST(VarianceGuardTest, AMeanShiftIsFlaggedOneSampleLaterWithTwoSampleGuard) {
  Cusum cusum = Guarded(2);
  const bool expected[] = {false, false, false, true};
  const double s1[] = {1, 2, 3, 4};
  for (int t = 0; t < 4; ++t) {
    const CusumStep step = cusum.Step(2.0, 1.0);
    EXPECT_EQ(step.s1, s1[t]) << t;
    EXPECT_EQ(step.s2, 0.0) << t;
    EXPECT_EQ(step.flag_s1, expected[t]) << t;
    EXPECT_FALSE(step.flag_s2) << t;
    EXPECT_FALSE(step.variance_change) << t;
  }
}

// delta = 1, lambda = 2, w = 2; residuals of alternating sign and growing spread:
//   r        3    -4   4    -4
//   S1       2    0    3    0
//   S2       0    3    0    3
//   Eq. (7)  -    S2   S1   S2     three flags without the guard
//   quiet1   0    1    0    1      (S1 <= 1 run, saturating at 2; starts at 2)
//   quiet2   2    0    1    0
//   change   n    y    y    y      both sums above h / 2 within the last 2 samples
// The guard raises no flag: each sum that crosses h does so while the other built just before.
TEST(VarianceGuardTest, ASpreadChangeDrivesBothSumsAndIsNotFlagged) {
  Cusum cusum = Guarded(2);
  const double r[] = {3, -4, 4, -4};
  const double s1[] = {2, 0, 3, 0};
  const double s2[] = {0, 3, 0, 3};
  const bool change[] = {false, true, true, true};
  for (int t = 0; t < 4; ++t) {
    const CusumStep step = cusum.Step(r[t], 1.0);
    EXPECT_EQ(step.s1, s1[t]) << t;
    EXPECT_EQ(step.s2, s2[t]) << t;
    EXPECT_FALSE(step.flag_s1) << t;
    EXPECT_FALSE(step.flag_s2) << t;
    EXPECT_EQ(step.variance_change, change[t]) << t;
  }
  // The same residuals without the guard: Eq. (7)'s three flags, and no variance_change.
  Cusum plain = Guarded(0);
  int flags = 0;
  for (double x : r) {
    const CusumStep step = plain.Step(x, 1.0);
    flags += step.flag_s1 + step.flag_s2;
    EXPECT_FALSE(step.variance_change);
  }
  EXPECT_EQ(flags, 3);
}

TEST(VarianceGuardTest, ResetStartsQuiet) {
  Cusum cusum = Guarded(2);
  cusum.Step(3.0, 1.0);  // S1 = 2 > h / 2: not quiet
  cusum.Reset();
  // After a reset both directions count as quiet for w samples, so a mean shift needs only its
  // own w samples above h: S1 = 3, 6 (h = 2) flags on the second.
  EXPECT_FALSE(cusum.Step(4.0, 1.0).flag_s1);
  EXPECT_TRUE(cusum.Step(4.0, 1.0).flag_s1);
}

TEST(VarianceGuardTest, RefusesAWindowOutOfRange) {
  CusumConfig config;
  config.variance_guard_samples = -1;
  EXPECT_EQ(Cusum::Create(config).status().message(), "variance_guard_samples: must be in [0, 1000000], got -1");
  config.variance_guard_samples = 1'000'001;
  EXPECT_EQ(Cusum::Create(config).status().message(),
            "variance_guard_samples: must be in [0, 1000000], got 1000001");
}

// A held detector on white noise (sigma 0.2; delta = 1.5 sigma with a slow filter, h = 4.5 sigma)
// with a 1 s burst of 5x the noise: without the guard the hold freezes delta at the quiet value and
// the burst is flagged; with it delta adapts and nothing is flagged. A 5-sigma mean step is still
// flagged within the guard's 20 samples, and throughout.
constexpr int64_t kMs = 1'000'000;
constexpr int kOnset = 4000;
constexpr int kEnd = 5000;
constexpr int kSamples = 7000;

DetectorConfig HeldSignal(int64_t guard) {
  DetectorConfig d;
  d.name = "held";
  d.kind = SignalResidualConfig{"x", {ReferenceKind::kRollingMean, 1000, 0}};
  d.delta.theta_samples = 200;
  d.delta.t_det = 1.5;  // what hotfire tune chose for the water circuit's EKF residual
  d.delta.alpha = 0.995;
  d.cusum.lambda = 3.0;
  d.cusum.sum_cap = 2.0;
  d.cusum.variance_guard_samples = guard;
  d.hold.enabled = true;
  return d;
}

// Flagged samples (either direction) in [kOnset, kEnd + 500), and the first of them (-1: none).
struct Seen {
  int flagged = 0;
  int first = -1;
};

Seen BurstRun(const DetectorConfig& detector, uint64_t seed, double burst_factor, double step) {
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(testing::OneChannelRun("guard", detector));
  EXPECT_TRUE(monitor.ok()) << monitor.status();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  Seen seen;
  for (int i = 0; i < kSamples; ++i) {
    const bool in = i >= kOnset && i < kEnd;
    const double x = 10.0 + noise(rng) * (in ? burst_factor : 1.0) + (in ? step : 0.0);
    monitor->Step((i + 1) * kMs, std::vector<double>{x}, out, &events);
    if (i >= kOnset && i < kEnd + 500 && (out[0].flag_s1 || out[0].flag_s2)) {
      ++seen.flagged;
      if (seen.first < 0) seen.first = i;
    }
  }
  return seen;
}

class VarianceGuardBurstTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(VarianceGuardBurstTest, ANoiseBurstIsFlaggedWithoutTheGuardAndNotWithIt) {
  EXPECT_GT(BurstRun(HeldSignal(0), GetParam(), 5.0, 0.0).flagged, 0);
  EXPECT_EQ(BurstRun(HeldSignal(20), GetParam(), 5.0, 0.0).flagged, 0);
}

TEST_P(VarianceGuardBurstTest, AMeanStepIsStillFlaggedWithinTheGuard) {
  const Seen plain = BurstRun(HeldSignal(0), GetParam(), 1.0, 1.0);
  const Seen guarded = BurstRun(HeldSignal(20), GetParam(), 1.0, 1.0);
  ASSERT_GE(plain.first, kOnset);
  ASSERT_GE(guarded.first, kOnset);
  EXPECT_LE(guarded.first - plain.first, 19);
  // The held step is flagged throughout (5 sigma against delta = 3 sigma).
  EXPECT_GT(guarded.flagged, kEnd - kOnset - 50);
}

INSTANTIATE_TEST_SUITE_P(Seeds, VarianceGuardBurstTest, ::testing::Values(1, 2, 3, 4, 5));

}  // namespace
}  // namespace hotfire
