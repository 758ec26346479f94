#include "hotfire/alarm_episode.h"

#include <cstdint>
#include <tuple>
#include <vector>

#include "gtest/gtest.h"
#include "hotfire/detector_output.h"

namespace hotfire {
namespace {

using Kind = AlarmEvent::Kind;

void ExpectEvent(const AlarmEvent& event, Kind kind, int64_t start, int64_t end, int64_t decided) {
  EXPECT_EQ(event.kind, kind);
  EXPECT_EQ(event.start_ns, start);
  EXPECT_EQ(event.end_ns, end);
  EXPECT_EQ(event.decided_ns, decided);
}

bool SameEvent(const AlarmEvent& a, const AlarmEvent& b) {
  return a.kind == b.kind && a.detector == b.detector && a.direction == b.direction &&
         a.start_ns == b.start_ns && a.end_ns == b.end_ns && a.decided_ns == b.decided_ns;
}

TEST(EpisodeTrackerTest, WithoutGapClearsOnFirstUnflaggedSample) {
  EpisodeTracker tracker(3, FlagDirection::kS2, 0);
  std::vector<AlarmEvent> events;
  tracker.Step(1, false, &events);
  EXPECT_TRUE(events.empty());
  tracker.Step(2, true, &events);
  ASSERT_EQ(events.size(), 1u);
  ExpectEvent(events[0], Kind::kRaised, 2, 2, 2);
  EXPECT_EQ(events[0].detector, 3);
  EXPECT_EQ(events[0].direction, FlagDirection::kS2);
  EXPECT_TRUE(tracker.in_episode());
  tracker.Step(3, true, &events);
  EXPECT_EQ(events.size(), 1u);  // extended, no event
  tracker.Step(4, false, &events);
  ASSERT_EQ(events.size(), 2u);
  ExpectEvent(events[1], Kind::kCleared, 2, 3, 4);
  EXPECT_EQ(events[1].detector, 3);
  EXPECT_EQ(events[1].direction, FlagDirection::kS2);
  EXPECT_FALSE(tracker.in_episode());
  tracker.Step(5, true, &events);  // a new episode
  ASSERT_EQ(events.size(), 3u);
  ExpectEvent(events[2], Kind::kRaised, 5, 5, 5);
}

TEST(EpisodeTrackerTest, MergesRunsSeparatedByAtMostTheGap) {
  // Samples every 5 ns, gap 10 ns: flagged 0, 5; unflagged 10 (5 after), 15 (10 after: not more
  // than the gap); flagged 20 extends; unflagged 25, 30 (10 after 20), 35 (15 > 10): cleared.
  EpisodeTracker tracker(0, FlagDirection::kS1, 10);
  std::vector<AlarmEvent> events;
  const bool flags[] = {true, true, false, false, true, false, false, false, false};
  for (int i = 0; i < 9; ++i) {
    tracker.Step(5 * i, flags[i], &events);
    if (i == 6) {
      EXPECT_EQ(events.size(), 1u) << "still open at t=30";
    }
  }
  ASSERT_EQ(events.size(), 2u);
  ExpectEvent(events[0], Kind::kRaised, 0, 0, 0);
  ExpectEvent(events[1], Kind::kCleared, 0, 20, 35);
}

TEST(EpisodeTrackerTest, ClearsAsSoonAsTheGapIsExceeded) {
  EpisodeTracker tracker(0, FlagDirection::kS1, 10);
  std::vector<AlarmEvent> events;
  tracker.Step(100, true, &events);
  tracker.Step(110, false, &events);  // exactly the gap: still open
  EXPECT_TRUE(tracker.in_episode());
  tracker.Step(111, false, &events);  // 11 > 10
  ASSERT_EQ(events.size(), 2u);
  ExpectEvent(events[1], Kind::kCleared, 100, 100, 111);
}

TEST(EpisodeTrackerTest, UnevenSamplingJumpingPastTheGapClears) {
  EpisodeTracker tracker(1, FlagDirection::kS1, 1000);
  std::vector<AlarmEvent> events;
  tracker.Step(0, true, &events);
  tracker.Step(5000, false, &events);  // one late sample decides the end
  ASSERT_EQ(events.size(), 2u);
  ExpectEvent(events[1], Kind::kCleared, 0, 0, 5000);
}

TEST(EpisodeTrackerTest, FinishClearsAnOpenEpisodeOnce) {
  EpisodeTracker tracker(2, FlagDirection::kS1, 50);
  std::vector<AlarmEvent> events;
  tracker.Step(10, true, &events);
  tracker.Step(20, true, &events);
  tracker.Step(30, false, &events);  // within the gap: open
  tracker.Finish(40, &events);
  ASSERT_EQ(events.size(), 2u);
  ExpectEvent(events[1], Kind::kCleared, 10, 20, 40);
  EXPECT_FALSE(tracker.in_episode());
  tracker.Finish(50, &events);
  EXPECT_EQ(events.size(), 2u);
}

TEST(EpisodeTrackerTest, FinishWithoutEpisodeAddsNothing) {
  EpisodeTracker tracker(0, FlagDirection::kS1, 0);
  std::vector<AlarmEvent> events;
  for (int64_t t = 0; t < 10; ++t) tracker.Step(t, false, &events);
  tracker.Finish(10, &events);
  EXPECT_TRUE(events.empty());
}

TEST(EpisodeTrackerTest, AppendsToExistingEvents) {
  EpisodeTracker tracker(0, FlagDirection::kS1, 0);
  std::vector<AlarmEvent> events(2);  // the caller's earlier events are kept
  tracker.Step(7, true, &events);
  ASSERT_EQ(events.size(), 3u);
  ExpectEvent(events[2], Kind::kRaised, 7, 7, 7);
}

// Independent offline reference: find the maximal runs of flagged samples, merge a run into the
// previous episode when the last unflagged sample before it is within the gap of the episode's
// last flagged time (times increase, so that sample is the latest of the unflagged ones), then
// each episode is cleared at the first later unflagged sample beyond the gap, or at Finish.
std::vector<AlarmEvent> Reference(const std::vector<int64_t>& t, const std::vector<bool>& flagged,
                                  int64_t gap, int64_t finish_ns) {
  struct Episode {
    size_t first, last;
  };
  std::vector<Episode> episodes;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!flagged[i]) continue;
    size_t j = i;
    while (j + 1 < t.size() && flagged[j + 1]) ++j;
    if (!episodes.empty() && i > 0 && t[i - 1] - t[episodes.back().last] <= gap) {
      episodes.back().last = j;
    } else {
      episodes.push_back({i, j});
    }
    i = j;
  }
  std::vector<AlarmEvent> out;
  for (const Episode& e : episodes) {
    out.push_back(AlarmEvent{Kind::kRaised, 4, FlagDirection::kS1, t[e.first], t[e.first],
                             t[e.first]});
    int64_t decided = finish_ns;
    for (size_t k = e.last + 1; k < t.size(); ++k) {
      if (!flagged[k] && t[k] - t[e.last] > gap) {
        decided = t[k];
        break;
      }
    }
    out.push_back(
        AlarmEvent{Kind::kCleared, 4, FlagDirection::kS1, t[e.first], t[e.last], decided});
  }
  return out;
}

class EpisodeTrackerReferenceTest
    : public ::testing::TestWithParam<std::tuple<uint64_t, int64_t>> {};

TEST_P(EpisodeTrackerReferenceTest, MatchesOfflineRunMerging) {
  const auto [seed, gap] = GetParam();
  uint64_t state = seed;
  auto next = [&state]() {  // splitmix64
    uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  std::vector<int64_t> t;
  std::vector<bool> flagged;
  int64_t now = 0;
  bool flag = false;
  for (int i = 0; i < 5000; ++i) {
    now += 1 + static_cast<int64_t>(next() % 20);  // uneven sampling, 1..20 ns
    if (next() % 8 == 0) flag = !flag;             // runs of flags and of quiet samples
    t.push_back(now);
    flagged.push_back(flag);
  }
  EpisodeTracker tracker(4, FlagDirection::kS1, gap);
  std::vector<AlarmEvent> events;
  for (size_t i = 0; i < t.size(); ++i) tracker.Step(t[i], flagged[i], &events);
  tracker.Finish(now + 1, &events);
  const std::vector<AlarmEvent> expected = Reference(t, flagged, gap, now + 1);
  ASSERT_EQ(events.size(), expected.size());
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_TRUE(SameEvent(events[i], expected[i]))
        << "event " << i << ": got start " << events[i].start_ns << " end " << events[i].end_ns
        << " decided " << events[i].decided_ns << ", want start " << expected[i].start_ns
        << " end " << expected[i].end_ns << " decided " << expected[i].decided_ns;
  }
  EXPECT_GT(expected.size(), 2u);
}

INSTANTIATE_TEST_SUITE_P(SeedsAndGaps, EpisodeTrackerReferenceTest,
                         ::testing::Combine(::testing::Values(1u, 2u, 3u),
                                            ::testing::Values(0, 15, 60, 400)));

}  // namespace
}  // namespace hotfire
