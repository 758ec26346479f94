// SessionClient: the unary calls of hotfire.v1.SessionService (and WatchSession), each with the
// token and ConnectionOptions::call_timeout as its deadline, answering absl::StatusOr with the
// server's status code and message (FromGrpc). The bench stream is SampleStreamer's.
//
// Thread-safe: a SessionClient may be shared by threads (each call has its own context). Watch
// blocks its caller; WatchCanceller ends it from another thread.
#ifndef HOTFIRE_CLIENT_SESSION_CLIENT_H_
#define HOTFIRE_CLIENT_SESSION_CLIENT_H_

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "hotfire/client/connection.h"
#include "hotfire/v1/session_service.grpc.pb.h"

namespace hotfire::client {

// Cancels a Watch in progress (Ctrl-C). Thread-safe; Cancel before the watch starts ends it
// at once.
class WatchCanceller {
 public:
  void Cancel();
  bool cancelled() const;

 private:
  friend class SessionClient;
  void Bind(grpc::ClientContext* context);  // nullptr: unbind
  mutable absl::Mutex mu_;
  grpc::ClientContext* context_ ABSL_GUARDED_BY(mu_) = nullptr;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
};

class SessionClient {
 public:
  // Builds the channel (MakeChannel's errors).
  static absl::StatusOr<SessionClient> Connect(const ConnectionOptions& options);
  SessionClient(std::shared_ptr<grpc::Channel> channel, ConnectionOptions options);

  absl::StatusOr<v1::CreateSessionResponse> CreateSession(const v1::CreateSessionRequest& request) const;
  absl::StatusOr<v1::Session> GetSession(std::string_view session_id) const;
  absl::StatusOr<v1::ListSessionsResponse> ListSessions(const v1::ListSessionsRequest& request) const;
  // Every session of the caller's tenant, following next_page_token to the end (newest first).
  // A server that hands back a token it gave before: INTERNAL (rather than looping).
  absl::StatusOr<std::vector<v1::Session>> ListAll(bool include_closed, int32_t page_size = 0) const;
  // The same for any request (its filters, `archived` for the run archive), from its first page,
  // stopping once `max_sessions` are listed (0: no limit).
  absl::StatusOr<std::vector<v1::Session>> ListAll(v1::ListSessionsRequest request, int64_t max_sessions = 0) const;
  absl::StatusOr<v1::RunSummary> CloseSession(std::string_view session_id, std::string_view reason) const;
  absl::StatusOr<v1::RunExport> ExportSession(std::string_view session_id) const;
  absl::StatusOr<v1::AlarmEvent> AcknowledgeAlarm(std::string_view session_id, const v1::Acknowledge& ack) const;
  absl::StatusOr<v1::ServerInfo> GetServerInfo() const;

  // Follows WatchSession until the server ends it, `on_message` returns false (OK), or
  // `canceller` cancels it (CANCELLED). No deadline. Returns the stream's final status.
  absl::Status Watch(const v1::WatchRequest& request,
                     const std::function<bool(const v1::WatchResponse&)>& on_message,
                     WatchCanceller* canceller = nullptr) const;

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  const ConnectionOptions& options() const { return options_; }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  ConnectionOptions options_;
  std::shared_ptr<v1::SessionService::Stub> stub_;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_SESSION_CLIENT_H_
