#include "hotfire/service/hotfire_service.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <thread>
#include <utility>

#include "absl/random/random.h"
#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/session_filter.h"
#include "hotfire/protocol/authorization.h"
#include "hotfire/protocol/routing_metadata.h"
#include "hotfire/protocol/status_reason.h"
#include "hotfire/service/sample_stream_reactor.h"
#include "hotfire/service/watch_reactor.h"

namespace hotfire::service {

namespace {

constexpr size_t kMaxRequestIdLength = 64;

std::string_view Metadata(const grpc::CallbackServerContext* context, std::string_view key) {
  const auto& md = context->client_metadata();
  auto it = md.find(grpc::string_ref(key.data(), key.size()));
  if (it == md.end()) return {};
  return std::string_view(it->second.data(), it->second.size());
}

// The caller's x-request-id when it is short and printable, else a fresh one.
std::string RequestId(const grpc::CallbackServerContext* context) {
  std::string_view given = Metadata(context, "x-request-id");
  bool usable = !given.empty() && given.size() <= kMaxRequestIdLength;
  for (char c : given) usable = usable && absl::ascii_isgraph(static_cast<unsigned char>(c)) && c != '"';
  if (usable) return std::string(given);
  static absl::Mutex mu(absl::kConstInit);
  static absl::BitGen* gen = new absl::BitGen();
  absl::MutexLock lock(&mu);
  return absl::StrFormat("r-%016x", absl::Uniform<uint64_t>(*gen));
}

bool OverTls(const grpc::CallbackServerContext* context) {
  const auto auth = context->auth_context();
  if (auth == nullptr) return false;
  for (const grpc::string_ref& value : auth->FindPropertyValues(GRPC_TRANSPORT_SECURITY_TYPE_PROPERTY_NAME)) {
    if (std::string_view(value.data(), value.size()) == "ssl") return true;
  }
  return false;
}

grpc::ServerUnaryReactor* Finish(grpc::CallbackServerContext* context, const absl::Status& status) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(ToGrpc(context, status));
  return reactor;
}

// Whether the registry's failure to find a session may be a run the archive holds: NOT_FOUND
// (forgotten after --closed_retention_s), or session-lost (an id from an earlier life of this
// instance, closed then and not recovered since).
bool MayBeArchived(const absl::Status& status) {
  return absl::IsNotFound(status) || protocol::IsSessionLost(status);
}

absl::Status ArchiveBusy() {
  return absl::ResourceExhaustedError("the run archive has too many queries waiting; try again shortly");
}

}  // namespace

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

grpc::Status ToGrpc(grpc::CallbackServerContext* context, const absl::Status& status) {
  const std::string reason = protocol::StatusReason(status);
  if (!reason.empty()) context->AddTrailingMetadata(protocol::kReasonTrailer, reason);
  return ToGrpc(status);
}

absl::Status HotfireService::CheckRoutingKey(const grpc::CallbackServerContext* context, std::string_view run_id,
                                             std::string_view what, bool routing_key_required) const {
  const std::string_view key = Metadata(context, protocol::kRunIdMetadata);
  if (key.empty()) {
    if (routing_key_required && options_.require_routing_key) {
      return absl::InvalidArgumentError(absl::StrCat(
          protocol::kRunIdMetadata, " metadata: missing; this server sits behind a proxy routing by run and requires it (",
          std::string(what), " has run id '", std::string(run_id), "')"));
    }
    return absl::OkStatus();
  }
  if (key != run_id) {
    // Bounded in the message: the key is the client's.
    const std::string_view shown = key.substr(0, 160);
    return absl::InvalidArgumentError(absl::StrCat(protocol::kRunIdMetadata, " metadata: '", std::string(shown),
                                                   key.size() > shown.size() ? "...'" : "'",
                                                   " is not the run id of ", std::string(what), " ('",
                                                   std::string(run_id),
                                                   "'); a proxy routing by run would send this call elsewhere"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<server::Session>> HotfireService::FindForCall(const grpc::CallbackServerContext* context,
                                                                             const CallInfo& call,
                                                                             const std::string& session_id,
                                                                             bool routing_key_required) const {
  absl::StatusOr<std::shared_ptr<server::Session>> session = registry_->Find(call.principal.tenant, session_id);
  if (!session.ok()) return session;
  if (absl::Status routed = CheckRoutingKey(context, (*session)->run_id(), absl::StrCat("session ", session_id),
                                            routing_key_required);
      !routed.ok()) {
    return routed;
  }
  return session;
}

HotfireService::HotfireService(ServiceOptions options, server::SessionRegistry* registry,
                               server::TenantRegistry* tenants, StructuredLog* log)
    : options_(std::move(options)), registry_(registry), tenants_(tenants), log_(log), start_time_(absl::Now()) {
  const int slice_threads = options_.slice_threads > 0
                                ? options_.slice_threads
                                : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // At most one slice waits per stream; the bound is only a backstop (PostSlice runs a slice
  // itself if it were ever reached).
  slice_work_ = std::make_unique<BlockingWork>(slice_threads, size_t{1} << 20, "hotfire-slice");
  create_work_ = std::make_unique<BlockingWork>(std::max(1, options_.create_threads),
                                                std::max<size_t>(1, options_.create_max_queued), "hotfire-create");
  if (options_.archive != nullptr) {
    archive_work_ = std::make_unique<BlockingWork>(std::max(1, options_.archive_threads),
                                                   std::max<size_t>(1, options_.archive_max_queued), "hotfire-archive");
  }
}

HotfireService::~HotfireService() = default;

absl::StatusOr<HotfireService::CallInfo> HotfireService::Authorize(grpc::CallbackServerContext* context,
                                                                  server::Role needed,
                                                                  std::string_view method) const {
  CallInfo info;
  info.peer = context->peer();
  info.request_id = RequestId(context);
  const std::string_view authorization = Metadata(context, protocol::kAuthorizationMetadata);
  if (authorization.empty()) {
    return absl::UnauthenticatedError("missing 'authorization: Bearer <token>' metadata");
  }
  absl::StatusOr<std::string_view> token = protocol::BearerToken(authorization);
  if (!token.ok()) return token.status();
  if (!OverTls(context) && !server::IsLoopbackPeer(info.peer) && !options_.allow_insecure_tokens_from_any_peer) {
    return absl::UnauthenticatedError(absl::StrCat("tokens are accepted over plaintext only from loopback (peer ",
                                                   info.peer, "); connect with TLS"));
  }
  absl::StatusOr<server::Principal> principal = tenants_->Authenticate(*token);
  if (!principal.ok()) return principal.status();
  if (static_cast<int>(principal->role) < static_cast<int>(needed)) {
    return absl::PermissionDeniedError(absl::StrCat("role ", std::string(server::RoleName(principal->role)),
                                                    " may not call ", std::string(method), " (needs ",
                                                    std::string(server::RoleName(needed)), ")"));
  }
  info.principal = *std::move(principal);
  return info;
}

std::shared_ptr<server::TokenBucket> HotfireService::TenantBucket(const server::Principal& principal) {
  absl::MutexLock lock(&buckets_mu_);
  std::shared_ptr<server::TokenBucket>& bucket = buckets_[principal.tenant];
  const double rate = principal.quotas.max_samples_per_second;
  const double burst = principal.quotas.burst_s;
  if (bucket == nullptr) {
    bucket = std::make_shared<server::TokenBucket>(rate, burst, absl::Now());
  } else if (bucket->rate() != rate) {
    bucket->SetRate(rate, burst, absl::Now());  // the tenants file was reloaded
  }
  return bucket;
}

grpc::ServerUnaryReactor* HotfireService::CreateSession(grpc::CallbackServerContext* context,
                                                       const v1::CreateSessionRequest* request,
                                                       v1::CreateSessionResponse* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kWriter, "CreateSession");
  if (!call.ok()) return Finish(context, call.status());
  if (absl::Status routed = CheckRoutingKey(context, request->run_id(), "this CreateSession request",
                                            /*routing_key_required=*/true);
      !routed.ok()) {
    return Finish(context, routed);
  }
  // The build blocks (the engine, the journal's first record): off the reaction, answered from
  // the create thread when it is done. The request and response stay valid until Finish.
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  auto work = [this, context, reactor, request, response, call = *std::move(call)] {
    const absl::Status status = BuildSession(call, *request, response);
    reactor->Finish(ToGrpc(context, status));
  };
  if (!create_work_->Post(std::move(work))) {
    reactor->Finish(ToGrpc(context, absl::ResourceExhaustedError(absl::StrCat(
                                        "CreateSession: ", create_work_->max_queued(),
                                        " creates are already waiting to be built (the server's limit); retry "
                                        "with backoff"))));
  }
  return reactor;
}

absl::Status HotfireService::BuildSession(const CallInfo& call, const v1::CreateSessionRequest& request,
                                          v1::CreateSessionResponse* response) {
  const server::Principal& who = call.principal;
  // Draining, run ids, and every quota: the registry's (admission.h).
  server::TenantAllowance allowance;
  allowance.max_open_sessions = who.quotas.max_open_sessions;
  allowance.max_detectors_per_session = who.quotas.max_detectors_per_session;
  allowance.max_samples_per_second = who.quotas.max_samples_per_second;
  absl::StatusOr<server::SessionRegistry::CreateResult> result =
      registry_->Create(who.tenant, allowance, request, absl::Now());
  if (!result.ok()) {
    log_->Warning("session_create_refused", {{"request_id", call.request_id},
                                             {"tenant", who.tenant},
                                             {"run_id", request.run_id()},
                                             {"code", absl::StatusCodeToString(result.status().code())},
                                             {"reason", std::string(result.status().message())}});
    return result.status();
  }
  *response->mutable_session() = result->session->Snapshot();
  response->set_created(result->created);
  log_->Info(result->created ? "session_created" : "session_create_repeated",
             {{"request_id", call.request_id},
              {"tenant", who.tenant},
              {"token", who.label},
              {"session", result->session->session_id()},
              {"run_id", request.run_id()},
              {"detectors", result->session->detector_count()},
              {"config_sha256", response->session().config_sha256()}});
  return absl::OkStatus();
}

grpc::ServerUnaryReactor* HotfireService::GetSession(grpc::CallbackServerContext* context,
                                                    const v1::GetSessionRequest* request, v1::Session* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kViewer, "GetSession");
  if (!call.ok()) return Finish(context, call.status());
  absl::StatusOr<std::shared_ptr<server::Session>> session = FindForCall(context, *call, request->session_id());
  if (!session.ok()) {
    if (options_.archive != nullptr && MayBeArchived(session.status())) {
      return GetFromArchive(context, *call, request->session_id(), session.status(), response, nullptr);
    }
    return Finish(context, session.status());
  }
  *response = (*session)->Snapshot();
  return Finish(context, absl::OkStatus());
}

grpc::ServerUnaryReactor* HotfireService::GetFromArchive(grpc::CallbackServerContext* context, const CallInfo& call,
                                                        const std::string& session_id, absl::Status not_held,
                                                        v1::Session* session, v1::RunExport* bundle) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  auto work = [this, context, reactor, tenant = call.principal.tenant, session_id, not_held = std::move(not_held),
               session, bundle] {
    const absl::Status status = [&]() -> absl::Status {
      absl::StatusOr<v1::RunExport> stored = options_.archive->Get(tenant, session_id);
      if (absl::IsNotFound(stored.status())) return not_held;  // neither here nor there
      if (!stored.ok()) return stored.status();
      const v1::Session& s = stored->summary().session();
      if (absl::Status routed = CheckRoutingKey(context, s.run_id(), absl::StrCat("session ", session_id), false);
          !routed.ok()) {
        return routed;
      }
      if (session != nullptr) {
        *session = s;
        session->set_archived(true);
      }
      if (bundle != nullptr) *bundle = *std::move(stored);  // as stored, byte for byte
      return absl::OkStatus();
    }();
    reactor->Finish(ToGrpc(context, status));
  };
  if (!archive_work_->Post(std::move(work))) reactor->Finish(ToGrpc(context, ArchiveBusy()));
  return reactor;
}

grpc::ServerUnaryReactor* HotfireService::ListArchive(grpc::CallbackServerContext* context, const CallInfo& call,
                                                     const v1::ListSessionsRequest& request,
                                                     v1::ListSessionsResponse* response) {
  if (options_.archive == nullptr) {
    return Finish(context, absl::FailedPreconditionError(
                               "archived: this server keeps no run archive (hotfired runs without --data_dir)"));
  }
  absl::StatusOr<int32_t> page_size = registry_->PageSize(request.page_size());
  if (!page_size.ok()) return Finish(context, page_size.status());
  absl::StatusOr<server::SessionFilter> filter =
      server::SessionFilter::FromRequest(request, registry_->limits().max_string_length);
  if (!filter.ok()) return Finish(context, filter.status());
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  auto work = [this, context, reactor, tenant = call.principal.tenant, filter = *std::move(filter),
               page_size = *page_size, token = request.page_token(), response] {
    const archive::RunArchive::ListFilter by{filter.from, filter.to, filter.bench, filter.state};
    absl::StatusOr<archive::RunArchive::Page> page = options_.archive->List(tenant, by, page_size, token);
    if (page.ok()) {
      for (v1::Session& session : page->sessions) {
        session.set_archived(true);
        *response->add_sessions() = std::move(session);
      }
      response->set_next_page_token(std::move(page->next_page_token));
    }
    reactor->Finish(ToGrpc(context, page.status()));
  };
  if (!archive_work_->Post(std::move(work))) reactor->Finish(ToGrpc(context, ArchiveBusy()));
  return reactor;
}

grpc::ServerUnaryReactor* HotfireService::ListSessions(grpc::CallbackServerContext* context,
                                                      const v1::ListSessionsRequest* request,
                                                      v1::ListSessionsResponse* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kViewer, "ListSessions");
  if (!call.ok()) return Finish(context, call.status());
  if (request->archived()) return ListArchive(context, *call, *request, response);
  absl::StatusOr<v1::ListSessionsResponse> list = registry_->List(call->principal.tenant, *request);
  if (!list.ok()) return Finish(context, list.status());
  *response = *std::move(list);
  return Finish(context, absl::OkStatus());
}

grpc::ServerUnaryReactor* HotfireService::CloseSession(grpc::CallbackServerContext* context,
                                                      const v1::CloseSessionRequest* request,
                                                      v1::CloseSessionResponse* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kWriter, "CloseSession");
  if (!call.ok()) return Finish(context, call.status());
  if (request->reason().size() > static_cast<size_t>(registry_->limits().max_string_length)) {
    return Finish(context, absl::InvalidArgumentError(absl::StrCat("reason: ", request->reason().size(),
                                                                   " characters exceeds the limit of ",
                                                                   registry_->limits().max_string_length)));
  }
  if (absl::StatusOr<std::shared_ptr<server::Session>> found = FindForCall(context, *call, request->session_id());
      !found.ok()) {
    return Finish(context, found.status());
  }
  absl::StatusOr<v1::RunSummary> summary =
      registry_->Close(call->principal.tenant, request->session_id(), request->reason(), absl::Now());
  if (!summary.ok()) return Finish(context, summary.status());
  const v1::Session& s = summary->session();
  log_->Info("session_closed", {{"request_id", call->request_id},
                                {"tenant", s.tenant()},
                                {"session", s.session_id()},
                                {"run_id", s.run_id()},
                                {"reason", summary->close_reason()},
                                {"samples_processed", s.counts().samples_processed()},
                                {"samples_rejected", s.counts().samples_rejected()},
                                {"alarms_raised", s.counts().alarms_raised()}});
  *response->mutable_summary() = *std::move(summary);
  return Finish(context, absl::OkStatus());
}

grpc::ServerUnaryReactor* HotfireService::ExportSession(grpc::CallbackServerContext* context,
                                                       const v1::ExportSessionRequest* request,
                                                       v1::RunExport* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kViewer, "ExportSession");
  if (!call.ok()) return Finish(context, call.status());
  absl::StatusOr<std::shared_ptr<server::Session>> session = FindForCall(context, *call, request->session_id());
  if (!session.ok()) {
    if (options_.archive != nullptr && MayBeArchived(session.status())) {
      return GetFromArchive(context, *call, request->session_id(), session.status(), nullptr, response);
    }
    return Finish(context, session.status());
  }
  *response = (*session)->Export(options_.version);
  return Finish(context, absl::OkStatus());
}

grpc::ServerUnaryReactor* HotfireService::AcknowledgeAlarm(grpc::CallbackServerContext* context,
                                                          const v1::AcknowledgeAlarmRequest* request,
                                                          v1::AlarmEvent* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kOperator, "AcknowledgeAlarm");
  if (!call.ok()) return Finish(context, call.status());
  absl::StatusOr<std::shared_ptr<server::Session>> session = FindForCall(context, *call, request->session_id());
  if (!session.ok()) return Finish(context, session.status());
  server::Caller caller{call->principal.tenant, call->principal.label, call->request_id};
  absl::StatusOr<v1::AlarmEvent> event = (*session)->Acknowledge(request->acknowledge(), caller, absl::Now());
  if (!event.ok()) return Finish(context, event.status());
  log_->Info("alarm_acknowledged", {{"request_id", call->request_id},
                                    {"tenant", call->principal.tenant},
                                    {"session", request->session_id()},
                                    {"event_id", event->episode_event_id()},
                                    {"by", event->acknowledged_by()},
                                    {"token", call->principal.label},
                                    {"via", "AcknowledgeAlarm"}});
  *response = *std::move(event);
  return Finish(context, absl::OkStatus());
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* HotfireService::StreamSamples(
    grpc::CallbackServerContext* context) {
  return new SampleStreamReactor(this, context);
}

grpc::ServerWriteReactor<v1::WatchResponse>* HotfireService::WatchSession(grpc::CallbackServerContext* context,
                                                                         const v1::WatchRequest* request) {
  return new WatchReactor(this, context, *request);
}

grpc::ServerUnaryReactor* HotfireService::GetServerInfo(grpc::CallbackServerContext* context,
                                                       const v1::GetServerInfoRequest* /*request*/,
                                                       v1::ServerInfo* response) {
  absl::StatusOr<CallInfo> call = Authorize(context, server::Role::kViewer, "GetServerInfo");
  if (!call.ok()) return Finish(context, call.status());
  const server::SessionLimits& l = registry_->limits();
  const server::RegistryOptions& r = registry_->options();
  const server::Quotas& q = call->principal.quotas;
  response->set_version(options_.version);
  response->set_api_version(std::string(kApiVersion));
  response->set_tenant(call->principal.tenant);
  response->set_role(std::string(server::RoleName(call->principal.role)));
  response->set_draining(draining());
  response->set_instance(r.instance_name);
  *response->mutable_start_time() = server::TimestampFromTime(start_time_);
  v1::Limits& limits = *response->mutable_limits();
  limits.set_max_message_bytes(options_.max_message_bytes);
  limits.set_max_batch_samples(l.max_batch_samples);
  limits.set_max_channels(l.max_channels);
  limits.set_max_detectors(std::min(l.max_detectors, q.max_detectors_per_session));
  limits.set_max_theta_samples(l.max_theta_samples);
  limits.set_max_string_length(l.max_string_length);
  limits.set_max_description_length(l.max_description_length);
  limits.set_max_page_size(r.max_page_size);
  limits.set_max_watchers_per_session(l.max_watchers_per_session);
  limits.set_replay_buffer_samples(l.replay_buffer_samples);
  limits.set_idle_timeout_s(absl::ToDoubleSeconds(r.idle_timeout));
  limits.set_max_watch_points_per_second(l.max_watch_points_per_second);
  limits.set_max_open_sessions(q.max_open_sessions);
  limits.set_max_samples_per_second(q.max_samples_per_second);
  limits.set_max_events_per_session(l.max_events_per_session);
  limits.set_closed_session_retention_s(absl::ToDoubleSeconds(r.closed_retention));
  return Finish(context, absl::OkStatus());
}

void HotfireService::StartDraining(absl::Time deadline) {
  draining_.store(true);
  registry_->StartDraining(deadline);
  log_->Info("draining", {{"deadline", absl::FormatTime(absl::RFC3339_sec, deadline, absl::UTCTimeZone())},
                          {"open_sessions", registry_->open_sessions()},
                          {"open_streams", open_streams()}});
}

}  // namespace hotfire::service
