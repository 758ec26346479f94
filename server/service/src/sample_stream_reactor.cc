#include "hotfire/service/sample_stream_reactor.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "hotfire/protocol/status_reason.h"

namespace hotfire::service {

namespace {

constexpr absl::Duration kThrottleNoticeInterval = absl::Seconds(5);

std::string_view EventKindName(v1::AlarmEvent::Kind kind) {
  switch (kind) {
    case v1::AlarmEvent::KIND_RAISED: return "alarm_raised";
    case v1::AlarmEvent::KIND_CLEARED: return "alarm_cleared";
    case v1::AlarmEvent::KIND_ACKNOWLEDGED: return "alarm_acknowledged";
    default: return "alarm_event";
  }
}

}  // namespace

SampleStreamReactor::SampleStreamReactor(HotfireService* service, grpc::CallbackServerContext* context)
    : service_(service), context_(context), handle_(std::make_shared<TimerHandle>()) {
  {
    absl::MutexLock lock(&handle_->mu);
    handle_->reactor = this;
  }
  service_->open_streams_counter()++;
  if (service_->options().stream_rpc_started) service_->options().stream_rpc_started();
  absl::StatusOr<HotfireService::CallInfo> call = service_->Authorize(context, server::Role::kWriter, "StreamSamples");
  if (!call.ok()) {
    service_->log()->Warning("stream_refused", {{"peer", context->peer()},
                                                {"code", absl::StatusCodeToString(call.status().code())},
                                                {"reason", std::string(call.status().message())}});
    RequestFinish(ToGrpc(call.status()), /*drop_queue=*/false);
    return;
  }
  call_ = *std::move(call);
  bucket_ = service_->TenantBucket(call_->principal);
  {
    absl::MutexLock lock(&mu_);
    reading_ = true;
  }
  StartRead(&read_buffer_);
}

SampleStreamReactor::~SampleStreamReactor() = default;

void SampleStreamReactor::Send(v1::StreamResponse response) {
  LogResponse(response);
  // Once the stream is ending, Push drops the message: the session's buffer keeps it for a resume.
  v1::StreamResponse* start = nullptr;
  {
    absl::MutexLock lock(&mu_);
    if (writes_.Push(std::move(response))) start = writes_.in_flight();
  }
  if (start != nullptr) StartWriteOf(*start);
}

void SampleStreamReactor::End(absl::Status status) {
  const bool taken_over = status.code() == absl::StatusCode::kAborted && !protocol::IsSessionLost(status);
  if (taken_over) {
    service_->log()->Info("stream_taken_over", {{"request_id", call_ ? call_->request_id : ""},
                                                {"session", session_id_},
                                                {"peer", context_->peer()}});
  }
  RequestFinish(ToGrpc(status), /*drop_queue=*/taken_over);
}

void SampleStreamReactor::RequestFinish(const grpc::Status& status, bool drop_queue) {
  bool finish_now = false;
  {
    absl::MutexLock lock(&mu_);
    finish_now = writes_.RequestFinish(status, drop_queue ? 0 : WriteQueue<v1::StreamResponse>::kKeepAll);
  }
  if (finish_now) Finish(status);
}

void SampleStreamReactor::OnReadDone(bool ok) {
  {
    absl::MutexLock lock(&mu_);
    reading_ = false;
    if (writes_.finish_requested()) return;
  }
  if (!ok) {  // the client closed its side, or the connection broke
    if (session_ != nullptr) session_->Detach(attachment_);
    RequestFinish(grpc::Status::OK, /*drop_queue=*/false);
    return;
  }
  ++frames_read_;
  if (!grpc::SerializationTraits<v1::StreamRequest>::Deserialize(&read_buffer_, &request_).ok()) {
    // Nothing of it is processed, and nothing after it: the bench must know, not guess.
    if (session_ != nullptr) session_->Detach(attachment_);
    service_->log()->Warning("stream_frame_refused", {{"request_id", call_->request_id},
                                                      {"session", session_id_},
                                                      {"frame", frames_read_}});
    RequestFinish(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                               absl::StrCat("StreamSamples: message ", frames_read_,
                                            " of the stream is not a hotfire.v1.StreamRequest (it does not parse); "
                                            "it and everything after it are unprocessed: attach again and resend")),
                  /*drop_queue=*/false);
    return;
  }
  const absl::Duration wait = Handle(request_);
  bool slices_left = false;
  {
    absl::MutexLock lock(&mu_);
    slices_left = batch_pending_;
  }
  if (slices_left) {
    // The last thing this reaction does: the slice threads may start the next read (and so the
    // next OnReadDone) as soon as the batch is done. The quota's wait is taken then.
    PostSlice(&service_->slice_work(), handle_, session_);
    return;
  }
  ScheduleNextRead(wait);
}

void SampleStreamReactor::PostSlice(BlockingWork* work, std::shared_ptr<TimerHandle> handle,
                                    std::shared_ptr<server::Session> session) {
  auto slice = [work, handle, session]() mutable { RunSlice(work, std::move(handle), std::move(session)); };
  // One slice of one batch waits per stream at most, so the queue is bounded by the streams; if
  // it were ever full, the slice runs here rather than be lost.
  if (!work->Post(slice)) slice();
}

void SampleStreamReactor::RunSlice(BlockingWork* work, std::shared_ptr<TimerHandle> handle,
                                   std::shared_ptr<server::Session> session) {
  // The session's work, whether or not the stream is still there: the batch is in the journal.
  if (session->ContinueBatch()) {
    // To the back of the queue: streams with large batches take turns.
    PostSlice(work, std::move(handle), std::move(session));
    return;
  }
  absl::MutexLock lock(&handle->mu);
  SampleStreamReactor* self = handle->reactor;
  if (self == nullptr) return;  // done meanwhile
  {
    absl::MutexLock inner(&self->mu_);
    self->batch_pending_ = false;
  }
  self->ScheduleNextRead(self->bucket_->Wait(absl::Now()));
}

void SampleStreamReactor::StartWriteOf(const v1::StreamResponse& message) {
  bool own_buffer = false;
  write_buffer_.Clear();  // the previous write is done: its bytes can go
  const grpc::Status serialized =
      grpc::SerializationTraits<v1::StreamResponse>::Serialize(message, &write_buffer_, &own_buffer);
  if (!serialized.ok()) {  // only a message over 2 GiB: the session never makes one
    Finish(grpc::Status(grpc::StatusCode::INTERNAL, "a response could not be serialised"));
    return;
  }
  StartWrite(&write_buffer_);
}

absl::Duration SampleStreamReactor::Handle(v1::StreamRequest& request) {
  const absl::Time now = absl::Now();
  if (request.has_attach()) {
    if (session_ != nullptr) {
      RequestFinish(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                                 "attach may only be the first message of a stream"),
                    false);
    } else {
      HandleAttach(request.attach());
    }
    return absl::ZeroDuration();
  }
  if (session_ == nullptr) {
    RequestFinish(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                               "the first message of StreamSamples must be an attach"),
                  false);
    return absl::ZeroDuration();
  }
  const server::Caller caller{call_->principal.tenant, call_->principal.label, call_->request_id};
  absl::Status status;
  absl::Duration wait = absl::ZeroDuration();
  switch (request.message_case()) {
    case v1::StreamRequest::kBatch: {
      const int64_t samples = request.batch().t_ns_size();
      // The session steps a bounded slice here; the rest goes to the service's slice threads, and
      // the next read waits until the batch is done (backpressure, as for a full queue).
      absl::StatusOr<bool> more = session_->StartBatch(attachment_, std::move(*request.mutable_batch()), now);
      status = more.status();
      if (more.ok() && *more) {
        absl::MutexLock lock(&mu_);
        batch_pending_ = true;  // OnReadDone posts the slices, last: no read starts before they end
      }
      wait = bucket_->Take(samples, now);
      // Said at most every few seconds, so a bench sending too fast learns why it is held back.
      if (wait > absl::ZeroDuration() && now - last_throttle_notice_ > kThrottleNoticeInterval) {
        last_throttle_notice_ = now;
        v1::StreamResponse notice;
        notice.mutable_notice()->set_kind(v1::Notice::KIND_THROTTLED);
        notice.mutable_notice()->set_message(absl::StrFormat(
            "tenant '%s' is over its quota of %g samples per second: reads are delayed (nothing is dropped)",
            call_->principal.tenant, bucket_->rate()));
        Send(std::move(notice));
      }
      break;
    }
    case v1::StreamRequest::kArm:
      status = session_->ApplyArm(attachment_, request.arm(), caller, now);
      break;
    case v1::StreamRequest::kAcknowledge:
      status = session_->ApplyAcknowledge(attachment_, request.acknowledge(), caller, now);
      break;
    default: {
      // An empty message, or a kind this server does not know (a newer client): answered, the
      // stream stays up.
      v1::StreamResponse response;
      response.mutable_control()->set_ok(false);
      response.mutable_control()->set_message(
          absl::StrCat("unknown or empty StreamRequest (case ", request.message_case(), ")"));
      Send(std::move(response));
      break;
    }
  }
  // ABORTED (taken over) and a closed session were already ended by the session itself; this
  // is a no-op then.
  if (!status.ok()) {
    RequestFinish(ToGrpc(status), status.code() == absl::StatusCode::kAborted && !protocol::IsSessionLost(status));
  }
  return wait;
}

void SampleStreamReactor::HandleAttach(const v1::Attach& attach) {
  absl::StatusOr<std::shared_ptr<server::Session>> session =
      service_->FindForCall(context_, *call_, attach.session_id(), /*routing_key_required=*/true);
  if (!session.ok()) {
    service_->log()->Warning("attach_refused", {{"request_id", call_->request_id},
                                                {"session", attach.session_id()},
                                                {"code", absl::StatusCodeToString(session.status().code())},
                                                {"reason", std::string(session.status().message())}});
    RequestFinish(ToGrpc(context_, session.status()), false);
    return;
  }
  session_id_ = attach.session_id();
  const server::Caller caller{call_->principal.tenant, call_->principal.label, call_->request_id};
  absl::StatusOr<uint64_t> attachment = (*session)->Attach(attach, this, caller, absl::Now());
  if (!attachment.ok()) {
    service_->log()->Warning("attach_refused", {{"request_id", call_->request_id},
                                                {"session", session_id_},
                                                {"code", absl::StatusCodeToString(attachment.status().code())},
                                                {"reason", std::string(attachment.status().message())}});
    RequestFinish(ToGrpc(attachment.status()), false);
    return;
  }
  session_ = *std::move(session);
  attachment_ = *attachment;
}

void SampleStreamReactor::ScheduleNextRead(absl::Duration wait) {
  {
    absl::MutexLock lock(&mu_);
    if (writes_.finish_requested() || reading_ || timer_pending_ || batch_pending_) return;
    if (writes_.queued() >= static_cast<size_t>(service_->options().max_stream_queue)) {
      read_paused_ = true;  // OnWriteDone resumes
      return;
    }
    if (wait > absl::ZeroDuration()) {
      timer_pending_ = true;
    } else {
      reading_ = true;
    }
  }
  if (wait > absl::ZeroDuration()) {
    std::shared_ptr<TimerHandle> handle = handle_;
    service_->delayed_calls().RunAt(absl::Now() + wait, [handle] {
      absl::MutexLock lock(&handle->mu);
      SampleStreamReactor* self = handle->reactor;
      if (self == nullptr) return;  // done meanwhile
      {
        absl::MutexLock inner(&self->mu_);
        self->timer_pending_ = false;
      }
      self->ScheduleNextRead(self->bucket_->Wait(absl::Now()));
    });
    return;
  }
  StartRead(&read_buffer_);
}

void SampleStreamReactor::OnWriteDone(bool ok) {
  WriteQueue<v1::StreamResponse>::AfterWrite next;
  v1::StreamResponse* start = nullptr;
  bool resume = false;
  {
    absl::MutexLock lock(&mu_);
    // A failed write means the stream broke: nothing more will be written.
    next = writes_.WriteDone(ok, grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed: the stream broke"));
    if (next.start_write) start = writes_.in_flight();
    if (read_paused_ && !writes_.finish_requested() &&
        writes_.queued() <= static_cast<size_t>(service_->options().max_stream_queue) / 2) {
      read_paused_ = false;
      resume = true;
    }
  }
  if (start != nullptr) StartWriteOf(*start);
  if (next.finish) Finish(next.status);
  if (resume) ScheduleNextRead(bucket_ ? bucket_->Wait(absl::Now()) : absl::ZeroDuration());
}

void SampleStreamReactor::OnCancel() {
  RequestFinish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"), /*drop_queue=*/true);
}

void SampleStreamReactor::OnDone() {
  {
    absl::MutexLock lock(&handle_->mu);  // waits for a running timer callback
    handle_->reactor = nullptr;
  }
  if (session_ != nullptr) session_->Detach(attachment_);
  service_->open_streams_counter()--;
  grpc::Status status;
  {
    absl::MutexLock lock(&mu_);
    status = writes_.finish_status();
  }
  if (service_->options().stream_rpc_finished) {
    service_->options().stream_rpc_finished(static_cast<int>(status.error_code()),
                                            absl::ToDoubleSeconds(absl::Now() - start_));
  }
  if (call_) {
    service_->log()->Info("stream_ended", {{"request_id", call_->request_id},
                                           {"session", session_id_},
                                           {"code", static_cast<int>(status.error_code())},
                                           {"reason", status.error_message()}});
  }
  delete this;
}

void SampleStreamReactor::LogResponse(const v1::StreamResponse& response) {
  // Outputs, changes and acknowledgements (nearly every message) are not logged: nothing to
  // build for them, not even the request id's copy.
  const v1::StreamResponse::MessageCase kind = response.message_case();
  if (kind != v1::StreamResponse::kAttached && kind != v1::StreamResponse::kEvent &&
      kind != v1::StreamResponse::kRejected && kind != v1::StreamResponse::kControl) {
    return;
  }
  StructuredLog* log = service_->log();
  const std::string request_id = call_ ? call_->request_id : "";
  switch (kind) {
    case v1::StreamResponse::kAttached: {
      const v1::Attached& a = response.attached();
      // The events replayed after it were logged when they happened (on an earlier stream).
      replayed_events_to_skip_ = a.replayed_events();
      log->Info(a.resumed() ? "stream_resumed" : "stream_attached",
                {{"request_id", request_id},
                 {"session", a.session().session_id()},
                 {"run_id", a.session().run_id()},
                 {"peer", context_->peer()},
                 {"next_sequence", a.next_sequence()},
                 {"took_over", a.took_over()},
                 {"replayed_outputs_from", a.replayed_outputs_from()},
                 {"replayed_events", a.replayed_events()}});
      break;
    }
    case v1::StreamResponse::kEvent: {
      if (replayed_events_to_skip_ > 0) {
        --replayed_events_to_skip_;
        break;
      }
      const v1::AlarmEvent& e = response.event();
      // An acknowledgement is logged where it is made (the stream's control below, or the
      // AcknowledgeAlarm call), with who made it; its echo to the stream is not logged again.
      if (e.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED) break;
      log->Info(EventKindName(e.kind()), {{"request_id", request_id},
                                          {"session", session_id_},
                                          {"event_id", e.id()},
                                          {"detector", e.detector_name()},
                                          {"flag", e.flag()},
                                          {"start_ns", e.start_ns()},
                                          {"decided_sequence", e.decided_sequence()},
                                          {"by", e.acknowledged_by()}});
      break;
    }
    case v1::StreamResponse::kRejected: {
      const v1::BatchRejected& r = response.rejected();
      log->Warning("batch_rejected", {{"request_id", request_id},
                                      {"session", session_id_},
                                      {"first_sequence", r.first_sequence()},
                                      {"samples", r.samples()},
                                      {"reason", v1::BatchRejected::Reason_Name(r.reason())},
                                      {"message", r.message()},
                                      {"consumed", r.consumed()},
                                      {"next_sequence", r.next_sequence()}});
      break;
    }
    case v1::StreamResponse::kControl: {
      const v1::ControlResult& c = response.control();
      if (c.has_arm()) {
        log->Info(c.arm().armed() ? "detector_armed" : "detector_disarmed",
                  {{"request_id", request_id},
                   {"session", session_id_},
                   {"detector", c.arm().detector().empty() ? "*" : c.arm().detector()},
                   {"ok", c.ok()},
                   {"message", c.message()},
                   {"applied_from_sequence", c.applied_from_sequence()}});
      } else if (c.has_acknowledge() && c.ok()) {
        log->Info("alarm_acknowledged", {{"request_id", request_id},
                                         {"session", session_id_},
                                         {"event_id", c.acknowledge().event_id()},
                                         {"by", c.acknowledge().by()},
                                         {"token", call_ ? call_->principal.label : ""},
                                         {"via", "StreamSamples"}});
      } else if (!c.ok()) {
        log->Warning("control_refused", {{"request_id", request_id}, {"session", session_id_}, {"message", c.message()}});
      }
      break;
    }
    default:
      break;
  }
}

}  // namespace hotfire::service
