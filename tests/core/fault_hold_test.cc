// A fault is a state: with FaultHoldConfig a persistent step keeps its flag for as long as it
// lasts and the flag ends with it; without, the paper's rolling reference and adaptive delta
// learn the step and the flag fades (what the issue measured on a partial blockage).
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/detector_kind.h"
#include "hotfire/run_monitor.h"
#include "support/one_channel_run.h"

namespace hotfire {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int kOnset = 3000;
constexpr int kEnd = 8000;  // the step lasts 5 s at 1 kHz
constexpr int kSamples = 11000;
constexpr double kStep = 1.0;  // 5 noise stds (sigma 0.2)

DetectorConfig RollingSignal(bool hold, double sum_cap) {
  DetectorConfig d;
  d.name = hold ? "held" : "paper";
  d.kind = SignalResidualConfig{"x", {ReferenceKind::kRollingMean, 1000, 0}};
  d.delta.theta_samples = 500;
  d.delta.t_det = 3.0;
  d.delta.alpha = 0.97;
  d.cusum.lambda = 2.0;
  d.cusum.sum_cap = sum_cap;
  d.hold.enabled = hold;
  return d;
}

// Flags per sample (either direction) of a run of white noise with a step on [kOnset, kEnd).
std::vector<bool> Flags(const DetectorConfig& detector, uint64_t seed) {
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(testing::OneChannelRun("hold", detector));
  EXPECT_TRUE(monitor.ok()) << monitor.status();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<bool> flags;
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  for (int i = 0; i < kSamples; ++i) {
    const double x = 10.0 + noise(rng) + (i >= kOnset && i < kEnd ? kStep : 0.0);
    monitor->Step((i + 1) * kMs, std::vector<double>{x}, out, &events);
    flags.push_back(out[0].flag_s1 || out[0].flag_s2);
  }
  return flags;
}

double FractionFlagged(const std::vector<bool>& flags, int from, int to) {
  int n = 0;
  for (int i = from; i < to; ++i) n += flags[i];
  return static_cast<double>(n) / (to - from);
}

class FaultHoldTest : public ::testing::TestWithParam<uint64_t> {};

TEST_P(FaultHoldTest, HeldDetectorFlagsTheWholeStepAndEndsWithIt) {
  const std::vector<bool> flags = Flags(RollingSignal(/*hold=*/true, /*sum_cap=*/2.0), GetParam());
  // Onset: a 5-sigma step against delta = 3 sigma crosses lambda delta = 6 sigma within a few
  // samples (2 sigma net drift per sample: 3 samples), so 20 samples is a wide bound.
  for (int i = kOnset + 20; i < kEnd; ++i) ASSERT_TRUE(flags[i]) << "flag dropped inside the fault at " << i;
  // After the end the residual is back to ~0 against the held reference; the capped sum
  // (2 lambda delta) drains by about delta per sample: down within a few samples.
  EXPECT_LT(FractionFlagged(flags, kEnd + 20, kSamples), 0.001);
  EXPECT_LT(FractionFlagged(flags, 0, kOnset), 0.001);  // no false alarm before
}

TEST_P(FaultHoldTest, PaperDetectorSeesOnlyTheEdges) {
  const std::vector<bool> flags = Flags(RollingSignal(/*hold=*/false, /*sum_cap=*/0.0), GetParam());
  // The rolling reference (1000 samples) has learned the step by kOnset + 1000; delta has
  // grown with it. Most of the fault reads unflagged: the behaviour the hold exists to fix.
  EXPECT_LT(FractionFlagged(flags, kOnset + 1500, kEnd), 0.05);
  EXPECT_TRUE(flags[kOnset + 20]);  // the edge is seen
}

INSTANTIATE_TEST_SUITE_P(Seeds, FaultHoldTest, ::testing::Values(1, 2, 3, 4, 5));

TEST(FaultHoldTest, MaxHoldReleasesAndTheReferenceLearnsTheNewLevel) {
  DetectorConfig d = RollingSignal(true, 2.0);
  d.hold.max_hold_samples = 1000;
  const std::vector<bool> flags = Flags(d, 9);
  for (int i = kOnset + 20; i < kOnset + 1000; ++i) ASSERT_TRUE(flags[i]) << i;
  // Released after 1000 held samples: the reference takes the new level in over its 1000-sample
  // window and the flag drops well before the step ends.
  EXPECT_LT(FractionFlagged(flags, kOnset + 2500, kEnd), 0.05);
}

TEST(FaultHoldTest, AFlagBeforeTheDetectorSettledIsNotHeld) {
  DetectorConfig d = RollingSignal(true, 2.0);
  // Monitoring begins after 1000 + 499 warm-up samples; by the onset (3000) it has been nominal
  // for about 1500 samples, fewer than 5000: the step is a change while it settles, not held.
  d.hold.settle_samples = 5000;
  const std::vector<bool> flags = Flags(d, 11);
  EXPECT_TRUE(flags[kOnset + 20]);
  EXPECT_LT(FractionFlagged(flags, kOnset + 1500, kEnd), 0.05);
}

TEST(FaultHoldTest, SumCapBoundsBothSums) {
  CusumConfig config;
  config.lambda = 2.0;
  config.sum_cap = 1.5;
  absl::StatusOr<Cusum> cusum = Cusum::Create(config);
  ASSERT_TRUE(cusum.ok());
  CusumStep step{};
  for (int i = 0; i < 10; ++i) step = cusum->Step(5.0, 1.0);  // +4 per sample, uncapped 40
  EXPECT_EQ(step.s1, 3.0);  // 1.5 * 2 * 1
  EXPECT_TRUE(step.flag_s1);
  step = cusum->Step(0.0, 1.0);  // 3 - 1 = 2: still > 2? no: 2 is not > 2
  EXPECT_EQ(step.s1, 2.0);
  EXPECT_FALSE(step.flag_s1);
  EXPECT_EQ(Cusum::Create({2.0, false, 0, 0.0, 0.5}).status().message(),
            "sum_cap: must be 0 (no cap) or in [1, 1e6], got 0.5");
}

// release_fraction: while held the sums drift by release_fraction * delta (hysteresis). A
// passthrough residual with a fixed delta of 1, lambda 2 (h = 2), sum_cap 2 (cap 4), hold from
// the first sample (settle 0); r = 3, 3, then 0.5 x 6 (a fault smaller than delta), then 0 x 10.
// Sample 0 is not held (nothing before it); S1 = 2 > h / 2 holds sample 1 on, and every later one
// while S1 > 1.
//   sample        0   1   2    3    4    5    6    7    8    9    10   11   12   13   14   15
//   r             3   3   .5   .5   .5   .5   .5   .5   0    0    0    0    0    0    0    0
//   S1, drift 1   2   4   3.5  3    2.5  2    1.5  1    0    ...                           (flags 1-4)
//   S1, drift .25 2   4   4    4    4    4    4    4    3.75 3.5  3.25 3    2.75 2.5  2.25 2  (flags 1-14)
std::vector<DetectorOutput> ReleaseRun(double release_fraction) {
  DetectorConfig d = testing::FixedDeltaPassthrough(1.0, 2.0);
  d.cusum.sum_cap = 2.0;
  d.hold.enabled = true;
  d.hold.settle_samples = 0;
  d.hold.release_fraction = release_fraction;
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(testing::OneChannelRun("release", d));
  EXPECT_TRUE(monitor.ok()) << monitor.status();
  const double r[] = {3, 3, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<DetectorOutput> all;
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  for (int i = 0; i < 18; ++i) {
    monitor->Step((i + 1) * kMs, std::vector<double>{r[i]}, out, &events);
    all.push_back(out[0]);
  }
  return all;
}

TEST(FaultHoldTest, ReleaseFractionKeepsAFaultSmallerThanDeltaFlagged) {
  const std::vector<DetectorOutput> eq7 = ReleaseRun(1.0);
  const double s1_eq7[] = {2, 4, 3.5, 3, 2.5, 2, 1.5, 1, 0};
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(eq7[i].s1, s1_eq7[i]) << i;
    EXPECT_EQ(eq7[i].flag_s1, i >= 1 && i <= 4) << i;
  }
  const std::vector<DetectorOutput> held = ReleaseRun(0.25);
  const double s1_held[] = {2, 4, 4, 4, 4, 4, 4, 4, 3.75, 3.5, 3.25, 3, 2.75, 2.5, 2.25, 2};
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(held[i].s1, s1_held[i]) << i;
    EXPECT_EQ(held[i].flag_s1, i >= 1 && i <= 14) << i;
  }
}

TEST(FaultHoldTest, ReleaseFractionOutOfRangeIsRefused) {
  RunConfig config;
  config.run_id = "hold";
  config.channels = {{"x", "", false, ChannelRole::kOther}};
  DetectorConfig d = RollingSignal(true, 2.0);
  d.hold.release_fraction = 0.0;
  config.detectors = {d};
  EXPECT_EQ(RunMonitor::Create(config).status().message(),
            "detectors[0].hold.release_fraction: must be in (0, 1], got 0");
}

TEST(FaultHoldTest, HoldIsRefusedForKindsThatLearnNothing) {
  RunConfig config;
  config.run_id = "hold";
  config.channels = {{"x", "", false, ChannelRole::kOther}};
  DetectorConfig d;
  d.name = "limit";
  d.kind = RedlineConfig{"x", 0.0, 1.0};
  d.hold.enabled = true;
  config.detectors = {d};
  EXPECT_EQ(RunMonitor::Create(config).status().message(),
            "detectors[0].hold: a redline learns nothing to hold (hold is for CUSUM detectors)");
}

TEST(DetectorKindTest, NamesAndEvidence) {
  EXPECT_EQ(DetectorKindName(DetectorKind::kSignal), "signal");
  EXPECT_EQ(DetectorKindName(DetectorKind::kMultivariate), "multivariate");
  EXPECT_EQ(DetectorKindName(DetectorKind::kGroup), "group");
  RunConfig config;
  DetectorConfig paper = RollingSignal(false, 0.0);
  DetectorConfig held = RollingSignal(true, 2.0);
  DetectorConfig limit;
  limit.name = "limit";
  limit.kind = RedlineConfig{"x", 0.0, 1.0};
  DetectorConfig both;
  both.name = "both";
  both.kind = GroupConfig{{"held", "limit"}, 1, 1};
  DetectorConfig mixed;
  mixed.name = "mixed";
  mixed.kind = GroupConfig{{"paper", "held"}, 1, 1};
  config.detectors = {paper, held, limit, both, mixed};
  EXPECT_EQ(EvidenceOf(config, 0), FlagEvidence::kChange);
  EXPECT_EQ(EvidenceOf(config, 1), FlagEvidence::kFaultState);
  EXPECT_EQ(EvidenceOf(config, 2), FlagEvidence::kFaultState);
  EXPECT_EQ(EvidenceOf(config, 3), FlagEvidence::kFaultState);
  EXPECT_EQ(EvidenceOf(config, 4), FlagEvidence::kChange);  // one member sees only changes
  // A frozen reference with a frozen delta needs no hold to keep a fault.
  DetectorConfig frozen = paper;
  std::get<SignalResidualConfig>(frozen.kind).reference.kind = ReferenceKind::kCalibrationMean;
  frozen.delta.calibration_samples = 1;
  config.detectors = {frozen};
  EXPECT_EQ(EvidenceOf(config, 0), FlagEvidence::kFaultState);
  EXPECT_EQ(FlagEvidenceName(FlagEvidence::kChange), "change");
}

}  // namespace
}  // namespace hotfire
