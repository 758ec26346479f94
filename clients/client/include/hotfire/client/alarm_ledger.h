// AlarmLedger: the alarm events a kept run has delivered to its handler, across the sessions the
// run went through (KeptRun: a run re-created on another instance after its session was lost).
//
// A new session fed the same samples raises the same alarms again, with the same detector,
// direction and start (the detectors are deterministic), but under its own event ids, which
// also shift with the acknowledgements. So an event is known by its key (kind, detector,
// direction, start_ns; for an acknowledgement also who and the note), and:
//   - Admit passes on an event whose key was not delivered before, renumbered in the run's own
//     ids (the first session's ids as they are, then on from the highest delivered), with its
//     episode_event_id translated; an event delivered before returns nullopt (suppressed);
//   - the acknowledgements of the run (delivered ACKNOWLEDGED events, whoever made them, and
//     those asked for through Want that have not come back yet) are handed out again, once per
//     session, when that session raises their episode (TakeAcksFor), so that the new session's
//     record holds them too;
//   - SessionEventId maps a run event id (what the handler saw) to the current session's id of
//     the same RAISED event, to acknowledge it there.
//
// Not thread-safe (KeptRun holds its mutex around it).
#ifndef HOTFIRE_CLIENT_ALARM_LEDGER_H_
#define HOTFIRE_CLIENT_ALARM_LEDGER_H_

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

class AlarmLedger {
 public:
  // An episode: detector index, direction, first flagged sample.
  using Episode = std::tuple<int32_t, int, int64_t>;

  // The run's next session: its events are matched against what was delivered; the run's
  // acknowledgements become due again for it.
  void BeginSession();

  // An event of the current session, as the handler should see it, or nullopt (delivered before).
  std::optional<v1::AlarmEvent> Admit(const v1::AlarmEvent& event);

  // The acknowledgements of `raised` (a RAISED event of the current session, in its ids) not yet
  // made in this session, with event_id set to its id there. Each is handed out once per session.
  std::vector<v1::Acknowledge> TakeAcksFor(const v1::AlarmEvent& raised);

  // The caller acknowledges the run's RAISED event `run_event_id`: remembered, so that it is made
  // again in later sessions (and in this one once it raises the episode, after a restart). The
  // Acknowledge to send now, in the current session's ids, when this session has raised it;
  // nullopt when it waits for the raise. NOT_FOUND for an id that is no RAISED event the run
  // delivered.
  absl::StatusOr<std::optional<v1::Acknowledge>> Want(uint64_t run_event_id, const std::string& by,
                                                      const std::string& note);

  // The current session's id of the run's RAISED event `run_event_id`: NOT_FOUND for an id that is
  // no RAISED event the run delivered; FAILED_PRECONDITION while the current session has not
  // raised it yet (it will, as its samples are sent again: the acknowledgement waits for it).
  absl::StatusOr<uint64_t> SessionEventId(uint64_t run_event_id) const;

  int sessions() const { return sessions_; }
  int64_t suppressed() const { return suppressed_; }
  uint64_t last_session_event_id() const { return last_session_event_id_; }

 private:
  using Key = std::tuple<int, int32_t, int, int64_t, std::string, std::string>;
  struct Ack {
    Episode episode;
    std::string by;
    std::string note;
    int made_in_session = -1;  // the last session it was handed out for (or came back from)
  };
  static Key KeyOf(const v1::AlarmEvent& event);
  static Episode EpisodeOf(const v1::AlarmEvent& event);

  int sessions_ = 0;  // sessions begun after the first
  std::map<Key, uint64_t> delivered_;                  // key -> run event id
  std::map<uint64_t, Episode> raised_by_run_id_;       // run id of a RAISED event -> its episode
  std::map<Episode, uint64_t> raised_in_session_;      // this session's RAISED ids
  std::map<Episode, uint64_t> raised_run_id_;          // episode -> run id of its RAISED event
  std::vector<Ack> acks_;
  uint64_t last_run_id_ = 0;
  uint64_t last_session_event_id_ = 0;
  int64_t suppressed_ = 0;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_ALARM_LEDGER_H_
