// The group detector (k-of-n within a coincidence window) against a naive count, through the
// public RunMonitor API, and its state and validation rules.
#include "hotfire/group_vote.h"

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/run_monitor.h"

namespace hotfire {
namespace {

constexpr int64_t kMs = 1'000'000;

// A member whose flag is exactly "r > 0.5": fixed delta 0.5 and Page's CUSUM restarting after
// every flagged sample with lambda tiny, so S1 = r - 0.5 > 0.5 * lambda iff r > 0.5 (for r <= 1).
DetectorConfig ThresholdMember(const std::string& name, const std::string& channel) {
  DetectorConfig d;
  d.name = name;
  d.kind = PassthroughResidualConfig{channel};
  d.delta.method = DeltaMethod::kFixed;
  d.delta.fixed_delta = 0.5;
  d.cusum.lambda = 1e-9;
  d.cusum.restart_after_detection = true;
  return d;
}

DetectorConfig Group(const std::string& name, std::vector<std::string> members, int k, int64_t window) {
  DetectorConfig d;
  d.name = name;
  d.kind = GroupConfig{std::move(members), k, window};
  return d;
}

RunConfig MembersRun(int members, std::vector<DetectorConfig> groups) {
  RunConfig config;
  config.run_id = "group";
  for (int m = 0; m < members; ++m) {
    const std::string c = "c" + std::to_string(m);
    config.channels.push_back({c, "", false, ChannelRole::kOther});
    config.detectors.push_back(ThresholdMember("m" + std::to_string(m), c));
  }
  for (DetectorConfig& g : groups) config.detectors.push_back(std::move(g));
  return config;
}

struct Param {
  int k;
  int64_t window;
  uint64_t seed;
};

class GroupVoteNaiveTest : public ::testing::TestWithParam<Param> {};

// Random 0/1 member inputs (the CUSUM restart makes the member's flag equal its input); the
// group's flag is compared with a naive recount over the window for every sample.
TEST_P(GroupVoteNaiveTest, FlagEqualsNaiveKOfNCountOverTheWindow) {
  const Param p = GetParam();
  constexpr int kMembers = 4;
  absl::StatusOr<RunMonitor> monitor =
      RunMonitor::Create(MembersRun(kMembers, {Group("g", {"m0", "m1", "m2", "m3"}, p.k, p.window)}));
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  std::mt19937_64 rng(p.seed);
  std::bernoulli_distribution flag(0.15);
  std::vector<std::vector<int>> history;  // per sample, per member: input up
  std::vector<DetectorOutput> outputs(kMembers + 1);
  std::vector<AlarmEvent> events;
  int64_t flagged = 0;
  for (int i = 0; i < 3000; ++i) {
    std::vector<double> raw(kMembers);
    std::vector<int> up(kMembers);
    for (int m = 0; m < kMembers; ++m) {
      up[m] = flag(rng) ? 1 : 0;
      raw[m] = up[m] ? 1.0 : 0.0;
    }
    history.push_back(up);
    monitor->Step((i + 1) * kMs, raw, outputs, &events);
    int count = 0;
    for (int m = 0; m < kMembers; ++m) {
      bool any = false;
      for (int64_t j = 0; j < p.window && j <= i; ++j) any = any || history[i - j][m] == 1;
      count += any;
    }
    ASSERT_EQ(outputs[kMembers].flag_s1, count >= p.k) << "sample " << i;
    ASSERT_EQ(outputs[kMembers].residual, count) << "sample " << i;
    ASSERT_FALSE(outputs[kMembers].flag_s2);
    ASSERT_EQ(outputs[kMembers].state, DetectorState::kMonitoring);
    flagged += outputs[kMembers].flag_s1;
  }
  EXPECT_GT(flagged, 0);  // the sweep exercises both outcomes
  EXPECT_LT(flagged, 3000);
}

INSTANTIATE_TEST_SUITE_P(KAndWindows, GroupVoteNaiveTest,
                         ::testing::Values(Param{1, 1, 1}, Param{2, 1, 2}, Param{2, 5, 3}, Param{3, 10, 4},
                                           Param{4, 25, 5}, Param{1, 40, 6}));

TEST(GroupVoteTest, OrOfTwoRaisesOneEpisodeSpanningBothMembers) {
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(MembersRun(2, {Group("any", {"m0", "m1"}, 1, 1)}));
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  // m0 up on samples 10-14, m1 on 13-19: the OR is up 10-19, one episode.
  std::vector<DetectorOutput> out(3);
  std::vector<AlarmEvent> events;
  for (int i = 0; i < 30; ++i) {
    const double a = (i >= 10 && i <= 14) ? 1.0 : 0.0;
    const double b = (i >= 13 && i <= 19) ? 1.0 : 0.0;
    monitor->Step(i * kMs, std::vector<double>{a, b}, out, &events);
  }
  std::vector<AlarmEvent> group_events;
  for (const AlarmEvent& e : events) {
    if (e.detector == 2) group_events.push_back(e);
  }
  ASSERT_EQ(group_events.size(), 2u);
  EXPECT_EQ(group_events[0].kind, AlarmEvent::Kind::kRaised);
  EXPECT_EQ(group_events[0].start_ns, 10 * kMs);
  EXPECT_EQ(group_events[1].kind, AlarmEvent::Kind::kCleared);
  EXPECT_EQ(group_events[1].end_ns, 19 * kMs);
}

TEST(GroupVoteTest, ReportsAMembersWarmUpUnlessTheVoteIsAlreadyDecided) {
  RunConfig config = MembersRun(2, {Group("g", {"m0", "m1"}, 1, 1)});
  // m1 becomes a signal residual with a 5-sample rolling reference: warming up for 5 samples.
  config.detectors[1].kind = SignalResidualConfig{"c1", {ReferenceKind::kRollingMean, 5, 0}};
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(config);
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  std::vector<DetectorOutput> out(3);
  std::vector<AlarmEvent> events;
  monitor->Step(1 * kMs, std::vector<double>{0.0, 0.0}, out, &events);
  EXPECT_EQ(out[2].state, DetectorState::kWarmingUp);  // m1 blind: the group does not say "no fault"
  EXPECT_FALSE(out[2].flag_s1);
  monitor->Step(2 * kMs, std::vector<double>{1.0, 0.0}, out, &events);
  EXPECT_EQ(out[2].state, DetectorState::kMonitoring);  // m0 flagged: the OR is decided
  EXPECT_TRUE(out[2].flag_s1);
}

TEST(GroupVoteTest, DisarmedGroupRaisesNothing) {
  RunConfig config = MembersRun(1, {Group("g", {"m0"}, 1, 1)});
  config.arming = {{0, "g", false}};
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(config);
  ASSERT_TRUE(monitor.ok()) << monitor.status();
  std::vector<DetectorOutput> out(2);
  std::vector<AlarmEvent> events;
  monitor->Step(1 * kMs, std::vector<double>{1.0}, out, &events);
  EXPECT_TRUE(out[0].flag_s1);
  EXPECT_FALSE(out[1].flag_s1);
  EXPECT_EQ(out[1].state, DetectorState::kDisarmed);
}

TEST(GroupVoteTest, ValidationNamesTheField) {
  auto error = [](RunConfig config) { return RunMonitor::Create(std::move(config)).status(); };
  EXPECT_EQ(error(MembersRun(2, {Group("g", {"m0", "later"}, 1, 1)})).message(),
            "detectors[2].group.members[1]: no detector named 'later' before this one (a group sees only "
            "earlier detectors)");
  EXPECT_EQ(error(MembersRun(2, {Group("g", {"m0", "m0"}, 1, 1)})).message(),
            "detectors[2].group.members[1]: 'm0' is already members[0]");
  EXPECT_EQ(error(MembersRun(2, {Group("g", {"m0", "m1"}, 3, 1)})).message(),
            "detectors[2].group.k: must be in [1, 2] (the number of members), got 3");
  EXPECT_EQ(error(MembersRun(2, {Group("g", {"m0", "m1"}, 1, 0)})).message(),
            "detectors[2].group.coincidence_samples: must be in [1, 10000000], got 0");
  EXPECT_EQ(error(MembersRun(2, {Group("g", {}, 1, 1)})).message(), "detectors[2].group.members: a group needs at least one member");
  RunConfig self = MembersRun(1, {Group("g", {"g"}, 1, 1)});
  EXPECT_THAT(std::string(error(self).message()), ::testing::HasSubstr("no detector named 'g' before this one"));
}

}  // namespace
}  // namespace hotfire
