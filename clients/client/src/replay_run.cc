#include "hotfire/client/replay_run.h"

#include <atomic>
#include <cmath>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"

namespace hotfire::client {
namespace {

// Passes everything to the caller's handler and remembers the last event id it passed, so that
// the close's own events (those after it) can follow.
class EventTrackingHandler final : public StreamHandler {
 public:
  explicit EventTrackingHandler(StreamHandler* inner) : inner_(inner) {}

  void OnAttached(const v1::Attached& attached) override { inner_->OnAttached(attached); }
  void OnOutputs(const v1::Outputs& outputs) override { inner_->OnOutputs(outputs); }
  void OnChanges(const v1::DetectorChanges& changes) override { inner_->OnChanges(changes); }
  void OnEvent(const v1::AlarmEvent& event) override {
    last_event_id_.store(event.id());
    inner_->OnEvent(event);
  }
  void OnAcknowledgement(const v1::Acknowledgement& ack) override { inner_->OnAcknowledgement(ack); }
  void OnRejected(const v1::BatchRejected& rejected) override { inner_->OnRejected(rejected); }
  void OnControlResult(const v1::ControlResult& result) override { inner_->OnControlResult(result); }
  void OnNotice(const v1::Notice& notice) override { inner_->OnNotice(notice); }
  void OnDisconnected(const absl::Status& why, absl::Duration retry_in) override {
    inner_->OnDisconnected(why, retry_in);
  }

  uint64_t last_event_id() const { return last_event_id_.load(); }

 private:
  StreamHandler* const inner_;
  std::atomic<uint64_t> last_event_id_{0};
};

void Fail(ReplayResult* result, absl::Status status, std::string call) {
  result->status = std::move(status);
  result->call = std::move(call);
}

}  // namespace

absl::StatusOr<ReplayRun> ReplayRun::Create(SessionClient client, const RecordingBatcher* batcher,
                                            ReplayRunOptions options) {
  if (options.run_id.empty()) return absl::InvalidArgumentError("run_id: must not be empty");
  if (!(options.speed >= 0) || !std::isfinite(options.speed)) {
    return absl::InvalidArgumentError(absl::StrCat("speed: must be >= 0 (0: as fast as possible), got ", options.speed));
  }
  if (options.max_unacked_samples < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_unacked_samples: must be >= 1, got ", options.max_unacked_samples));
  }
  if (options.max_restarts < 0 || options.max_restarts > 100) {
    return absl::InvalidArgumentError(absl::StrCat("max_restarts: must be in [0, 100], got ", options.max_restarts));
  }
  if (options.give_up_after < absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrCat("give_up_after: must be >= 0, got ", absl::FormatDuration(options.give_up_after)));
  }
  if (batcher == nullptr || batcher->samples() == 0) {
    return absl::InvalidArgumentError("batcher: no recording, or a recording without samples");
  }
  return ReplayRun(std::move(client), batcher, std::move(options));
}

ReplayResult ReplayRun::Run(const v1::ServerInfo& info, ReplayListener* listener, Clock* clock) const {
  SystemClock system_clock;
  if (clock == nullptr) clock = &system_clock;
  ReplayResult result;
  for (int attempt = 0;; ++attempt) {
    ReplayResult tried;
    Attempt(info, attempt, listener, clock, &tried);
    tried.restarts = attempt;
    result = std::move(tried);
    if (result.status.ok() || !IsSessionLost(result.status) || attempt >= options_.max_restarts) break;
    listener->OnRestart(result.status, result.call, attempt + 1, options_.max_restarts);
  }
  return result;
}

void ReplayRun::Attempt(const v1::ServerInfo& info, int attempt, ReplayListener* listener, Clock* clock,
                        ReplayResult* result) const {
  // Behind a proxy routing by run (docs/scaling.md) every call of the run carries its id, so
  // that creating the session and streaming to it reach one instance; a new session goes
  // wherever the proxy routes the run now (no instance pin until it exists).
  ConnectionOptions connection = client_.options();
  connection.run_id = options_.run_id;
  connection.instance.clear();
  const SessionClient creator(client_.channel(), connection);
  BackoffOptions retry;
  retry.give_up_after = options_.give_up_after;
  const std::string creating = absl::StrCat("CreateSession for run '", options_.run_id, "'");
  absl::StatusOr<v1::CreateSessionResponse> created = CreateRunSession(
      creator, options_.run_id, options_.config, options_.record, retry,
      [&](const absl::Status& status, absl::Duration delay) { listener->OnRetry(creating, status, delay); });
  if (!created.ok()) return Fail(result, created.status(), creating);
  result->session = created->session();
  const v1::Session& session = result->session;
  if (absl::Status fresh =
          CheckSessionIsFresh(session, options_.run_id, "replay with another --run_id", "a replay before this one");
      !fresh.ok()) {
    return Fail(result, fresh, "");
  }
  absl::StatusOr<StreamHandler*> handler = listener->OnSession(*created, attempt);
  if (!handler.ok()) return Fail(result, handler.status(), "");
  EventTrackingHandler tracking(*handler);

  // From now on every call of the run names the session's instance (the proxy's pin).
  connection.instance = session.instance();
  const SessionClient sessions(client_.channel(), connection);
  // What is in flight when a stream breaks is what the server must re-send from its replay
  // buffer on resume: StreamerOptionsFor keeps it within half that buffer.
  const StreamerOptions streamer_options = StreamerOptionsFor(info, options_.mode, options_.client_name,
                                                              options_.max_unacked_samples, options_.give_up_after);
  absl::StatusOr<std::unique_ptr<SampleStreamer>> streamer =
      SampleStreamer::Start(client_.channel(), connection, session.session_id(), &tracking, streamer_options);
  if (!streamer.ok()) return Fail(result, streamer.status(), "StreamSamples");

  absl::StatusOr<ReplayPacer> pacer = ReplayPacer::Create(options_.speed, batcher_->Batch(0).t_ns(0), clock);
  if (!pacer.ok()) return Fail(result, pacer.status(), "");
  const absl::Time start = clock->Now();
  const int64_t total = batcher_->samples();
  absl::Status stream_status;
  for (int64_t b = 0; b < batcher_->batch_count(); ++b) {
    pacer->WaitFor(batcher_->last_time_ns(b));
    absl::StatusOr<int64_t> sequence = (*streamer)->Send(batcher_->Batch(b));
    if (!sequence.ok()) {
      stream_status = sequence.status();
      break;
    }
    result->samples_sent += batcher_->size(b);
    listener->OnProgress(result->samples_sent, (*streamer)->stats().processed_through + 1, total,
                         clock->Now() - start);
  }
  if (stream_status.ok()) stream_status = (*streamer)->Finish();
  (*streamer)->Stop();
  result->stats = (*streamer)->stats();
  if (absl::Status local = listener->OnStreamEnded(stream_status, result->stats); !local.ok() && stream_status.ok()) {
    return Fail(result, local, "");
  }
  if (!stream_status.ok()) {
    return Fail(result, stream_status,
                absl::StrCat("streaming run '", options_.run_id, "' (", result->stats.processed_through + 1, " of ",
                             total, " samples acknowledged; nothing written)"));
  }
  if (!options_.close) return;

  // Closing ends the open episodes: their CLEARED events come in the summary, after the last
  // event the stream delivered.
  const std::string closing = absl::StrCat("CloseSession ", session.session_id());
  absl::StatusOr<v1::RunSummary> closed = RetryIdempotent<v1::RunSummary>(
      client_.channel(), retry, [&] { return sessions.CloseSession(session.session_id(), options_.close_reason); },
      [&](const absl::Status& status, absl::Duration delay) { listener->OnRetry(closing, status, delay); });
  if (!closed.ok()) return Fail(result, closed.status(), closing);
  for (const v1::AlarmEvent& e : EventsAfter(*closed, tracking.last_event_id())) (*handler)->OnEvent(e);
  result->summary = *std::move(closed);
}

}  // namespace hotfire::client
