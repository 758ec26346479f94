// EventLog: a session's alarm events (RAISED, CLEARED, ACKNOWLEDGED) with their ids, the
// episodes they belong to and the acknowledgement rules.
//
// Ids: 1, 2, 3... in the order events are made, whatever their kind, never reused (a resume
// names the last id it received). An episode is per detector and direction: CLEARED and
// ACKNOWLEDGED carry the id of the episode's RAISED event in episode_event_id. Only a RAISED
// event can be acknowledged (again: each acknowledgement is an event of its own).
//
// Bounded: the newest `max_events` events are held (0 or less: none); an older one is gone for
// a resume (OUT_OF_RANGE) and an acknowledgement (NOT_FOUND, "no longer held"), and its id stays
// used. Times: start_ns / end_ns / decided_ns on the sample clock (ns), `time` the wall clock.
//
// Value type; not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_EVENT_LOG_H_
#define HOTFIRE_SERVER_EVENT_LOG_H_

#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/detector_output.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

class EventLog {
 public:
  // `detectors`: name and flags of each detector, in the configuration's order (an engine
  // event's detector index points into it).
  EventLog(std::vector<v1::DetectorInfo> detectors, int64_t max_events);

  // The engine's event as the next event, decided on the sample `decided_sequence`; a RAISED
  // opens the episode of its detector and direction, a CLEARED names and ends it. Held.
  v1::AlarmEvent AddFromEngine(const AlarmEvent& engine_event, int64_t decided_sequence, absl::Time now);

  // The held RAISED event `id`, for an acknowledgement: NOT_FOUND if no event has that id or it
  // is no longer held; INVALID_ARGUMENT if it is not a RAISED event.
  absl::StatusOr<v1::AlarmEvent> RaisedForAcknowledge(uint64_t id) const;
  // The ACKNOWLEDGED event of `raised` (from RaisedForAcknowledge) as the next event, decided
  // after the last processed sample (`decided_ns`, `decided_sequence`). Held.
  v1::AlarmEvent AddAcknowledged(const v1::AlarmEvent& raised, const v1::Acknowledge& ack, int64_t decided_ns,
                                 int64_t decided_sequence, absl::Time now);

  // Whether a client that received every event through `received_id` can be sent the rest:
  // INVALID_ARGUMENT if it claims an id never made, OUT_OF_RANGE if events after it are no
  // longer held (the message says which ids are).
  absl::Status CheckResume(uint64_t received_id) const;

  // Held events, oldest first, in id order.
  const std::deque<v1::AlarmEvent>& held() const { return held_; }
  uint64_t last_id() const { return next_id_ - 1; }  // 0: none made yet
  int64_t open_alarms() const { return raised_ - cleared_; }  // episodes raised and not cleared
  size_t ApproximateBytes() const { return held_.size() * (sizeof(v1::AlarmEvent) + 64); }

 private:
  void Hold(const v1::AlarmEvent& event);

  const std::vector<v1::DetectorInfo> detectors_;
  const int64_t max_events_;
  std::deque<v1::AlarmEvent> held_;
  uint64_t next_id_ = 1;
  std::vector<std::array<uint64_t, 2>> open_raised_;  // per detector and direction: the open RAISED id, or 0
  int64_t raised_ = 0;
  int64_t cleared_ = 0;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_EVENT_LOG_H_
