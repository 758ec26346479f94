#include "hotfire/client/alarm_ledger.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace hotfire::client {

AlarmLedger::Key AlarmLedger::KeyOf(const v1::AlarmEvent& event) {
  const bool ack = event.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED;
  return Key{static_cast<int>(event.kind()), event.detector(), static_cast<int>(event.direction()), event.start_ns(),
             ack ? event.acknowledged_by() : "", ack ? event.note() : ""};
}

AlarmLedger::Episode AlarmLedger::EpisodeOf(const v1::AlarmEvent& event) {
  return Episode{event.detector(), static_cast<int>(event.direction()), event.start_ns()};
}

void AlarmLedger::BeginSession() {
  ++sessions_;
  raised_in_session_.clear();
  last_session_event_id_ = 0;
}

std::optional<v1::AlarmEvent> AlarmLedger::Admit(const v1::AlarmEvent& event) {
  last_session_event_id_ = std::max(last_session_event_id_, event.id());
  const Episode episode = EpisodeOf(event);
  const bool ack = event.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED;
  if (event.kind() == v1::AlarmEvent::KIND_RAISED) raised_in_session_[episode] = event.id();
  if (ack) {
    // Made in this session (again, or for the first time by whoever made it).
    auto it = std::find_if(acks_.begin(), acks_.end(), [&](const Ack& a) {
      return a.episode == episode && a.by == event.acknowledged_by() && a.note == event.note();
    });
    if (it == acks_.end()) {
      acks_.push_back(Ack{episode, event.acknowledged_by(), event.note(), sessions_});
    } else {
      it->made_in_session = sessions_;
    }
  }
  const Key key = KeyOf(event);
  if (delivered_.contains(key)) {
    ++suppressed_;
    return std::nullopt;
  }
  v1::AlarmEvent out = event;
  // The first session's ids are the run's; a later session's new events continue after them.
  const uint64_t run_id = sessions_ == 0 ? std::max(event.id(), last_run_id_ + 1) : last_run_id_ + 1;
  last_run_id_ = run_id;
  out.set_id(run_id);
  if (event.episode_event_id() != 0) {
    auto raised = raised_run_id_.find(episode);
    out.set_episode_event_id(raised == raised_run_id_.end() ? 0 : raised->second);
  }
  delivered_[key] = run_id;
  if (event.kind() == v1::AlarmEvent::KIND_RAISED) {
    raised_by_run_id_[run_id] = episode;
    raised_run_id_[episode] = run_id;
  }
  return out;
}

std::vector<v1::Acknowledge> AlarmLedger::TakeAcksFor(const v1::AlarmEvent& raised) {
  std::vector<v1::Acknowledge> due;
  if (raised.kind() != v1::AlarmEvent::KIND_RAISED) return due;
  const Episode episode = EpisodeOf(raised);
  for (Ack& a : acks_) {
    if (a.episode != episode || a.made_in_session == sessions_) continue;
    a.made_in_session = sessions_;
    v1::Acknowledge& ack = due.emplace_back();
    ack.set_event_id(raised.id());
    ack.set_by(a.by);
    ack.set_note(a.note);
  }
  return due;
}

absl::StatusOr<std::optional<v1::Acknowledge>> AlarmLedger::Want(uint64_t run_event_id, const std::string& by,
                                                                 const std::string& note) {
  auto raised = raised_by_run_id_.find(run_event_id);
  if (raised == raised_by_run_id_.end()) {
    return absl::NotFoundError(absl::StrCat("event ", run_event_id, " is no RAISED event of this run"));
  }
  Ack& wanted = acks_.emplace_back(Ack{raised->second, by, note, -1});
  auto in_session = raised_in_session_.find(raised->second);
  if (in_session == raised_in_session_.end()) return std::optional<v1::Acknowledge>();
  wanted.made_in_session = sessions_;
  v1::Acknowledge ack;
  ack.set_event_id(in_session->second);
  ack.set_by(by);
  ack.set_note(note);
  return std::optional<v1::Acknowledge>(std::move(ack));
}

absl::StatusOr<uint64_t> AlarmLedger::SessionEventId(uint64_t run_event_id) const {
  auto raised = raised_by_run_id_.find(run_event_id);
  if (raised == raised_by_run_id_.end()) {
    return absl::NotFoundError(absl::StrCat("event ", run_event_id, " is no RAISED event of this run"));
  }
  auto in_session = raised_in_session_.find(raised->second);
  if (in_session == raised_in_session_.end()) {
    return absl::FailedPreconditionError(absl::StrCat("event ", run_event_id,
                                                      " is not raised yet in the run's new session"));
  }
  return in_session->second;
}

}  // namespace hotfire::client
