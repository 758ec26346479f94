#include "hotfire/server/event_log.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/server/proto_time.h"

namespace hotfire::server {
namespace {

v1::AlarmEvent::Direction DirectionToProto(FlagDirection direction) {
  return direction == FlagDirection::kS1 ? v1::AlarmEvent::DIRECTION_S1 : v1::AlarmEvent::DIRECTION_S2;
}

}  // namespace

EventLog::EventLog(std::vector<v1::DetectorInfo> detectors, int64_t max_events)
    : detectors_(std::move(detectors)), max_events_(max_events), open_raised_(detectors_.size(), {0, 0}) {}

void EventLog::Hold(const v1::AlarmEvent& event) {
  if (max_events_ <= 0) return;
  held_.push_back(event);
  while (static_cast<int64_t>(held_.size()) > max_events_) held_.pop_front();
}

v1::AlarmEvent EventLog::AddFromEngine(const AlarmEvent& e, int64_t decided_sequence, absl::Time now) {
  const v1::DetectorInfo& detector = detectors_[static_cast<size_t>(e.detector)];
  v1::AlarmEvent event;
  event.set_id(next_id_++);
  event.set_detector(e.detector);
  event.set_detector_name(detector.name());
  event.set_direction(DirectionToProto(e.direction));
  event.set_flag(e.direction == FlagDirection::kS1 ? detector.s1_flag() : detector.s2_flag());
  event.set_start_ns(e.start_ns);
  event.set_end_ns(e.end_ns);
  event.set_decided_ns(e.decided_ns);
  event.set_decided_sequence(decided_sequence);
  *event.mutable_time() = TimestampFromTime(now);
  uint64_t& raised = open_raised_[static_cast<size_t>(e.detector)][e.direction == FlagDirection::kS1 ? 0 : 1];
  if (e.kind == AlarmEvent::Kind::kRaised) {
    event.set_kind(v1::AlarmEvent::KIND_RAISED);
    raised = event.id();
    ++raised_;
  } else {
    event.set_kind(v1::AlarmEvent::KIND_CLEARED);
    event.set_episode_event_id(raised);
    raised = 0;
    ++cleared_;
  }
  Hold(event);
  return event;
}

absl::StatusOr<v1::AlarmEvent> EventLog::RaisedForAcknowledge(uint64_t id) const {
  if (id == 0 || id >= next_id_) return absl::NotFoundError(absl::StrCat("event ", id, " not found"));
  if (held_.empty() || id < held_.front().id()) {
    return absl::NotFoundError(
        absl::StrCat("event ", id, " is no longer held (limit max_events_per_session=", max_events_, ")"));
  }
  const v1::AlarmEvent& raised = held_[id - held_.front().id()];
  if (raised.kind() != v1::AlarmEvent::KIND_RAISED) {
    return absl::InvalidArgumentError(absl::StrCat("event ", id, " is not a RAISED event (",
                                                   v1::AlarmEvent::Kind_Name(raised.kind()),
                                                   "); acknowledge the episode's RAISED event"));
  }
  return raised;
}

v1::AlarmEvent EventLog::AddAcknowledged(const v1::AlarmEvent& raised, const v1::Acknowledge& ack, int64_t decided_ns,
                                         int64_t decided_sequence, absl::Time now) {
  v1::AlarmEvent event;
  event.set_id(next_id_++);
  event.set_kind(v1::AlarmEvent::KIND_ACKNOWLEDGED);
  event.set_detector(raised.detector());
  event.set_detector_name(raised.detector_name());
  event.set_direction(raised.direction());
  event.set_flag(raised.flag());
  event.set_start_ns(raised.start_ns());
  event.set_end_ns(raised.start_ns());
  event.set_decided_ns(decided_ns);
  event.set_decided_sequence(decided_sequence);
  event.set_episode_event_id(raised.id());
  event.set_acknowledged_by(ack.by());
  event.set_note(ack.note());
  *event.mutable_time() = TimestampFromTime(now);
  Hold(event);
  return event;
}

absl::Status EventLog::CheckResume(uint64_t received_id) const {
  const uint64_t last = last_id();
  if (received_id > last) {
    return absl::InvalidArgumentError(
        absl::StrCat("client claims events through id ", received_id, " but the session's last event is ", last));
  }
  const uint64_t first_held = held_.empty() ? next_id_ : held_.front().id();
  if (received_id < last && received_id + 1 < first_held) {
    return absl::OutOfRangeError(absl::StrCat("events after id ", received_id,
                                              " are no longer held; the session holds ids ", first_held, "..", last,
                                              " (limit max_events_per_session=", max_events_, ")"));
  }
  return absl::OkStatus();
}

}  // namespace hotfire::server
