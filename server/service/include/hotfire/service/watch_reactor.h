// WatchReactor: one dashboard's WatchSession on gRPC's callback API; the session's WatchSink.
//
// One write in flight and a queue whose length the session reads (Queued) to decimate a slow
// watcher further and then drop it, so a slow dashboard never slows the bench stream: the
// session never waits for a watcher. Owned by gRPC: deletes itself in OnDone.
#ifndef HOTFIRE_SERVICE_WATCH_REACTOR_H_
#define HOTFIRE_SERVICE_WATCH_REACTOR_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/server/session.h"
#include "hotfire/service/hotfire_service.h"
#include "hotfire/service/write_queue.h"

namespace hotfire::service {

class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchResponse>, public server::WatchSink {
 public:
  WatchReactor(HotfireService* service, grpc::CallbackServerContext* context, const v1::WatchRequest& request);

  void Send(v1::WatchResponse response) override;
  size_t Queued() const override { return queued_.load(); }
  void End(absl::Status status) override;

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  ~WatchReactor() override = default;
  void RequestFinish(const grpc::Status& status, bool drop_queue);

  HotfireService* const service_;
  std::shared_ptr<server::Session> session_;
  uint64_t watcher_ = 0;
  bool counted_ = false;
  std::string request_id_;
  std::string session_id_;

  absl::Mutex mu_;
  WriteQueue<v1::WatchResponse> writes_ ABSL_GUARDED_BY(mu_);
  std::atomic<size_t> queued_{0};  // writes_.queued(), readable without the mutex
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_WATCH_REACTOR_H_
