// A detector settling after arming (DetectorConfig::arming_settle_samples, detector.h): for that
// many armed samples after the run starts armed and after each disarmed -> armed change it is not
// monitoring (kCalibrating), holds its sums at 0 and raises no flag; then Eq. (7) as usual.
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "hotfire/run_monitor.h"
#include "support/one_channel_run.h"

namespace hotfire {
namespace {

constexpr int64_t kMs = 1'000'000;

// A passthrough residual r = x with a fixed delta of 1 and lambda 2 (h = 2): ready at once, so
// every armed sample is a decision unless it settles.
RunConfig Config(int64_t settle) {
  DetectorConfig d = testing::FixedDeltaPassthrough(1.0, 2.0);
  d.arming_settle_samples = settle;
  RunConfig config = testing::OneChannelRun("settle", d);
  // Samples are at t = (i + 1) ms: disarmed from sample 5 (6 ms), armed again from sample 7 (8 ms).
  config.arming = {{6 * kMs, "", false}, {8 * kMs, "", true}};
  return config;
}

std::vector<DetectorOutput> SettleRun(int64_t settle, int samples) {
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(Config(settle));
  EXPECT_TRUE(monitor.ok()) << monitor.status();
  std::vector<DetectorOutput> all;
  std::vector<DetectorOutput> out(1);
  std::vector<AlarmEvent> events;
  for (int i = 0; i < samples; ++i) {
    monitor->Step((i + 1) * kMs, std::vector<double>{5.0}, out, &events);  // r = 5: S1 += 4 per sample
    all.push_back(out[0]);
  }
  return all;
}

// r = 5 throughout, settle 3:
//   sample   0    1    2    3    4    5    6    7    8    9    10
//   state    cal  cal  cal  mon  mon  dis  dis  cal  cal  cal  mon
//   S1       0    0    0    4    8    0    0    0    0    0    4
//   flag     -    -    -    y    y    -    -    -    -    -    y
TEST(ArmingSettleTest, SettlesAfterTheStartAndAfterEachArming) {
  const std::vector<DetectorOutput> out = SettleRun(3, 11);
  const DetectorState cal = DetectorState::kCalibrating, mon = DetectorState::kMonitoring,
                      dis = DetectorState::kDisarmed;
  const DetectorState state[] = {cal, cal, cal, mon, mon, dis, dis, cal, cal, cal, mon};
  const double s1[] = {0, 0, 0, 4, 8, 0, 0, 0, 0, 0, 4};
  for (int i = 0; i < 11; ++i) {
    EXPECT_EQ(out[i].state, state[i]) << i;
    EXPECT_EQ(out[i].s1, s1[i]) << i;
    EXPECT_EQ(out[i].flag_s1, i == 3 || i == 4 || i == 10) << i;
    EXPECT_EQ(out[i].delta, 1.0) << i;  // delta is computed while settling
  }
}

TEST(ArmingSettleTest, ZeroSettleMonitorsFromTheFirstArmedSample) {
  const std::vector<DetectorOutput> out = SettleRun(0, 8);
  EXPECT_EQ(out[0].state, DetectorState::kMonitoring);
  EXPECT_EQ(out[0].s1, 4.0);
  EXPECT_TRUE(out[0].flag_s1);
  EXPECT_EQ(out[7].state, DetectorState::kMonitoring);
  EXPECT_EQ(out[7].s1, 4.0);
}

TEST(ArmingSettleTest, IsRefusedOutOfRangeAndForKindsWithoutReferences) {
  RunConfig config = Config(-1);
  EXPECT_EQ(RunMonitor::Create(config).status().message(),
            "detectors[0].arming_settle: must be in [0, 100000000] samples, got -1");
  config = Config(0);
  config.detectors[0].kind = RedlineConfig{"x", 0.0, 1.0};
  config.detectors[0].arming_settle_samples = 10;
  EXPECT_EQ(RunMonitor::Create(config).status().message(),
            "detectors[0].arming_settle: a redline has no references to settle (arming_settle is for CUSUM detectors)");
}

}  // namespace
}  // namespace hotfire
