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
      service_->registry()->Find(call->principal.tenant, request.session_id());
  if (!session.ok()) {
    RequestFinish(ToGrpc(session.status()), false);
    return;
  }
  const int limit = service_->options().max_watchers_total;
  if (service_->open_watchers_counter().fetch_add(1) >= limit) {
    service_->open_watchers_counter()--;
    RequestFinish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                               absl::StrCat("watchers: the server's limit of ", limit, " is reached")),
                  false);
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
  bool start = false;
  {
    absl::MutexLock lock(&mu_);
    if (finish_requested_) return;
    if (!writing_) {
      in_flight_ = std::move(response);
      writing_ = start = true;
    } else {
      queue_.push_back(std::move(response));
      queued_.store(queue_.size());
    }
  }
  if (start) StartWrite(&in_flight_);
}

void WatchReactor::End(absl::Status status) {
  RequestFinish(ToGrpc(status), /*drop_queue=*/status.code() == absl::StatusCode::kResourceExhausted);
}

void WatchReactor::RequestFinish(const grpc::Status& status, bool drop_queue) {
  bool finish_now = false;
  {
    absl::MutexLock lock(&mu_);
    if (finish_requested_) return;
    finish_requested_ = true;
    finish_status_ = status;
    if (drop_queue) {
      // Keep the last message (the notice saying why) so the dashboard learns it was dropped.
      while (queue_.size() > 1) queue_.pop_front();
      queued_.store(queue_.size());
    }
    if (!writing_ && !finish_called_) finish_called_ = finish_now = true;
  }
  if (finish_now) Finish(status);
}

void WatchReactor::OnWriteDone(bool ok) {
  bool start = false, finish = false;
  grpc::Status status;
  {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    if (!ok) {
      queue_.clear();
      if (!finish_requested_) {
        finish_requested_ = true;
        finish_status_ = grpc::Status(grpc::StatusCode::UNAVAILABLE, "write failed: the watch broke");
      }
    } else if (!queue_.empty()) {
      in_flight_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = start = true;
    }
    queued_.store(queue_.size());
    if (finish_requested_ && !writing_ && !finish_called_) {
      finish_called_ = finish = true;
      status = finish_status_;
    }
  }
  if (start) StartWrite(&in_flight_);
  if (finish) Finish(status);
}

void WatchReactor::OnCancel() {
  RequestFinish(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled by the client"), true);
}

void WatchReactor::OnDone() {
  if (session_ != nullptr) session_->RemoveWatcher(watcher_);
  if (counted_) service_->open_watchers_counter()--;
  if (session_ != nullptr) {
    service_->log()->Info("watch_ended", {{"request_id", request_id_}, {"session", session_id_}});
  }
  delete this;
}

}  // namespace hotfire::service
