// KeptRun: a live bench run's stream, from its first session to its close, that can outlive the
// server instance holding its session ("keep the run": docs/client.md, docs/scaling.md option 1).
//
// Without keep (KeepRunOptions::enabled false) it is the plain SampleStreamer of the run's
// session with its close: a lost session stops it with the session-lost status.
//
// With keep, it holds every sample sent since T0 and the arming commands between them
// (RunHistory, bounded by max_bytes: a batch past the limit is refused with RESOURCE_EXHAUSTED,
// never dropped). When the session is lost (ABORTED with the session-lost reason: the instance
// died and another answered, or it restarted without --data_dir), or its instance does not come
// back (the stream down for move_after), the run moves: a new session for the same run id on the
// next server of the list (the connection's target first, then `other_targets`, round and round;
// with one target, a proxy routes the run to a live instance), every kept sample sent again in
// order with the armings at their places, and then the run goes on. The detectors are
// deterministic, so the new session's outputs are the lost one's, bit for bit.
//
// What the handler gets stays exactly once across moves: outputs the handler already has are
// dropped (DeliveryCursor on the run's sequence numbers); alarm events already delivered (same
// detector, direction and start) are suppressed, and new ones carry the run's own ids (the first
// session's, then on from the highest: AlarmLedger); every acknowledgement of the run (made here
// or by an operator elsewhere, as its ACKNOWLEDGED event came on the stream) is made again in the
// new session once it raises that episode, so the new server's record holds it too. The first
// attach of a moved run's session is not passed on (OnRunMoved says it instead).
//
// Thread-safety: Send, Arm, Acknowledge, Finish, Close and Stop are called from one thread (the
// bench's acquisition loop), the run moving inside them; the accessors from any thread. The
// handler is called as SampleStreamer calls it (its threads, one call at a time), and for the
// close's events from Close's thread.
#ifndef HOTFIRE_CLIENT_KEPT_RUN_H_
#define HOTFIRE_CLIENT_KEPT_RUN_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/alarm_ledger.h"
#include "hotfire/client/backoff.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/delivery_cursor.h"
#include "hotfire/client/run_history.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

struct KeepRunOptions {
  bool enabled = false;
  // The samples kept since T0, counted as RunHistory does (8 bytes a time and a value): 8
  // channels at 1 kHz take 72 kB/s, 43 MB for a 10-minute firing.
  int64_t max_bytes = int64_t{256} << 20;
  // Servers to move the run to, after the connection's target, in order and round again.
  std::vector<std::string> other_targets;
  // A stream down this long means its instance is not coming back (the streamer's give-up time
  // while keeping). An instance restarted with --data_dir is back well within it.
  absl::Duration move_after = absl::Seconds(30);
  int max_moves = 10;  // in [0, 100]
};

// Why and where a run moved, for the caller's log.
struct RunMove {
  int move = 0;              // 1 first
  absl::Status why;          // the lost session's status, or the stream's give-up
  std::string lost_session;  // its id
  std::string target;        // where the run went
  v1::Session session;       // its new session
  int64_t samples_resent = 0;
};

struct KeptRunSpec {
  ConnectionOptions connection;  // of the first session (run_id and instance are set here)
  std::string run_id;
  RunConfig config;       // what the run's sessions are created with
  v1::RunRecord record;
  StreamerOptions streamer;  // sized for the first server (StreamerOptionsFor)
  BackoffOptions retry;      // the unary calls: CreateSession, CloseSession, GetServerInfo
  KeepRunOptions keep;
};

class KeptRun {
 public:
  // Starts streaming into `session` (created by the caller for spec.run_id, fresh: no sample
  // yet) over `channel` (spec.connection's). INVALID_ARGUMENT naming a bad option; the streamer's failure to attach otherwise.
  // `handler` must outlive the KeptRun; `on_move`, if given, is called on each move.
  static absl::StatusOr<std::unique_ptr<KeptRun>> Start(KeptRunSpec spec, std::shared_ptr<grpc::Channel> channel,
                                                        const v1::Session& session, StreamHandler* handler,
                                                        std::function<void(const RunMove&)> on_move = {});
  ~KeptRun();
  KeptRun(const KeptRun&) = delete;
  KeptRun& operator=(const KeptRun&) = delete;

  // Sends a batch (as SampleStreamer::Send): its first sequence number, or why not (keeping:
  // RESOURCE_EXHAUSTED past max_bytes, the batch not sent). Blocks under backpressure, and while
  // the run moves.
  absl::StatusOr<int64_t> Send(v1::SampleBatch batch);
  // Stops keeping the run: what is held is freed, and from now on the run is streamed as without
  // keep (a lost session is the caller's error, no move). What a caller does when Send reports the
  // limit and the stream must go on (`hotfire stream` does, and says so). From the sending thread.
  void StopKeeping();
  bool keeping() const { return keeping_.load(); }
  // Whether the last Send was refused because keeping its batch would pass KeepRunOptions::
  // max_bytes (nothing sent; StopKeeping, then Send the batch again, goes on unkept). A server's
  // RESOURCE_EXHAUSTED (a quota) is not this. From the sending thread.
  bool refused_at_keep_limit() const { return refused_at_keep_limit_; }
  // Arms or disarms a detector from the next sample on (kept, so a move arms it again there).
  absl::Status Arm(const std::string& detector, bool armed);
  // Acknowledges the run's RAISED event `event_id` (an id the handler was given). After a move
  // that has not reached the episode yet, it is made once the new session raises it.
  absl::Status Acknowledge(uint64_t event_id, const std::string& by, const std::string& note = "");
  // Waits until everything is processed (moving the run if its session is lost meanwhile).
  absl::Status Finish();
  // Finish, then CloseSession with `reason` (retried; a session lost at the close moves the run
  // and closes it there). The close's own events go to the handler, once; the summary is the
  // last session's, which holds every sample, alarm and acknowledgement of the run.
  absl::StatusOr<v1::RunSummary> Close(const std::string& reason);
  void Stop();

  v1::Session session() const;  // the current one
  // Summed over the run's sessions, but processed_through and unacked_samples: the current one's.
  StreamerStats stats() const;
  int moves() const;
  int64_t kept_bytes() const;
  int64_t next_sequence() const;

 private:
  class Filter;  // the handler between each session's streamer and the caller's

  KeptRun(KeptRunSpec spec, const v1::Session& session, StreamHandler* handler,
          std::function<void(const RunMove&)> on_move, RunHistory history);
  absl::Status StartStreamer(const v1::Session& session, std::shared_ptr<grpc::Channel> channel,
                             const StreamerOptions& options);
  bool ShouldMove(const absl::Status& status) const;
  // Moves the run after `why`; OK once every kept sample is sent again to a new session.
  absl::Status Move(absl::Status why);
  absl::Status MoveOnce(const absl::Status& why);
  void OnSessionEvent(const v1::AlarmEvent& event);  // from the Filter
  absl::Status ApplyLateAcks();

  const KeptRunSpec spec_;
  // spec_.keep.enabled until StopKeeping. Written by the sending thread, read by the Filter's.
  std::atomic<bool> keeping_;
  bool refused_at_keep_limit_ = false;  // the sending thread's
  StreamHandler* const handler_;
  const std::function<void(const RunMove&)> on_move_;
  std::unique_ptr<Filter> filter_;

  // The streamer and the channel of the current session: replaced only by a move, on the
  // calling thread, once the old streamer has stopped.
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<SampleStreamer> streamer_;
  ConnectionOptions connection_;  // of the current session (its target and instance)

  mutable absl::Mutex mu_;
  SampleStreamer* current_ ABSL_GUARDED_BY(mu_) = nullptr;  // for the Filter's acknowledgements
  v1::Session session_ ABSL_GUARDED_BY(mu_);
  RunHistory history_ ABSL_GUARDED_BY(mu_);
  AlarmLedger ledger_ ABSL_GUARDED_BY(mu_);
  StreamerStats past_stats_ ABSL_GUARDED_BY(mu_);  // of the sessions before the current one
  int moves_ ABSL_GUARDED_BY(mu_) = 0;
  // Due in the current session when its streamer no longer took controls (after Finish began):
  // made by AcknowledgeAlarm once it has finished.
  std::vector<v1::Acknowledge> unapplied_acks_ ABSL_GUARDED_BY(mu_);
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_KEPT_RUN_H_
