#include "hotfire/server/arming_log.h"

#include <optional>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

// A 1 kHz run: samples every 1 000 000 ns.
constexpr double kRate = 1000;

TEST(ArmingLogTest, ResolvesToTheMidpointAfterThePreviousValidSample) {
  ArmingLog log({}, kRate);
  log.Add("", false);
  EXPECT_TRUE(log.has_pending());
  log.Resolve(5'000'000, 4'000'000);
  EXPECT_FALSE(log.has_pending());
  ASSERT_EQ(log.live().size(), 1u);
  EXPECT_TRUE(log.live()[0].resolved);
  // 4e6 + (5e6 - 4e6 + 1) / 2 = 4 500 000 ns.
  EXPECT_EQ(ArmingSecondsToNs(log.live()[0].t_s), 4'500'000);
  const v1::RunConfig effective = log.EffectiveConfig(v1::RunConfig());
  ASSERT_EQ(effective.arming_size(), 1);
  EXPECT_EQ(effective.arming(0).t_s(), 0.0045);
  EXPECT_EQ(effective.arming(0).detector(), "");
  EXPECT_FALSE(effective.arming(0).armed());
}

TEST(ArmingLogTest, BeforeTheFirstSampleResolvesHalfAPeriodEarly) {
  ArmingLog log({}, kRate);
  log.Add("valve", true);
  log.Resolve(1'000'000, std::nullopt);
  // Half a period at 1 kHz: 500 000 ns before the first sample.
  EXPECT_EQ(ArmingSecondsToNs(log.live()[0].t_s), 500'000);
}

TEST(ArmingLogTest, StaysBeforeAConfiguredCommandDueAtTheSameSample) {
  v1::RunConfig configured;
  v1::ArmingCommand* command = configured.add_arming();
  command->set_t_s(0.0046);
  command->set_detector("line");
  command->set_armed(true);
  v1::ArmingCommand* earlier = configured.add_arming();  // at t_a: applied before, no bound
  earlier->set_t_s(0.004);
  earlier->set_detector("valve");
  earlier->set_armed(false);
  ArmingLog log({ArmingCommand{4'600'000, "line", true}, ArmingCommand{4'000'000, "valve", false}}, kRate);
  log.Add("line", false);
  log.Resolve(5'000'000, 4'000'000);
  // Bound min(5e6, 4.6e6) = 4.6e6: 4e6 + (600 000 + 1) / 2 = 4 300 000 ns.
  EXPECT_EQ(ArmingSecondsToNs(log.live()[0].t_s), 4'300'000);
  const v1::RunConfig effective = log.EffectiveConfig(configured);
  ASSERT_EQ(effective.arming_size(), 3);
  EXPECT_EQ(effective.arming(0).t_s(), 0.004);   // configured, valve
  EXPECT_EQ(effective.arming(1).t_s(), 0.0043);  // live, line off
  EXPECT_FALSE(effective.arming(1).armed());
  EXPECT_EQ(effective.arming(2).t_s(), 0.0046);  // configured, line on
}

TEST(ArmingLogTest, EachBatchBoundaryResolvesOnlyThePendingArms) {
  ArmingLog log({}, kRate);
  log.Add("a", false);
  log.Add("b", false);
  log.Resolve(3'000'000, 2'000'000);  // both: 2 500 000
  log.Add("a", true);
  EXPECT_TRUE(log.has_pending());
  log.Resolve(9'000'000, 8'000'000);  // the third only: 8 500 000
  ASSERT_EQ(log.live().size(), 3u);
  EXPECT_EQ(ArmingSecondsToNs(log.live()[0].t_s), 2'500'000);
  EXPECT_EQ(ArmingSecondsToNs(log.live()[1].t_s), 2'500'000);
  EXPECT_EQ(ArmingSecondsToNs(log.live()[2].t_s), 8'500'000);
  // At equal times the live arms keep their order.
  const v1::RunConfig effective = log.EffectiveConfig(v1::RunConfig());
  ASSERT_EQ(effective.arming_size(), 3);
  EXPECT_EQ(effective.arming(0).detector(), "a");
  EXPECT_EQ(effective.arming(1).detector(), "b");
  EXPECT_TRUE(effective.arming(2).armed());
}

TEST(ArmingLogTest, LeavesOutAnArmNoSampleFollowed) {
  ArmingLog log({}, kRate);
  log.Add("a", false);
  EXPECT_EQ(log.EffectiveConfig(v1::RunConfig()).arming_size(), 0);
}

TEST(ArmingLogTest, EpochTimesConvertBackIntoTheInterval) {
  // 2024 on an epoch clock: a double holds ns to about 0.24 us, within half a period.
  const int64_t t_a = 1'704'067'200'000'000'000;
  ArmingLog log({}, kRate);
  log.Add("", true);
  log.Resolve(t_a + 1'000'000, t_a);
  const int64_t ns = ArmingSecondsToNs(log.live()[0].t_s);
  EXPECT_GT(ns, t_a);
  EXPECT_LE(ns, t_a + 1'000'000);
}

}  // namespace
}  // namespace hotfire::server
