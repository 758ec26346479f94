#include "hotfire/client/episodes_from_events.h"

#include <algorithm>

namespace hotfire::client {

std::vector<formats::AlarmEpisode> EpisodesFromEvents(const std::vector<v1::AlarmEvent>& events) {
  std::vector<formats::AlarmEpisode> episodes;
  for (const v1::AlarmEvent& e : events) {
    if (e.kind() != v1::AlarmEvent::KIND_CLEARED) continue;
    FlagDirection direction;
    if (e.direction() == v1::AlarmEvent::DIRECTION_S1) {
      direction = FlagDirection::kS1;
    } else if (e.direction() == v1::AlarmEvent::DIRECTION_S2) {
      direction = FlagDirection::kS2;
    } else {
      continue;
    }
    episodes.push_back({e.detector_name(), direction, e.flag(), e.start_ns(), e.end_ns()});
  }
  // The same order as `hotfire detect`: events in the order the engine decided them, then by start.
  std::stable_sort(episodes.begin(), episodes.end(),
                   [](const formats::AlarmEpisode& a, const formats::AlarmEpisode& b) { return a.start_ns < b.start_ns; });
  return episodes;
}

}  // namespace hotfire::client
