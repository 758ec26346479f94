#include "hotfire/config_windows.h"

#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire {
namespace {

RunConfig TwoDetectors() {
  RunConfig config;
  DetectorConfig rls;
  rls.name = "rls_c";
  RlsResidualConfig kind;
  kind.reference.reference_samples = 500;
  kind.reference.reference_skip_samples = 7;
  rls.kind = kind;
  rls.delta.theta_samples = 2000;
  rls.delta.guard_samples = 100;
  rls.delta.holdoff_samples = 30;
  DetectorConfig redline;
  redline.name = "p_redline";
  redline.kind = RedlineConfig{"p", 0, 1};
  redline.hold.max_hold_samples = 9;
  config.detectors = {rls, redline};
  return config;
}

TEST(ConfigWindowsTest, ListsEveryWindowWithItsFieldAndMemory) {
  std::vector<std::string> lines;
  for (const ConfigWindow& w : ListWindows(TwoDetectors())) {
    lines.push_back(w.field + " " + std::to_string(w.detector) + " " + std::to_string(w.samples) + " " +
                    std::to_string(w.bytes));
  }
  EXPECT_THAT(lines, ::testing::ElementsAre("detectors[0].rls.reference.window 0 500 4000",
                                            "detectors[0].rls.reference.skip 0 7 0",
                                            "detectors[0].hold.max_hold 0 0 0",
                                            "detectors[0].delta.theta 0 2000 16000",
                                            "detectors[0].delta.guard 0 100 800",
                                            "detectors[0].delta.holdoff 0 30 0",
                                            "detectors[0].delta.calibration 0 0 0",
                                            "detectors[1].hold.max_hold 1 9 0"));  // a redline has no delta
}

TEST(ConfigWindowsTest, AFixedDeltaHoldsNoWindow) {
  RunConfig config = TwoDetectors();
  config.detectors[0].delta.method = DeltaMethod::kFixed;
  int checked = 0;
  for (const ConfigWindow& w : ListWindows(config)) {
    if (w.field == "detectors[0].delta.theta" || w.field == "detectors[0].delta.guard") {
      EXPECT_EQ(w.bytes, 0) << w.field;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2);
  EXPECT_TRUE(CheckWindowMemory(config, 4000, "--limit").ok());  // the reference window alone
}

TEST(ConfigWindowsTest, MemoryWithinTheLimitPassesAndBeyondItNamesTheLargestWindow) {
  const RunConfig config = TwoDetectors();  // 4000 + 16000 + 800 = 20800 bytes
  EXPECT_TRUE(CheckWindowMemory(config, 20800, "--limit").ok());
  const absl::Status status = CheckWindowMemory(config, 20799, "--limit");
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(status.message(),
            "the detectors' windows would hold about 0.0 MiB, over the limit of 0.0 MiB (--limit); the largest is "
            "detectors[0].delta.theta of detector 'rls_c', 2000 samples (0.0 MiB at 8 bytes a sample): shorten it, "
            "or raise the limit");
}

TEST(ConfigWindowsTest, SixtyFourDetectorsWithThetaTenMillionAreRefusedByDefaultLimits) {
  // The configuration: 64 detectors with theta = 10^7 drove detect to 10 GB.
  RunConfig config;
  for (int i = 0; i < 64; ++i) {
    DetectorConfig d;
    d.name = "d" + std::to_string(i);
    d.kind = SignalResidualConfig{"p", {}};
    d.delta.theta_samples = 10'000'000;
    config.detectors.push_back(d);
  }
  // 64 * (10^7 + 1000 reference) * 8 bytes = 5 120 512 000 bytes = 4883.3 MiB.
  const absl::Status status = CheckWindowMemory(config, int64_t{1024} << 20, "--max_window_memory_mb");
  EXPECT_THAT(std::string(status.message()), ::testing::StartsWith("the detectors' windows would hold about 4883.3 MiB, over the "
                                                      "limit of 1024.0 MiB (--max_window_memory_mb); the largest is "
                                                      "detectors[0].delta.theta of detector 'd0', 10000000 samples"));
}

TEST(ConfigWindowsTest, HugeWindowsSaturateInsteadOfOverflowing) {
  RunConfig config = TwoDetectors();
  config.detectors[0].delta.theta_samples = INT64_MAX / 2;
  EXPECT_FALSE(CheckWindowMemory(config, INT64_MAX - 1, "--limit").ok());
}

}  // namespace
}  // namespace hotfire
