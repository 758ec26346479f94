// ReplayRun: a recorded run streamed to hotfired as a bench would stream it live, from the
// session's creation to its close, the loop `hotfire replay` runs. One attempt creates (or finds
// again: idempotent on the run id) the run's session, refuses one that already holds samples,
// streams the recording's batches paced by ReplayPacer through a SampleStreamer (which resumes a
// broken stream by itself), and closes the session. When the session is lost with its server
// instance (IsSessionLost), the run starts again from the recording as a new session, wherever
// the server (or the proxy in front of it, docs/scaling.md) now puts it, up to max_restarts times.
//
// The caller sees each attempt through a ReplayListener: it gives the StreamHandler of each
// session's stream (a new one per attempt: what an attempt delivered is not the run's once it
// restarts), and hears of retries, progress and restarts, for its log. Every event of the run,
// those the close produced (the CLEARED events of episodes the close ended) included, reaches
// that handler exactly once.
//
// Units: speed is recording seconds per wall-clock second (0: as fast as the server takes it).
//
// Thread-safety: Run blocks its caller until the run ends and is called once at a time; the
// listener is called from Run's thread, the handler from the streamer's threads (as
// SampleStreamer says) and, for the close's events, from Run's thread once the stream has ended.
#ifndef HOTFIRE_CLIENT_REPLAY_RUN_H_
#define HOTFIRE_CLIENT_REPLAY_RUN_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/replay_pacer.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

struct ReplayRunOptions {
  std::string run_id;      // the session's idempotency key; required
  RunConfig config;        // its run_id is replaced by run_id
  v1::RunRecord record;    // bench, operator, T0 (the recording's first sample: set it)
  double speed = 1;        // >= 0, finite
  v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  std::string client_name = "hotfire-replay/0.1";  // Attach.client
  int64_t max_unacked_samples = 20'000;  // >= 1; capped at half the server's replay buffer
  // How long the stream, and each unary call of the run, may fail before the run gives up.
  absl::Duration give_up_after = absl::Minutes(5);
  bool close = true;  // close the session at the end (false: left open)
  std::string close_reason = "replay finished";
  int max_restarts = 3;  // new sessions after a lost one, in [0, 100]
};

// What a run did: on success, its last session and, when closed, its summary; on failure, why
// it stopped (`status`, with the server's code, message and reason; `call` names what failed,
// e.g. "CreateSession for run 'r'", and is empty for a local failure whose message says all).
struct ReplayResult {
  absl::Status status;
  std::string call;
  v1::Session session;                    // of the last attempt
  std::optional<v1::RunSummary> summary;  // closed: every event of the run
  StreamerStats stats;                    // of the last attempt's stream
  int restarts = 0;
  int64_t samples_sent = 0;  // by the last attempt
};

class ReplayListener {
 public:
  virtual ~ReplayListener() = default;
  // The session of attempt `attempt` (0 first): the handler of its stream, which must live
  // until the next OnSession or the end of Run, or why the run cannot go on (a file that cannot
  // be opened), returned as the run's local failure.
  virtual absl::StatusOr<StreamHandler*> OnSession(const v1::CreateSessionResponse& created, int attempt) = 0;
  // A unary call (`what`) failed with a transient `status`; tried again after `delay`.
  virtual void OnRetry(const std::string& what, const absl::Status& status, absl::Duration delay) {
    (void)what;
    (void)status;
    (void)delay;
  }
  // After each batch is queued: samples sent of `total`, acknowledged so far, since `elapsed`.
  virtual void OnProgress(int64_t sent, int64_t acknowledged, int64_t total, absl::Duration elapsed) {
    (void)sent;
    (void)acknowledged;
    (void)total;
    (void)elapsed;
  }
  // The stream of an attempt has ended (`status` OK: everything acknowledged). A non-OK return
  // stops the run before the close, as a local failure (the handler found a fault).
  virtual absl::Status OnStreamEnded(const absl::Status& status, const StreamerStats& stats) {
    (void)status;
    (void)stats;
    return absl::OkStatus();
  }
  // Attempt `restart` (1 first) of at most `max_restarts` starts because the previous one's
  // session was lost: `lost`, while doing `call`.
  virtual void OnRestart(const absl::Status& lost, const std::string& call, int restart, int max_restarts) {
    (void)lost;
    (void)call;
    (void)restart;
    (void)max_restarts;
  }
};

class ReplayRun {
 public:
  // INVALID_ARGUMENT naming the option: an empty run_id, a speed < 0 or not finite,
  // max_unacked_samples < 1, max_restarts outside [0, 100], a negative give_up_after.
  // `client` carries the connection (its run_id and instance are set here, per attempt);
  // `batcher` must outlive the ReplayRun.
  static absl::StatusOr<ReplayRun> Create(SessionClient client, const RecordingBatcher* batcher,
                                          ReplayRunOptions options);

  // The whole run: attempts until one ends, well or not with a lost session, or the restarts
  // are spent. `info` is the server's (GetServerInfo; its limits size the stream). `clock`
  // paces the batches (nullptr: the system clock).
  ReplayResult Run(const v1::ServerInfo& info, ReplayListener* listener, Clock* clock = nullptr) const;

 private:
  ReplayRun(SessionClient client, const RecordingBatcher* batcher, ReplayRunOptions options)
      : client_(std::move(client)), batcher_(batcher), options_(std::move(options)) {}
  // One attempt: what it produced in `result`, OK or why it failed.
  void Attempt(const v1::ServerInfo& info, int attempt, ReplayListener* listener, Clock* clock,
               ReplayResult* result) const;

  SessionClient client_;
  const RecordingBatcher* batcher_;
  ReplayRunOptions options_;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_REPLAY_RUN_H_
