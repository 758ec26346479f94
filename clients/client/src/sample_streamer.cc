#include "hotfire/client/sample_streamer.h"

#include <algorithm>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace hotfire::client {
namespace {

// Ends of a stream after which reconnecting and resuming is the right thing to do.
bool Retryable(const absl::Status& status) {
  // The session died with its server instance: a new attach cannot find it anywhere.
  if (IsSessionLost(status)) return false;
  switch (status.code()) {
    case absl::StatusCode::kOk:  // ended by the server without being asked (e.g. a restart)
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kCancelled:  // not by us: Run checks stop_requested_ first
    case absl::StatusCode::kInternal:
    case absl::StatusCode::kDeadlineExceeded:
      return true;
    default:
      return false;
  }
}

absl::Status Annotate(const absl::Status& status, absl::string_view session_id) {
  if (status.code() == absl::StatusCode::kAborted && !IsSessionLost(status)) {
    return absl::AbortedError(absl::StrCat("session ", session_id,
                                           ": the stream was taken over by another client (", status.message(),
                                           "); not reconnecting"));
  }
  return WithMessage(status, absl::StrCat("session ", session_id, ": ", status.message()));
}

}  // namespace

absl::StatusOr<std::unique_ptr<SampleStreamer>> SampleStreamer::Start(std::shared_ptr<grpc::Channel> channel,
                                                                       ConnectionOptions connection,
                                                                       std::string session_id, StreamHandler* handler,
                                                                       StreamerOptions options) {
  if (session_id.empty()) return absl::InvalidArgumentError("session_id: must not be empty");
  if (handler == nullptr) return absl::InvalidArgumentError("handler: must not be null");
  if (options.max_unacked_samples < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_unacked_samples: must be >= 1, got ", options.max_unacked_samples));
  }
  if (options.max_batch_samples < 0) {
    return absl::InvalidArgumentError(absl::StrCat("max_batch_samples: must be >= 0, got ", options.max_batch_samples));
  }
  if (options.finish_timeout <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrCat("finish_timeout: must be > 0, got ", absl::FormatDuration(options.finish_timeout)));
  }
  if (options.mode != v1::OUTPUT_MODE_EVERY_SAMPLE && options.mode != v1::OUTPUT_MODE_CHANGES &&
      options.mode != v1::OUTPUT_MODE_UNSPECIFIED) {
    return absl::InvalidArgumentError(absl::StrCat("mode: unknown value ", static_cast<int>(options.mode)));
  }
  absl::StatusOr<Backoff> backoff = Backoff::Create(options.backoff);
  if (!backoff.ok()) return backoff.status();

  std::unique_ptr<SampleStreamer> streamer(new SampleStreamer(std::move(channel), std::move(connection),
                                                              std::move(session_id), handler, std::move(options),
                                                              *backoff));
  {
    absl::MutexLock lock(&streamer->join_mu_);
    streamer->worker_ = std::thread(&SampleStreamer::Run, streamer.get());
  }
  absl::Status failed;
  {
    absl::MutexLock lock(&streamer->mu_);
    SampleStreamer* s = streamer.get();
    streamer->mu_.Await(absl::Condition(
        +[](SampleStreamer* self) ABSL_NO_THREAD_SAFETY_ANALYSIS { return self->ever_attached_ || self->stopped_; },
        s));
    if (!streamer->ever_attached_) failed = streamer->terminal_;
  }
  if (!failed.ok()) {
    streamer->Join();
    return failed;
  }
  return streamer;
}

SampleStreamer::SampleStreamer(std::shared_ptr<grpc::Channel> channel, ConnectionOptions connection,
                               std::string session_id, StreamHandler* handler, StreamerOptions options,
                               Backoff backoff)
    : channel_(std::move(channel)),
      connection_(std::move(connection)),
      session_id_(std::move(session_id)),
      handler_(handler),
      options_(std::move(options)),
      stub_(v1::SessionService::NewStub(channel_)),
      backoff_(backoff),
      cursor_(options_.received_outputs_through, options_.received_event_id) {}

SampleStreamer::~SampleStreamer() { Stop(); }

void SampleStreamer::Join() {
  absl::MutexLock lock(&join_mu_);
  if (worker_.joinable()) worker_.join();
}

// The server's own rules (hotfire::protocol::BatchShape), with its message: a batch refused here
// would have been rejected in the stream, and for a column problem its samples consumed.
absl::Status SampleStreamer::CheckBatch(const v1::SampleBatch& batch) const {
  if (!shape_.has_value()) return absl::FailedPreconditionError("the stream never attached");
  std::vector<int> column_of_channel(shape_->channel_count());
  if (std::optional<protocol::BatchProblem> problem = shape_->Check(batch, column_of_channel)) {
    return absl::InvalidArgumentError(problem->message);
  }
  return absl::OkStatus();
}

absl::StatusOr<int64_t> SampleStreamer::Send(v1::SampleBatch batch) {
  absl::MutexLock lock(&mu_);
  if (absl::Status s = CheckBatch(batch); !s.ok()) return s;
  const int64_t n = batch.t_ns_size();
  auto room = [this, n]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stopped_ || stop_requested_ || unacked_.empty() ||
           unacked_.samples() + n <= options_.max_unacked_samples;
  };
  mu_.Await(absl::Condition(&room));
  if (stopped_) return terminal_.ok() ? absl::FailedPreconditionError("the stream has finished") : terminal_;
  if (stop_requested_) return absl::CancelledError("the streamer was stopped");
  if (finish_requested_) return absl::FailedPreconditionError("Send after Finish");
  return unacked_.Push(std::move(batch));
}

absl::Status SampleStreamer::QueueControl(v1::StreamRequest request) {
  absl::MutexLock lock(&mu_);
  if (stopped_) return terminal_.ok() ? absl::FailedPreconditionError("the stream has finished") : terminal_;
  if (stop_requested_) return absl::CancelledError("the streamer was stopped");
  if (finish_requested_) return absl::FailedPreconditionError("control after Finish");
  controls_.push_back({std::move(request), unacked_.next_sequence(), false});
  return absl::OkStatus();
}

absl::Status SampleStreamer::Arm(std::string detector, bool armed) {
  v1::StreamRequest request;
  request.mutable_arm()->set_detector(std::move(detector));
  request.mutable_arm()->set_armed(armed);
  return QueueControl(std::move(request));
}

absl::Status SampleStreamer::Acknowledge(uint64_t event_id, std::string by, std::string note) {
  if (by.empty()) return absl::InvalidArgumentError("by: must not be empty (who acknowledges the alarm)");
  v1::StreamRequest request;
  request.mutable_acknowledge()->set_event_id(event_id);
  request.mutable_acknowledge()->set_by(std::move(by));
  request.mutable_acknowledge()->set_note(std::move(note));
  return QueueControl(std::move(request));
}

absl::Status SampleStreamer::Finish() {
  {
    absl::MutexLock lock(&mu_);
    finish_requested_ = true;
  }
  Join();
  absl::MutexLock lock(&mu_);
  return terminal_;
}

void SampleStreamer::Stop() {
  {
    absl::MutexLock lock(&mu_);
    if (!stopped_) {
      stop_requested_ = true;
      if (context_ != nullptr) context_->TryCancel();
    }
  }
  Join();
}

v1::Attached SampleStreamer::attached() const {
  absl::MutexLock lock(&mu_);
  return attached_;
}

StreamerStats SampleStreamer::stats() const {
  absl::MutexLock lock(&mu_);
  StreamerStats stats = stats_;
  stats.unacked_samples = unacked_.samples();
  stats.duplicate_samples_dropped = cursor_.duplicate_samples();
  stats.duplicate_events_dropped = cursor_.duplicate_events();
  return stats;
}

int64_t SampleStreamer::next_sequence() const {
  absl::MutexLock lock(&mu_);
  return unacked_.next_sequence();
}

bool SampleStreamer::AllDone() const { return ever_attached_ && unacked_.empty() && controls_.empty(); }

void SampleStreamer::Run() {
  mu_.Lock();
  while (true) {
    mu_.Unlock();
    // The channel keeps its own reconnect backoff; after ours it must try at once, or the two
    // compound (a 1 s outage took 10 s to come back from).
    grpc::experimental::ChannelResetConnectionBackoff(channel_.get());
    absl::Status status = RunStream();
    mu_.Lock();
    if (not_durable_ && fatal_.ok() && !stop_requested_) {
      not_durable_ = false;
      status = absl::UnavailableError(absl::StrCat("session ", session_id_,
                                                   ": the server could not store a batch (REASON_NOT_DURABLE)"));
    }
    if (!fatal_.ok()) {
      terminal_ = fatal_;
      break;
    }
    if (stop_requested_) {
      terminal_ = absl::CancelledError(absl::StrCat("session ", session_id_, ": the streamer was stopped"));
      break;
    }
    // A take-over (or a lost session, also ABORTED) is reported even when nothing was left to
    // send: another client has the run, or nobody does.
    if (status.code() == absl::StatusCode::kAborted) {
      terminal_ = Annotate(status, session_id_);
      break;
    }
    // Everything acknowledged and Finish asked for: however the stream ended, nothing is lost.
    if (finish_requested_ && AllDone()) {
      terminal_ = absl::OkStatus();
      break;
    }
    if (status.ok() && session_closed_) {
      terminal_ = absl::FailedPreconditionError(absl::StrCat("session ", session_id_, ": closed while streaming (",
                                                             session_closed_message_, "), ", unacked_.samples(),
                                                             " samples not processed"));
      break;
    }
    if (!Retryable(status)) {
      terminal_ = Annotate(status, session_id_);
      break;
    }
    const absl::Duration delay = backoff_.NextDelay(absl::Now());
    if (delay == absl::InfiniteDuration()) {
      terminal_ = absl::UnavailableError(absl::StrCat("session ", session_id_, ": the stream has been down for more than ",
                                                      absl::FormatDuration(options_.backoff.give_up_after),
                                                      "; last error: ", status.ToString()));
      break;
    }
    ++stats_.reconnects;
    mu_.Unlock();
    handler_->OnDisconnected(status, delay);
    mu_.Lock();
    const absl::Time until = absl::Now() + delay;
    mu_.Unlock();
    const bool reconnecting = channel_->GetState(/*try_to_connect=*/false) != GRPC_CHANNEL_READY;
    mu_.Lock();
    if (reconnecting) {
      // The server could not be reached: wait out the backoff, but go as soon as the channel is
      // connected again (the server is back), checking for Stop every 100 ms.
      while (!stop_requested_ && absl::Now() < until) {
        mu_.Unlock();
        const bool connected =
            channel_->WaitForConnected(absl::ToChronoTime(std::min(until, absl::Now() + absl::Milliseconds(100))));
        mu_.Lock();
        if (connected) break;
      }
    } else {
      while (!stop_requested_ && absl::Now() < until) {
        mu_.AwaitWithDeadline(absl::Condition(&stop_requested_), until);
      }
    }
  }
  stopped_ = true;
  mu_.Unlock();
}

absl::Status SampleStreamer::RunStream() {
  std::unique_ptr<grpc::ClientContext> context = NewContext(connection_);
  v1::StreamRequest attach_request;
  {
    absl::MutexLock lock(&mu_);
    if (stop_requested_) return absl::CancelledError("stopped");
    context_ = context.get();
    broken_ = false;
    writes_done_ = false;
    v1::Attach* attach = attach_request.mutable_attach();
    attach->set_session_id(session_id_);
    attach->set_has_received_outputs(cursor_.has_outputs());
    attach->set_received_outputs_through(cursor_.outputs_through());
    attach->set_received_event_id(cursor_.event_id());
    attach->set_mode(options_.mode);
    attach->set_client(options_.client);
  }
  std::unique_ptr<Stream> stream = stub_->StreamSamples(context.get());
  v1::StreamResponse response;
  bool ok = stream->Write(attach_request) && stream->Read(&response);
  if (ok && !response.has_attached()) {
    absl::MutexLock lock(&mu_);
    fatal_ = absl::InternalError(absl::StrCat("session ", session_id_, ": the server answered the attach with message ",
                                              static_cast<int>(response.message_case()), " instead of Attached"));
    context->TryCancel();
    ok = false;
  }
  if (ok) {
    absl::MutexLock lock(&mu_);
    const v1::Attached& attached = response.attached();
    const int64_t next = attached.next_sequence();
    if (!ever_attached_) {
      std::vector<std::string> channels;
      for (const v1::Channel& c : attached.session().config().channels()) channels.push_back(c.name());
      absl::StatusOr<protocol::BatchShape> shape =
          protocol::BatchShape::Create(std::move(channels), options_.max_batch_samples);
      if (shape.ok()) {
        shape_ = *std::move(shape);
      } else {
        fatal_ = absl::InternalError(
            absl::StrCat("session ", session_id_, ": the server's session has channels no batch can carry (",
                         shape.status().message(), ")"));
      }
      if (absl::Status s = unacked_.Rebase(next); !s.ok()) fatal_ = s;
      ever_attached_ = true;
    } else if (next < unacked_.first_sequence()) {
      fatal_ = absl::DataLossError(absl::StrCat("session ", session_id_, ": the server expects sequence ", next,
                                                " but acknowledged samples up to ", unacked_.first_sequence() - 1,
                                                " before; not re-sending what this client no longer holds"));
    } else if (absl::Status s = unacked_.Resume(next); !s.ok()) {
      fatal_ = absl::FailedPreconditionError(absl::StrCat("session ", session_id_, ": ", s.message()));
    }
    if (!fatal_.ok()) {
      context->TryCancel();
      ok = false;
    } else {
      write_cursor_ = next;
      resend_until_ = unacked_.next_sequence();
      for (Control& c : controls_) c.written = false;
      attached_ = attached;
      ++stats_.attaches;
      stats_.processed_through = std::max(stats_.processed_through, next - 1);
      backoff_.Reset();
    }
  }
  if (!ok) {
    while (stream->Read(&response)) {
    }
    const grpc::Status status = stream->Finish();
    absl::MutexLock lock(&mu_);
    context_ = nullptr;
    return FromGrpc(status, context.get());
  }

  handler_->OnAttached(response.attached());
  std::thread reader(&SampleStreamer::ReadLoop, this, stream.get(), context.get());
  WriteLoop(stream.get(), context.get());
  reader.join();
  const grpc::Status status = stream->Finish();
  absl::MutexLock lock(&mu_);
  context_ = nullptr;
  return FromGrpc(status, context.get());
}

bool SampleStreamer::WriterCanProceed() const {
  if (broken_ || stop_requested_ || !fatal_.ok()) return true;
  for (const Control& c : controls_) {
    if (!c.written && c.position <= write_cursor_) return true;
  }
  if (write_cursor_ < unacked_.next_sequence() && !unacked_.empty()) return true;
  return finish_requested_ && AllDone();
}

void SampleStreamer::WriteLoop(Stream* stream, grpc::ClientContext* context) {
  while (true) {
    v1::StreamRequest request;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(this, &SampleStreamer::WriterCanProceed));
      if (broken_ || stop_requested_ || !fatal_.ok()) break;
      bool have = false;
      for (Control& c : controls_) {
        if (!c.written && c.position <= write_cursor_) {
          request = c.request;
          c.written = true;
          have = true;
          break;
        }
      }
      if (!have && write_cursor_ < unacked_.next_sequence() && !unacked_.empty()) {
        const v1::SampleBatch* batch = unacked_.BatchStartingAt(write_cursor_);
        if (batch == nullptr) {
          // The batch at the cursor was dropped (a consumed rejection): go on from the next one.
          write_cursor_ = unacked_.NextHeldFrom(write_cursor_);
          continue;
        }
        *request.mutable_batch() = *batch;
        if (write_cursor_ < resend_until_ && stats_.attaches > 1) ++stats_.batches_resent;
        ++stats_.batches_written;
        write_cursor_ += batch->t_ns_size();
        have = true;
      }
      if (!have) {
        // finish_requested_ && AllDone(): close the write side, then wait for the server's end.
        writes_done_ = true;
      }
    }
    if (request.message_case() == v1::StreamRequest::MESSAGE_NOT_SET) {
      stream->WritesDone();
      absl::MutexLock lock(&mu_);
      mu_.AwaitWithTimeout(absl::Condition(
                               +[](SampleStreamer* self) ABSL_NO_THREAD_SAFETY_ANALYSIS {
                                 return self->broken_ || self->stop_requested_;
                               },
                               this),
                           options_.finish_timeout);
      if (!broken_) context->TryCancel();  // the server did not end it: everything is acked anyway
      return;
    }
    if (!stream->Write(request)) break;  // the call is over; the reader sees why
  }
  absl::MutexLock lock(&mu_);
  if (stop_requested_ || !fatal_.ok()) context->TryCancel();
}

void SampleStreamer::ReadLoop(Stream* stream, grpc::ClientContext* context) {
  v1::StreamResponse response;
  while (stream->Read(&response)) Dispatch(&response, context);
  absl::MutexLock lock(&mu_);
  broken_ = true;
}

void SampleStreamer::Dispatch(v1::StreamResponse* response, grpc::ClientContext* context) {
  switch (response->message_case()) {
    case v1::StreamResponse::kOutputs: {
      bool deliver;
      {
        absl::MutexLock lock(&mu_);
        deliver = cursor_.Admit(response->mutable_outputs());
      }
      if (deliver) handler_->OnOutputs(response->outputs());
      return;
    }
    case v1::StreamResponse::kChanges: {
      bool deliver;
      {
        absl::MutexLock lock(&mu_);
        deliver = cursor_.Admit(response->mutable_changes());
      }
      if (deliver) handler_->OnChanges(response->changes());
      return;
    }
    case v1::StreamResponse::kEvent: {
      bool deliver;
      {
        absl::MutexLock lock(&mu_);
        deliver = cursor_.Admit(response->event());
      }
      if (deliver) handler_->OnEvent(response->event());
      return;
    }
    case v1::StreamResponse::kAck: {
      {
        absl::MutexLock lock(&mu_);
        unacked_.Acknowledge(response->ack().processed_through());
        stats_.processed_through = std::max(stats_.processed_through, response->ack().processed_through());
      }
      handler_->OnAcknowledgement(response->ack());
      return;
    }
    case v1::StreamResponse::kRejected: {
      const v1::BatchRejected& rejected = response->rejected();
      {
        absl::MutexLock lock(&mu_);
        if (rejected.consumed()) {
          stats_.samples_rejected += unacked_.DropConsumed(rejected.first_sequence(), rejected.samples());
        } else if (rejected.reason() == v1::BatchRejected::REASON_NOT_DURABLE) {
          // Nothing was lost: the batch stays unacknowledged. Resume after a backoff and send it
          // again rather than pile more batches on a server that cannot store them.
          if (!not_durable_) context->TryCancel();
          not_durable_ = true;
        } else if (fatal_.ok()) {
          fatal_ = absl::FailedPreconditionError(
              absl::StrCat("session ", session_id_, ": the batch at sequence ", rejected.first_sequence(), " (",
                           rejected.samples(), " samples) was rejected and not consumed (",
                           v1::BatchRejected::Reason_Name(rejected.reason()), ": ", rejected.message(),
                           "); the streamer cannot fix it"));
          context->TryCancel();
        }
      }
      handler_->OnRejected(rejected);
      return;
    }
    case v1::StreamResponse::kControl: {
      {
        absl::MutexLock lock(&mu_);
        for (auto it = controls_.begin(); it != controls_.end(); ++it) {
          if (it->written) {
            controls_.erase(it);
            break;
          }
        }
      }
      handler_->OnControlResult(response->control());
      return;
    }
    case v1::StreamResponse::kNotice: {
      if (response->notice().kind() == v1::Notice::KIND_SESSION_CLOSED) {
        absl::MutexLock lock(&mu_);
        session_closed_ = true;
        session_closed_message_ = response->notice().message();
      }
      handler_->OnNotice(response->notice());
      return;
    }
    case v1::StreamResponse::kAttached: {
      absl::MutexLock lock(&mu_);
      if (fatal_.ok()) {
        fatal_ = absl::InternalError(absl::StrCat("session ", session_id_, ": a second Attached on one stream"));
        context->TryCancel();
      }
      return;
    }
    default:
      return;  // a message of a newer server: ignored (the proto's compatibility rules)
  }
}

}  // namespace hotfire::client
