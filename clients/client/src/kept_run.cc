#include "hotfire/client/kept_run.h"

#include <algorithm>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"
#include "hotfire/client/session_client.h"

namespace hotfire::client {

// Between each session's streamer and the caller's handler. Called by one streamer at a time
// (a move starts the next one only after the last has stopped) and by Close once the stream has
// ended, so its own fields need no lock.
class KeptRun::Filter final : public StreamHandler {
 public:
  Filter(KeptRun* run, StreamHandler* inner) : run_(run), inner_(inner) {}

  // The next attach is a moved run's first in its new session: OnRunMoved says so instead.
  void BeginSession() { skip_attach_ = true; }

  void OnAttached(const v1::Attached& attached) override {
    if (skip_attach_) {
      skip_attach_ = false;
      return;
    }
    inner_->OnAttached(attached);
  }
  void OnOutputs(const v1::Outputs& outputs) override {
    v1::Outputs fresh = outputs;
    if (cursor_.Admit(&fresh)) inner_->OnOutputs(fresh);
  }
  void OnChanges(const v1::DetectorChanges& changes) override {
    v1::DetectorChanges fresh = changes;
    if (cursor_.Admit(&fresh)) inner_->OnChanges(fresh);
  }
  void OnEvent(const v1::AlarmEvent& event) override { run_->OnSessionEvent(event); }
  void OnAcknowledgement(const v1::Acknowledgement& ack) override {
    if (ack.processed_through() <= processed_through_) return;  // a moved run catching up
    processed_through_ = ack.processed_through();
    inner_->OnAcknowledgement(ack);
  }
  void OnRejected(const v1::BatchRejected& rejected) override { inner_->OnRejected(rejected); }
  void OnControlResult(const v1::ControlResult& result) override { inner_->OnControlResult(result); }
  void OnNotice(const v1::Notice& notice) override { inner_->OnNotice(notice); }
  void OnDisconnected(const absl::Status& why, absl::Duration retry_in) override {
    inner_->OnDisconnected(why, retry_in);
  }

 private:
  KeptRun* const run_;
  StreamHandler* const inner_;
  DeliveryCursor cursor_;  // on the run's sequence numbers, which every session shares
  int64_t processed_through_ = -1;
  bool skip_attach_ = false;
};

namespace {

void Add(StreamerStats* sum, const StreamerStats& s) {
  sum->attaches += s.attaches;
  sum->reconnects += s.reconnects;
  sum->batches_written += s.batches_written;
  sum->batches_resent += s.batches_resent;
  sum->samples_rejected += s.samples_rejected;
  sum->duplicate_samples_dropped += s.duplicate_samples_dropped;
  sum->duplicate_events_dropped += s.duplicate_events_dropped;
}

}  // namespace

absl::StatusOr<std::unique_ptr<KeptRun>> KeptRun::Start(KeptRunSpec spec, std::shared_ptr<grpc::Channel> channel,
                                                        const v1::Session& session, StreamHandler* handler,
                                                        std::function<void(const RunMove&)> on_move) {
  const KeepRunOptions& keep = spec.keep;
  if (spec.run_id.empty()) return absl::InvalidArgumentError("run_id: must not be empty");
  if (handler == nullptr) return absl::InvalidArgumentError("handler: must not be null");
  if (keep.enabled && keep.max_bytes < 1) {
    return absl::InvalidArgumentError(absl::StrCat("keep.max_bytes: must be >= 1, got ", keep.max_bytes));
  }
  if (keep.max_moves < 0 || keep.max_moves > 100) {
    return absl::InvalidArgumentError(absl::StrCat("keep.max_moves: must be in [0, 100], got ", keep.max_moves));
  }
  if (keep.move_after <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrCat("keep.move_after: must be > 0, got ", absl::FormatDuration(keep.move_after)));
  }
  for (const std::string& target : keep.other_targets) {
    if (target.empty()) return absl::InvalidArgumentError("keep.other_targets: an empty server address");
  }
  absl::StatusOr<RunHistory> history = RunHistory::Create(keep.enabled ? keep.max_bytes : 1);
  if (!history.ok()) return history.status();
  StreamerOptions options = spec.streamer;
  // While keeping, a stream down for move_after means the instance is gone: the run moves.
  if (keep.enabled) options.backoff.give_up_after = keep.move_after;
  std::unique_ptr<KeptRun> run(new KeptRun(std::move(spec), session, handler, std::move(on_move), *std::move(history)));
  if (absl::Status started = run->StartStreamer(session, std::move(channel), options); !started.ok()) return started;
  return run;
}

KeptRun::KeptRun(KeptRunSpec spec, const v1::Session& session, StreamHandler* handler,
                 std::function<void(const RunMove&)> on_move, RunHistory history)
    : spec_(std::move(spec)), keeping_(spec_.keep.enabled), handler_(handler), on_move_(std::move(on_move)),
      filter_(std::make_unique<Filter>(this, handler)), connection_(spec_.connection),
      session_(session), history_(std::move(history)) {
  connection_.run_id = spec_.run_id;
  connection_.instance = session.instance();
}

KeptRun::~KeptRun() { Stop(); }

absl::Status KeptRun::StartStreamer(const v1::Session& session, std::shared_ptr<grpc::Channel> channel,
                                    const StreamerOptions& options) {
  absl::StatusOr<std::unique_ptr<SampleStreamer>> streamer =
      SampleStreamer::Start(channel, connection_, session.session_id(), filter_.get(), options);
  if (!streamer.ok()) return streamer.status();
  channel_ = std::move(channel);
  streamer_ = *std::move(streamer);
  absl::MutexLock lock(&mu_);
  current_ = streamer_.get();
  return absl::OkStatus();
}

bool KeptRun::ShouldMove(const absl::Status& status) const {
  if (!keeping_.load()) return false;
  return IsSessionLost(status) || status.code() == absl::StatusCode::kUnavailable ||
         status.code() == absl::StatusCode::kDeadlineExceeded;
}

void KeptRun::OnSessionEvent(const v1::AlarmEvent& event) {
  std::optional<v1::AlarmEvent> admitted;
  {
    absl::MutexLock lock(&mu_);
    admitted = ledger_.Admit(event);
    // The run's acknowledgements of this episode, made again in this session.
    // On the stream when it still takes controls; once Finish has begun, by a call after it.
    if (current_ != nullptr) {
      for (const v1::Acknowledge& ack : ledger_.TakeAcksFor(event)) {
        if (!current_->Acknowledge(ack.event_id(), ack.by(), ack.note()).ok()) unapplied_acks_.push_back(ack);
      }
    }
  }
  if (admitted) handler_->OnEvent(*admitted);
}

absl::StatusOr<int64_t> KeptRun::Send(v1::SampleBatch batch) {
  const bool keep = keeping_.load();
  refused_at_keep_limit_ = false;
  for (;;) {
    if (keep) {
      batch.set_first_sequence(streamer_->next_sequence());
      absl::MutexLock lock(&mu_);
      if (absl::Status room = history_.CheckRoom(batch); !room.ok()) {
        refused_at_keep_limit_ = true;
        return room;
      }
    }
    absl::StatusOr<int64_t> sequence = streamer_->Send(keep ? batch : std::move(batch));
    if (sequence.ok()) {
      if (keep) {
        batch.set_first_sequence(*sequence);
        absl::MutexLock lock(&mu_);
        if (absl::Status kept = history_.Append(std::move(batch)); !kept.ok()) return kept;  // checked above
      }
      return sequence;
    }
    if (!ShouldMove(sequence.status())) return sequence.status();
    if (absl::Status moved = Move(sequence.status()); !moved.ok()) return moved;
    // and this batch to the new session
  }
}

void KeptRun::StopKeeping() {
  keeping_.store(false);
  absl::MutexLock lock(&mu_);
  history_.Release();
}

absl::Status KeptRun::Arm(const std::string& detector, bool armed) {
  if (keeping_.load()) {
    absl::MutexLock lock(&mu_);
    history_.AddArming(streamer_->next_sequence(), detector, armed);
  }
  absl::Status status = streamer_->Arm(detector, armed);
  if (status.ok() || !ShouldMove(status)) return status;
  return Move(status);  // which arms it there, kept
}

absl::Status KeptRun::Acknowledge(uint64_t event_id, const std::string& by, const std::string& note) {
  if (by.empty()) return absl::InvalidArgumentError("by: must not be empty (who acknowledges the alarm)");
  absl::Status status;
  {
    absl::MutexLock lock(&mu_);
    absl::StatusOr<std::optional<v1::Acknowledge>> now = ledger_.Want(event_id, by, note);
    if (!now.ok()) return now.status();
    if (!now->has_value() || current_ == nullptr) return absl::OkStatus();  // made once the episode is raised
    status = current_->Acknowledge((*now)->event_id(), by, note);
  }
  if (status.ok() || !ShouldMove(status)) return status;
  return Move(status);  // the acknowledgement is made again there
}

absl::Status KeptRun::Finish() {
  for (;;) {
    absl::Status finished = streamer_->Finish();
    // Every batch is processed, so every episode the samples raise has been raised: the
    // acknowledgements that came due after the stream stopped taking controls are made now.
    if (finished.ok()) finished = ApplyLateAcks();
    if (finished.ok() || !ShouldMove(finished)) return finished;
    if (absl::Status moved = Move(finished); !moved.ok()) return moved;
  }
}

absl::Status KeptRun::ApplyLateAcks() {
  std::vector<v1::Acknowledge> late;
  v1::Session session;
  {
    absl::MutexLock lock(&mu_);
    late.swap(unapplied_acks_);
    session = session_;
  }
  const SessionClient calls(channel_, connection_);
  for (const v1::Acknowledge& ack : late) {
    absl::StatusOr<v1::AlarmEvent> made = calls.AcknowledgeAlarm(session.session_id(), ack);
    if (!made.ok()) {
      return WithMessage(made.status(), absl::StrCat("AcknowledgeAlarm ", session.session_id(), " event ",
                                                     ack.event_id(), " (made again after the run moved): ",
                                                     made.status().message()));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::RunSummary> KeptRun::Close(const std::string& reason) {
  BackoffOptions retry = spec_.retry;
  if (keeping_.load()) retry.give_up_after = std::min(retry.give_up_after, spec_.keep.move_after);
  for (;;) {
    if (absl::Status finished = Finish(); !finished.ok()) return finished;
    const v1::Session session = this->session();
    const SessionClient calls(channel_, connection_);
    absl::StatusOr<v1::RunSummary> closed = RetryIdempotent<v1::RunSummary>(
        channel_, retry, [&] { return calls.CloseSession(session.session_id(), reason); });
    if (closed.ok()) {
      // The close's own events (the CLEARED events of the episodes it ended), once, in run ids.
      uint64_t seen;
      {
        absl::MutexLock lock(&mu_);
        seen = ledger_.last_session_event_id();
        session_ = closed->session();
      }
      for (const v1::AlarmEvent& e : EventsAfter(*closed, seen)) filter_->OnEvent(e);
      return closed;
    }
    if (!ShouldMove(closed.status())) {
      return WithMessage(closed.status(), absl::StrCat("CloseSession ", session.session_id(), ": ", closed.status().message()));
    }
    if (absl::Status moved = Move(closed.status()); !moved.ok()) return moved;
  }
}

void KeptRun::Stop() {
  if (streamer_) streamer_->Stop();
}

absl::Status KeptRun::Move(absl::Status why) {
  for (;;) {
    {
      absl::MutexLock lock(&mu_);
      if (moves_ >= spec_.keep.max_moves) {
        return WithMessage(why, absl::StrCat(why.message(), " (the run moved ", moves_, " times, the most allowed: ",
                                             "keep.max_moves, hotfire stream --keep_run_max_moves)"));
      }
    }
    absl::Status moved = MoveOnce(why);
    if (moved.ok() || !ShouldMove(moved)) return moved;
    why = moved;
  }
}

absl::Status KeptRun::MoveOnce(const absl::Status& why) {
  streamer_->Stop();
  int move;
  std::string lost;
  {
    absl::MutexLock lock(&mu_);
    Add(&past_stats_, streamer_->stats());
    current_ = nullptr;
    unapplied_acks_.clear();  // the new session makes every acknowledgement again
    move = ++moves_;
    lost = session_.session_id();
  }
  streamer_.reset();

  std::vector<std::string> targets = {spec_.connection.target};
  targets.insert(targets.end(), spec_.keep.other_targets.begin(), spec_.keep.other_targets.end());
  const std::string& target = targets[static_cast<size_t>(move) % targets.size()];
  const std::string moving = absl::StrCat("moving run '", spec_.run_id, "' to ", target);
  connection_ = spec_.connection;
  connection_.target = target;
  connection_.run_id = spec_.run_id;
  connection_.instance.clear();  // a new session: wherever a proxy routes the run now
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(connection_);
  if (!channel.ok()) return WithMessage(channel.status(), absl::StrCat(moving, ": ", channel.status().message()));
  const SessionClient client(*channel, connection_);
  BackoffOptions retry = spec_.retry;
  retry.give_up_after = std::min(retry.give_up_after, spec_.keep.move_after);
  absl::StatusOr<v1::ServerInfo> info =
      RetryIdempotent<v1::ServerInfo>(*channel, retry, [&] { return client.GetServerInfo(); });
  if (!info.ok()) {
    return WithMessage(info.status(), absl::StrCat(moving, ": GetServerInfo: ", info.status().message()));
  }
  absl::StatusOr<v1::CreateSessionResponse> created =
      CreateRunSession(client, spec_.run_id, spec_.config, spec_.record, retry);
  if (!created.ok()) {
    return WithMessage(created.status(), absl::StrCat(moving, ": CreateSession: ", created.status().message()));
  }
  const v1::Session& session = created->session();
  if (absl::Status fresh = CheckSessionIsFresh(session, spec_.run_id, "the run cannot move there",
                                               "not by this client");
      !fresh.ok()) {
    return WithMessage(fresh, absl::StrCat(moving, ": ", fresh.message()));
  }
  connection_.instance = session.instance();
  {
    absl::MutexLock lock(&mu_);
    ledger_.BeginSession();
    session_ = session;
  }
  filter_->BeginSession();
  const StreamerOptions& base = spec_.streamer;
  const StreamerOptions options =
      StreamerOptionsFor(*info, base.mode, base.client, base.max_unacked_samples, spec_.keep.move_after);
  if (absl::Status started = StartStreamer(session, *channel, options); !started.ok()) {
    return WithMessage(started, absl::StrCat(moving, ": StreamSamples: ", started.message()));
  }

  // Everything kept, in order, each arming before the first sample it applies to.
  int64_t resent = 0;
  size_t armed = 0;
  for (size_t i = 0;; ++i) {
    std::optional<v1::SampleBatch> batch;
    std::vector<RunHistory::Arming> due;
    {
      absl::MutexLock lock(&mu_);
      if (i < history_.batches().size()) batch = history_.batches()[i];
      const std::vector<RunHistory::Arming>& armings = history_.armings();
      while (armed < armings.size() && (!batch || armings[armed].position <= batch->first_sequence())) {
        due.push_back(armings[armed++]);
      }
    }
    for (const RunHistory::Arming& a : due) {
      if (absl::Status s = streamer_->Arm(a.detector, a.armed); !s.ok()) return s;
    }
    if (!batch) break;
    const int64_t samples = batch->t_ns_size();
    absl::StatusOr<int64_t> sequence = streamer_->Send(*std::move(batch));
    if (!sequence.ok()) return sequence.status();
    resent += samples;
  }
  if (on_move_) on_move_(RunMove{move, why, lost, target, session, resent});
  return absl::OkStatus();
}

v1::Session KeptRun::session() const {
  absl::MutexLock lock(&mu_);
  return session_;
}

StreamerStats KeptRun::stats() const {
  absl::MutexLock lock(&mu_);
  StreamerStats stats;
  if (current_ != nullptr) stats = current_->stats();
  Add(&stats, past_stats_);
  return stats;
}

int KeptRun::moves() const {
  absl::MutexLock lock(&mu_);
  return moves_;
}

int64_t KeptRun::kept_bytes() const {
  absl::MutexLock lock(&mu_);
  return history_.bytes();
}

int64_t KeptRun::next_sequence() const {
  absl::MutexLock lock(&mu_);
  return current_ != nullptr ? current_->next_sequence() : history_.samples();
}

}  // namespace hotfire::client
