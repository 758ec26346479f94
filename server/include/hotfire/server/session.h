// Session: one test run's detectors behind the service, with everything the streams need:
// sequence numbers, the replay buffer, the alarm events and their ids, arming and
// acknowledgements, the attached bench stream and the watchers.
//
// No gRPC here: requests and responses are the hotfire.v1 protobuf messages, and the streams are
// reached through the StreamSink / WatchSink interfaces, which the gRPC reactors implement. So
// everything a session decides is testable without a network.
//
// Determinism: the detectors' outputs are a pure function of the configuration and of the
// processed samples and controls in stream order (RunMonitor), whatever the batch sizes; a
// resent sample is never processed twice.
//
// Thread-safe: every public method takes the session's mutex. Sinks are called with that mutex
// held, so a sink must not block and must not call back into the session (lock order: session,
// then sink).
#ifndef HOTFIRE_SERVER_SESSION_H_
#define HOTFIRE_SERVER_SESSION_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/server/session_journal.h"
#include "hotfire/server/session_limits.h"
#include "hotfire/server/session_observer.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire {
class RunMonitor;  // run_monitor.h
}  // namespace hotfire

namespace hotfire::server {

// The attached bench stream, as the session sees it.
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  // Queues one message for the client. Never blocks, never fails (the reactor bounds its queue
  // by not reading while it is full).
  virtual void Send(v1::StreamResponse response) = 0;
  // Ends the stream with this status after what was queued (take-over: ABORTED; session closed
  // or expired: OK after a SESSION_CLOSED notice).
  virtual void End(absl::Status status) = 0;
};

// One dashboard watching the session.
class WatchSink {
 public:
  virtual ~WatchSink() = default;
  virtual void Send(v1::WatchResponse response) = 0;
  // Messages queued and not yet written: the session decimates a watcher further, then drops
  // it, when this grows (SessionLimits::watch_queue_*).
  virtual size_t Queued() const = 0;
  virtual void End(absl::Status status) = 0;
};

// Who did something, for the log and the run's record.
struct Caller {
  std::string tenant;
  std::string label;       // token label
  std::string request_id;  // for the structured log
};

class Session {
 public:
  // Validates the request (run_id, record, configuration through RunConfigFromProto and
  // RunMonitor::Create, and `limits`: channels, detectors, theta, strings) with errors naming the
  // field: INVALID_ARGUMENT, or RESOURCE_EXHAUSTED for a limit ("detectors: 70 exceeds the limit
  // of 64"). `session_id` is chosen by the registry.
  static absl::StatusOr<std::unique_ptr<Session>> Create(std::string session_id, std::string tenant,
                                                         const v1::CreateSessionRequest& request,
                                                         const SessionLimits& limits, absl::Time now);

  // Whether `request` is the one this session was created with (idempotent create): same run_id,
  // same record, same configuration (compared by their deterministic serialisation).
  bool SameRequest(const v1::CreateSessionRequest& request) const;

  // Attaches a bench stream. Ends a previous stream with ABORTED ("taken over by a new
  // attach"). Sends, through `sink`, Attached, then the outputs (or changes) of the processed
  // samples after attach.received_outputs_through and the events after
  // attach.received_event_id, then live traffic. Errors (nothing sent): FAILED_PRECONDITION if
  // the session is not open; OUT_OF_RANGE if what the client asks for is no longer held (the
  // message says which sequence numbers or event ids are); INVALID_ARGUMENT if it asks for
  // outputs or events the session never produced. Returns the attachment id to pass back.
  absl::StatusOr<uint64_t> Attach(const v1::Attach& attach, StreamSink* sink, const Caller& caller,
                                  absl::Time now);
  // The stream ended (broken or finished). Only the current attachment detaches.
  void Detach(uint64_t attachment);

  // One batch from the attached stream. Sends, through the sink: outputs (or changes), events,
  // then an Acknowledgement; or a BatchRejected (the stream stays up). Returns ABORTED if
  // `attachment` is no longer the current one (taken over), FAILED_PRECONDITION if closed.
  // Steps the whole batch before it returns.
  absl::Status ProcessBatch(uint64_t attachment, const v1::SampleBatch& batch, absl::Time now);
  // The same, a bounded slice at a time (SessionLimits::slice_detector_steps), for a caller that
  // must not hold its thread for a whole batch (the stream reactor). The batch is checked,
  // journaled and answered exactly as by ProcessBatch, but only its first slice is stepped here:
  // true means some is left, and ContinueBatch steps the next slice (until it returns false).
  // Outputs and events go out slice by slice, in order; the Acknowledgement once, after the last
  // slice. Any other input (a batch, a control, an acknowledgement, an attach, a watcher, close)
  // first steps what is left, so the order of inputs is always the journal's and the outputs
  // are those of ProcessBatch, bit for bit. Errors as ProcessBatch's.
  absl::StatusOr<bool> StartBatch(uint64_t attachment, v1::SampleBatch batch, absl::Time now);
  // Steps the next slice of the batch StartBatch left; true while some is still left. False (and
  // nothing done) when none is pending: another input finished it meanwhile.
  bool ContinueBatch();
  bool batch_pending() const;
  // Controls from the stream: answered with a ControlResult through the sink (an unknown
  // detector or event id is ok = false with a message; the stream stays up).
  absl::Status ApplyArm(uint64_t attachment, const v1::Arm& arm, const Caller& caller, absl::Time now);
  absl::Status ApplyAcknowledge(uint64_t attachment, const v1::Acknowledge& ack, const Caller& caller,
                                absl::Time now);
  // An acknowledgement out of band (AcknowledgeAlarm): NOT_FOUND for an unknown event id,
  // INVALID_ARGUMENT if it is not a RAISED event or `by` is empty or too long. Returns the
  // ACKNOWLEDGED event, which also goes to the stream and the watchers.
  absl::StatusOr<v1::AlarmEvent> Acknowledge(const v1::Acknowledge& ack, const Caller& caller, absl::Time now);

  // Closes the run (state CLOSED, or EXPIRED / ABANDONED): finishes the detectors (open
  // episodes end), tells the stream and the watchers (notice, then End), releases the detectors
  // and buffers, keeps the summary. Closing again returns the same summary.
  v1::RunSummary Close(v1::SessionState state, std::string reason, absl::Time now);

  // Watchers. Sends the Session, then the history asked for, then live traffic, decimated to
  // request.max_points_per_second (min/max kept, every change and event exact). A watcher whose
  // queue grows past the limits is decimated further (KIND_DECIMATED), then dropped
  // (KIND_DROPPED, End with RESOURCE_EXHAUSTED). RESOURCE_EXHAUSTED past max watchers;
  // INVALID_ARGUMENT for a bad rate or history. Returns the watcher id.
  absl::StatusOr<uint64_t> AddWatcher(const v1::WatchRequest& request, WatchSink* sink, absl::Time now);
  void RemoveWatcher(uint64_t watcher);

  // Tells the stream and the watchers that the server drains (Notice / WatchNotice DRAINING).
  void NotifyDraining(absl::Time deadline);

  v1::Session Snapshot() const;
  v1::RunSummary Summary() const;
  v1::RunExport Export(const std::string& build_version) const;

  const std::string& session_id() const { return session_id_; }
  const std::string& tenant() const { return tenant_; }
  const std::string& run_id() const;
  const std::string& bench() const;  // the run record's bench
  absl::Time create_time() const;
  v1::SessionState state() const;
  // Whether state() is OPEN, without the session's mutex (an atomic mirror, set where the state
  // changes): the registry reads it for every session at every create, and must not wait there
  // behind a batch being stepped.
  bool open() const;
  absl::Time last_activity() const;  // create, attach, batch or control
  absl::Time close_time() const;     // InfiniteFuture while open
  int detector_count() const;
  double sample_rate_hz() const;  // the configuration's declared (nominal) rate, Hz
  // Memory held now (monitor, buffers), for the memory-per-session figure; approximate.
  size_t ApproximateBytes() const;

  // Monitoring. The observer (set once, by the registry, before the session is shared) hears of
  // every batch, rejection, attach and the close (session_observer.h); it is released at close.
  void SetObserver(std::unique_ptr<SessionObserver> observer);

  // Durability (hotfired --data_dir, docs/durability.md). Set once, by the registry, before the
  // session is shared: every input that changes the session is appended to it before it takes
  // effect, and an input it cannot store is refused (session_journal.h). Released at close.
  // With a group-commit journal (--fsync batch) the stream's answers about a record wait until
  // the record is on disk; an attach, an out-of-band acknowledgement and close wait for the
  // disk themselves.
  void SetJournal(std::unique_ptr<SessionJournal> journal);
  // Rebuilds a session from its journal's records (the first is its create) by feeding every
  // input back through the code that accepted it live, with no stream and no watcher: the same
  // outputs held for resume, sequence numbers, events and their ids, acknowledgements, arming
  // and close (the engine is deterministic). DATA_LOSS naming the record when the records do
  // not make a session; Create's errors when the create no longer passes (limits changed). An
  // open session's idle time starts at `now`. No journal is set: the caller sets it.
  static absl::StatusOr<std::unique_ptr<Session>> Recover(std::span<const v1::SessionLogRecord> records,
                                                          const SessionLimits& limits, absl::Time now);
  // The run archive (hotfired --data_dir, docs/archive.md) holds this closed run now, so the
  // registry may forget it after its retention. Set by the housekeeper; never unset.
  void MarkArchived() { archived_.store(true, std::memory_order_release); }
  bool archived() const { return archived_.load(std::memory_order_acquire); }
  // The server instance holding the session, reported in Snapshot (set once, by the registry,
  // before the session is shared).
  void SetInstance(std::string instance);
  std::vector<std::string> detector_kinds() const;  // "signal", "rls", "ekf", ... per detector
  // What a periodic collector needs to judge the stream, without a Snapshot's copies.
  struct StreamActivity {
    bool open = false;
    bool attached = false;
    absl::Time last_activity;      // create, attach, batch or control
    int64_t samples_processed = 0;
    int64_t first_t_ns = 0;        // first and last processed sample (samples_processed > 0)
    int64_t last_t_ns = 0;
    double declared_rate_hz = 0;   // the configuration's sample_rate_hz
  };
  StreamActivity Activity() const;

  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

 private:
  // The parts (docs/design.md, "The session"): what never changes after creation (the request,
  // its core configuration, the detectors' infos, the limits) is the const Definition, read
  // without the lock; everything else is State, behind mu_, which composes the event log
  // (event_log.h), the arming log (arming_log.h), the stream attachment and resume cursor
  // (stream_attachment.h), the watchers (watcher_set.h), the batch observer (batch_observer.h),
  // the detectors, the replay buffer and the journal with its reply gate (reply_gate.h). The
  // create request is checked by create_request_validation.h.
  struct Definition;
  struct State;
  Session(std::unique_ptr<const Definition> definition, RunMonitor monitor, absl::Time now);

  const std::string session_id_;
  const std::string tenant_;
  // The journal's group-commit report, from the store's syncer thread (session_journal.h).
  void OnJournalSynced(uint64_t through, const absl::Status& status) ABSL_LOCKS_EXCLUDED(mu_);

  const std::unique_ptr<const Definition> definition_;
  mutable absl::Mutex mu_;
  const std::unique_ptr<State> state_ ABSL_PT_GUARDED_BY(mu_);
  std::atomic<bool> archived_{false};
  std::atomic<bool> open_{true};  // state_->state == OPEN; written under mu_ by Close and Recover
  // How the journal's syncer reaches this session: null once it is destroyed. Lock order: the
  // relay's mutex, then the session's (the destructor holds only the relay's).
  struct SyncRelay {
    absl::Mutex mu;
    Session* session ABSL_GUARDED_BY(mu) = nullptr;
  };
  const std::shared_ptr<SyncRelay> sync_relay_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_H_
