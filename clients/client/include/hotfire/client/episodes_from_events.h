// The alarm episodes of a run from the service's AlarmEvents, as `hotfire detect` writes them to
// episodes.csv: one episode per CLEARED event (detector name, direction, physical flag name,
// first and last flagged sample), in event order, then stably sorted by start time. Given the
// events of a whole run (RunSummary.alarms), the file equals detect's byte for byte.
//
// Free function; thread-compatible.
#ifndef HOTFIRE_CLIENT_EPISODES_FROM_EVENTS_H_
#define HOTFIRE_CLIENT_EPISODES_FROM_EVENTS_H_

#include <vector>

#include "hotfire/formats/episodes_csv.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

// RAISED and ACKNOWLEDGED events are skipped; a CLEARED event with an unknown direction too.
std::vector<formats::AlarmEpisode> EpisodesFromEvents(const std::vector<v1::AlarmEvent>& events);

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_EPISODES_FROM_EVENTS_H_
