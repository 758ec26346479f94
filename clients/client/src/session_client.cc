#include "hotfire/client/session_client.h"

#include <set>
#include <utility>

#include "absl/strings/str_cat.h"

namespace hotfire::client {

void WatchCanceller::Cancel() {
  absl::MutexLock lock(&mu_);
  cancelled_ = true;
  if (context_ != nullptr) context_->TryCancel();
}

bool WatchCanceller::cancelled() const {
  absl::MutexLock lock(&mu_);
  return cancelled_;
}

void WatchCanceller::Bind(grpc::ClientContext* context) {
  absl::MutexLock lock(&mu_);
  context_ = context;
  if (cancelled_ && context_ != nullptr) context_->TryCancel();
}

absl::StatusOr<SessionClient> SessionClient::Connect(const ConnectionOptions& options) {
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(options);
  if (!channel.ok()) return channel.status();
  return SessionClient(*std::move(channel), options);
}

SessionClient::SessionClient(std::shared_ptr<grpc::Channel> channel, ConnectionOptions options)
    : channel_(std::move(channel)), options_(std::move(options)), stub_(v1::SessionService::NewStub(channel_)) {}

absl::StatusOr<v1::CreateSessionResponse> SessionClient::CreateSession(const v1::CreateSessionRequest& request) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::CreateSessionResponse response;
  if (absl::Status s = FromGrpc(stub_->CreateSession(context.get(), request, &response), context.get()); !s.ok()) return s;
  return response;
}

absl::StatusOr<v1::Session> SessionClient::GetSession(std::string_view session_id) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::GetSessionRequest request;
  request.set_session_id(std::string(session_id));
  v1::Session response;
  if (absl::Status s = FromGrpc(stub_->GetSession(context.get(), request, &response), context.get()); !s.ok()) return s;
  return response;
}

absl::StatusOr<v1::ListSessionsResponse> SessionClient::ListSessions(const v1::ListSessionsRequest& request) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::ListSessionsResponse response;
  if (absl::Status s = FromGrpc(stub_->ListSessions(context.get(), request, &response), context.get()); !s.ok()) return s;
  return response;
}

absl::StatusOr<std::vector<v1::Session>> SessionClient::ListAll(bool include_closed, int32_t page_size) const {
  v1::ListSessionsRequest request;
  request.set_include_closed(include_closed);
  request.set_page_size(page_size);
  return ListAll(std::move(request));
}

absl::StatusOr<std::vector<v1::Session>> SessionClient::ListAll(v1::ListSessionsRequest request,
                                                                int64_t max_sessions) const {
  std::vector<v1::Session> sessions;
  std::set<std::string> tokens_seen;
  request.clear_page_token();
  const auto full = [&] { return max_sessions > 0 && static_cast<int64_t>(sessions.size()) >= max_sessions; };
  while (true) {
    absl::StatusOr<v1::ListSessionsResponse> page = ListSessions(request);
    if (!page.ok()) return page.status();
    for (v1::Session& s : *page->mutable_sessions()) {
      if (full()) break;
      sessions.push_back(std::move(s));
    }
    if (page->next_page_token().empty() || full()) return sessions;
    if (!tokens_seen.insert(page->next_page_token()).second) {
      return absl::InternalError(absl::StrCat("ListSessions: the server repeated the page token '",
                                              page->next_page_token(), "' after ", sessions.size(), " sessions"));
    }
    request.set_page_token(page->next_page_token());
  }
}

absl::StatusOr<v1::RunSummary> SessionClient::CloseSession(std::string_view session_id, std::string_view reason) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::CloseSessionRequest request;
  request.set_session_id(std::string(session_id));
  request.set_reason(std::string(reason));
  v1::CloseSessionResponse response;
  if (absl::Status s = FromGrpc(stub_->CloseSession(context.get(), request, &response), context.get()); !s.ok()) return s;
  return std::move(*response.mutable_summary());
}

absl::StatusOr<v1::RunExport> SessionClient::ExportSession(std::string_view session_id) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::ExportSessionRequest request;
  request.set_session_id(std::string(session_id));
  v1::RunExport response;
  if (absl::Status s = FromGrpc(stub_->ExportSession(context.get(), request, &response), context.get()); !s.ok()) return s;
  return response;
}

absl::StatusOr<v1::AlarmEvent> SessionClient::AcknowledgeAlarm(std::string_view session_id,
                                                               const v1::Acknowledge& ack) const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::AcknowledgeAlarmRequest request;
  request.set_session_id(std::string(session_id));
  *request.mutable_acknowledge() = ack;
  v1::AlarmEvent response;
  if (absl::Status s = FromGrpc(stub_->AcknowledgeAlarm(context.get(), request, &response), context.get()); !s.ok()) return s;
  return response;
}

absl::StatusOr<v1::ServerInfo> SessionClient::GetServerInfo() const {
  auto context = NewContext(options_, options_.call_timeout);
  v1::ServerInfo response;
  if (absl::Status s = FromGrpc(stub_->GetServerInfo(context.get(), v1::GetServerInfoRequest(), &response), context.get()); !s.ok()) {
    return s;
  }
  return response;
}

absl::Status SessionClient::Watch(const v1::WatchRequest& request,
                                  const std::function<bool(const v1::WatchResponse&)>& on_message,
                                  WatchCanceller* canceller) const {
  auto context = NewContext(options_);
  if (canceller != nullptr) canceller->Bind(context.get());
  std::unique_ptr<grpc::ClientReader<v1::WatchResponse>> reader = stub_->WatchSession(context.get(), request);
  v1::WatchResponse response;
  bool stopped_by_caller = false;
  while (reader->Read(&response)) {
    if (!on_message(response)) {
      stopped_by_caller = true;
      context->TryCancel();
      break;
    }
  }
  if (stopped_by_caller) {
    while (reader->Read(&response)) {
    }
  }
  const grpc::Status status = reader->Finish();
  if (canceller != nullptr) canceller->Bind(nullptr);
  if (stopped_by_caller) return absl::OkStatus();
  return FromGrpc(status, context.get());
}

}  // namespace hotfire::client
