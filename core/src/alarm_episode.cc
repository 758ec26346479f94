#include "hotfire/alarm_episode.h"

#include <cstdint>
#include <vector>

namespace hotfire {

EpisodeTracker::EpisodeTracker(int detector, FlagDirection direction, int64_t merge_gap_ns)
    : detector_(detector), direction_(direction), merge_gap_ns_(merge_gap_ns) {}

void EpisodeTracker::Raise(int64_t t_ns, std::vector<AlarmEvent>* events) {
  in_episode_ = true;
  start_ns_ = t_ns;
  events->push_back(AlarmEvent{AlarmEvent::Kind::kRaised, detector_, direction_, t_ns, t_ns, t_ns});
}

void EpisodeTracker::Finish(int64_t t_ns, std::vector<AlarmEvent>* events) {
  if (in_episode_) Clear(t_ns, events);
}

void EpisodeTracker::Clear(int64_t decided_ns, std::vector<AlarmEvent>* events) {
  events->push_back(AlarmEvent{AlarmEvent::Kind::kCleared, detector_, direction_, start_ns_,
                               last_flagged_ns_, decided_ns});
  in_episode_ = false;
}

}  // namespace hotfire
