#include "hotfire/client/episodes_from_events.h"

#include <vector>

#include <gtest/gtest.h>

namespace hotfire::client {
namespace {

v1::AlarmEvent Event(uint64_t id, v1::AlarmEvent::Kind kind, const std::string& detector,
                     v1::AlarmEvent::Direction direction, int64_t start, int64_t end) {
  v1::AlarmEvent e;
  e.set_id(id);
  e.set_kind(kind);
  e.set_detector_name(detector);
  e.set_direction(direction);
  e.set_flag(direction == v1::AlarmEvent::DIRECTION_S1 ? detector + "_high" : detector + "_low");
  e.set_start_ns(start);
  e.set_end_ns(end);
  return e;
}

TEST(EpisodesFromEventsTest, OneEpisodePerClearedEventSortedStablyByStart) {
  using K = v1::AlarmEvent;
  const std::vector<v1::AlarmEvent> events = {
      Event(1, K::KIND_RAISED, "b", K::DIRECTION_S1, 500, 500),
      Event(2, K::KIND_RAISED, "a", K::DIRECTION_S2, 100, 100),
      Event(3, K::KIND_CLEARED, "b", K::DIRECTION_S1, 500, 900),
      Event(4, K::KIND_ACKNOWLEDGED, "a", K::DIRECTION_S2, 100, 100),
      Event(5, K::KIND_CLEARED, "a", K::DIRECTION_S2, 100, 1000),
      Event(6, K::KIND_CLEARED, "c", K::DIRECTION_S1, 500, 700),  // same start as b's: stays after it
      Event(7, K::KIND_CLEARED, "d", K::DIRECTION_UNSPECIFIED, 50, 60),
  };
  const std::vector<formats::AlarmEpisode> episodes = EpisodesFromEvents(events);
  const std::vector<formats::AlarmEpisode> expected = {
      {"a", FlagDirection::kS2, "a_low", 100, 1000},
      {"b", FlagDirection::kS1, "b_high", 500, 900},
      {"c", FlagDirection::kS1, "c_high", 500, 700},
  };
  EXPECT_EQ(episodes, expected);
}

TEST(EpisodesFromEventsTest, NoClearedEventNoEpisode) {
  EXPECT_TRUE(EpisodesFromEvents({}).empty());
  EXPECT_TRUE(EpisodesFromEvents({Event(1, v1::AlarmEvent::KIND_RAISED, "a", v1::AlarmEvent::DIRECTION_S1, 1, 1)}).empty());
}

}  // namespace
}  // namespace hotfire::client
