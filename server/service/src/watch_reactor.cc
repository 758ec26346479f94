#include "hotfire/service/watch_reactor.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace hotfire::service {

WatchReactor::WatchReactor(HotfireService* service, grpc::CallbackServerContext* context,
                           const v1::WatchRequest& request)
    : service_(service), session_id_(request.session_id()) {
  absl::StatusOr<HotfireService::CallInfo> call = service_->Authorize(context, server::Role::kViewer, "WatchSession");
  if (!call.ok()) {
    RequestFinish(ToGrpc(call.status()), false);
    return;
  }
  request_id_ = call->request_id;
  absl::StatusOr<std::shared_ptr<server::Session>> session =
      service_->FindForCall(context, *call, request.session_id());
  if (!session.ok()) {
    RequestFinish(ToGrpc(context, session.status()), false);
    return;
  }
  // The server-wide watcher quota is the registry's (admission.h); the session's own is checked
  // by AddWatcher.
  if (absl::Status admitted = service_->registry()->AdmitWatcher(); !admitted.ok()) {
    RequestFinish(ToGrpc(admitted), false);
    return;
  }
  counted_ = true;
  absl::StatusOr<uint64_t> watcher = (*session)->AddWatcher(request, this, absl::Now());
  if (!watcher.ok()) {
    RequestFinish(ToGrpc(watcher.status()), false);
    return;
  }
  session_ = *std::move(session);
  watcher_ = *watcher;
  service_->log()->Info("watch_started", {{"request_id", request_id_},
                                          {"session", session_id_},
                                          {"peer", context->peer()},
                                          {"max_points_per_second", static_cast<int64_t>(request.max_points_per_second())}});
}

void WatchReactor::Send(v1::WatchResponse response) {
  v1::WatchResponse* start = nullptr;
  {
    absl::MutexLock lock(&mu_);
    if (writes_.Push(std::move(response))) start = writes_.in_flight();
    queued_.store(writes_.queued());
  }
  if (start != nullptr) StartWrite(start);
}

void WatchReactor::End(absl::Status status) {
  RequestFinish(ToGrpc(status), /*drop_queue=*/status.code() == absl::StatusCode::kResourceExhausted);
}

void WatchReactor::RequestFinish(const grpc::Status& status, bool drop_queue) {
  bool finish_now = false;
  {
    absl::MutexLock lock(&mu_);
    // Dropping, keep the last message (the notice saying why) so the dashboard learns it.
    finish_now = writes_.RequestFinish(status, drop_queue ? 1 : WriteQueue<v1::WatchResponse>::kKeepAll);
    queued_.store(writes_.queued());
  }
  if (finish_now) Finish(status);
}

void WatchReactor::OnWriteDone(bool ok) {
  WriteQueue<v1::WatchResponse>::AfterWrite next;
  v1::WatchResponse* start = nullptr;
  {
    absl::MutexLock lock(&mu_);
    next = writes_.WriteDone(ok, grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed: the watch broke"));
    if (next.start_write) start = writes_.in_flight();
    queued_.store(writes_.queued());
  }
  if (start != nullptr) StartWrite(start);
  if (next.finish) Finish(next.status);
}

void WatchReactor::OnCancel() {
  RequestFinish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"), true);
}

void WatchReactor::OnDone() {
  if (session_ != nullptr) session_->RemoveWatcher(watcher_);
  if (counted_) service_->registry()->ReleaseWatcher();
  if (session_ != nullptr) {
    service_->log()->Info("watch_ended", {{"request_id", request_id_}, {"session", session_id_}});
  }
  delete this;
}

}  // namespace hotfire::service
