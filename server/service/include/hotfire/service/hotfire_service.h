// HotfireService: hotfire.v1.SessionService on gRPC's callback API.
//
// The gRPC boundary: authenticates every call (Bearer token, tenants.h; plaintext tokens only
// from loopback peers), checks the caller's role, turns absl::Status into gRPC codes (same
// numbers), logs session events (StructuredLog) and hands everything else to the registry and
// its sessions, which know nothing of gRPC.
//
// Streams: one reactor per StreamSamples or WatchSession call. Nothing blocks inside a reaction;
// each reactor has one write in flight and a bounded queue; a bench stream whose queue is full
// stops reading (gRPC flow control pushes back to the client); the tenant's sample-rate quota
// delays reads with a timer, never refuses samples.
//
// Thread-safe. Outlives the grpc::Server it is registered with (destroy the server first).
#ifndef HOTFIRE_SERVICE_HOTFIRE_SERVICE_H_
#define HOTFIRE_SERVICE_HOTFIRE_SERVICE_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "hotfire/archive/run_archive.h"
#include "hotfire/server/session_registry.h"
#include "hotfire/server/tenants.h"
#include "hotfire/server/token_bucket.h"
#include "hotfire/service/blocking_work.h"
#include "hotfire/service/delayed_calls.h"
#include "hotfire/service/structured_log.h"
#include "hotfire/v1/session_service.grpc.pb.h"

namespace hotfire::service {

struct ServiceOptions {
  std::string version = "0.0.0";  // build version, reported in ServerInfo and exports
  int32_t max_stream_queue = 64;  // messages queued to a bench stream before it stops reading
  int32_t max_watch_queue = 256;  // a watcher's queue bound (SessionLimits::watch_queue_drop)
  int64_t max_message_bytes = 4 << 20;
  bool allow_insecure_tokens_from_any_peer = false;  // tests behind a proxy only; never in production
  // Behind a proxy routing by run (docs/scaling.md): CreateSession and StreamSamples without the
  // x-hotfire-run-id metadata are refused (INVALID_ARGUMENT), since the proxy could not have
  // routed them to the session's instance. A key that does not match is refused either way.
  bool require_routing_key = false;
  // The run archive (hotfired --data_dir, docs/archive.md): GetSession and ExportSession fall
  // back to it for a run the registry no longer holds, and ListSessions lists it when asked
  // (archived). Null: no archive (ListSessions archived is FAILED_PRECONDITION). Not owned;
  // outlives the service. Its reads block, so they run on `archive_threads` threads of the
  // service's own, at most `archive_max_queued` waiting (more: RESOURCE_EXHAUSTED).
  archive::RunArchive* archive = nullptr;
  int archive_threads = 2;
  size_t archive_max_queued = 256;
  // Threads that step the slices of large batches after a stream's reaction stepped the first
  // (SampleStreamReactor); 0: one per core.
  int slice_threads = 0;
  // CreateSession builds the session's engine (RunMonitor::Create: up to ~2 s for several tuned
  // detectors under the sanitizers) and, with --data_dir, writes and syncs its first record: on
  // `create_threads` threads of the service's own, never in the gRPC reaction; at most
  // `create_max_queued` creates wait for one (more: RESOURCE_EXHAUSTED, retry with backoff).
  int create_threads = 2;
  size_t create_max_queued = 256;
  // StreamSamples' own RPC metrics (hotfired: grpc_server_started_total, grpc_server_handled_total
  // and grpc_server_handling_seconds; the metrics interceptor skips this method, see
  // grpc_metrics_interceptor.h): called by each stream's reactor when it starts, and when it is
  // done with the gRPC code it finished with and its lifetime in seconds. Empty: not counted.
  // Called on gRPC's threads; must be thread-safe and must not block.
  std::function<void()> stream_rpc_started;
  std::function<void(int code, double seconds)> stream_rpc_finished;
};

// The callback service, but StreamSamples raw (SampleStreamReactor parses its frames itself).
using SessionServiceBase = v1::SessionService::WithCallbackMethod_CreateSession<
    v1::SessionService::WithCallbackMethod_GetSession<v1::SessionService::WithCallbackMethod_ListSessions<
        v1::SessionService::WithCallbackMethod_CloseSession<v1::SessionService::WithCallbackMethod_ExportSession<
            v1::SessionService::WithCallbackMethod_AcknowledgeAlarm<
                v1::SessionService::WithRawCallbackMethod_StreamSamples<
                    v1::SessionService::WithCallbackMethod_WatchSession<
                        v1::SessionService::WithCallbackMethod_GetServerInfo<v1::SessionService::Service>>>>>>>>>;

class HotfireService final : public SessionServiceBase {
 public:
  static constexpr std::string_view kApiVersion = "hotfire.v1.0";

  HotfireService(ServiceOptions options, server::SessionRegistry* registry, server::TenantRegistry* tenants,
                 StructuredLog* log);
  ~HotfireService() override;

  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context, const v1::CreateSessionRequest* request,
                                          v1::CreateSessionResponse* response) override;
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* context, const v1::GetSessionRequest* request,
                                       v1::Session* response) override;
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* context, const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context, const v1::CloseSessionRequest* request,
                                         v1::CloseSessionResponse* response) override;
  grpc::ServerUnaryReactor* ExportSession(grpc::CallbackServerContext* context,
                                          const v1::ExportSessionRequest* request, v1::RunExport* response) override;
  grpc::ServerUnaryReactor* AcknowledgeAlarm(grpc::CallbackServerContext* context,
                                             const v1::AcknowledgeAlarmRequest* request,
                                             v1::AlarmEvent* response) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* StreamSamples(
      grpc::CallbackServerContext* context) override;
  grpc::ServerWriteReactor<v1::WatchResponse>* WatchSession(grpc::CallbackServerContext* context,
                                                            const v1::WatchRequest* request) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context,
                                          const v1::GetServerInfoRequest* request, v1::ServerInfo* response) override;

  // Draining (SIGTERM): no new sessions, every stream and watcher told; health is the caller's.
  void StartDraining(absl::Time deadline);
  bool draining() const { return draining_.load(); }
  // Streams and watchers currently open (for shutdown and tests).
  int open_streams() const { return open_streams_.load(); }
  int open_watchers() const { return registry_->watchers(); }

  // Internal to the reactors (sample_stream_reactor.cc, watch_reactor.cc).
  struct CallInfo {
    server::Principal principal;
    std::string request_id;
    std::string peer;
  };
  // Authenticates the call and checks its role; the status is the one to finish the call with.
  absl::StatusOr<CallInfo> Authorize(grpc::CallbackServerContext* context, server::Role needed,
                                     std::string_view method) const;
  std::shared_ptr<server::TokenBucket> TenantBucket(const server::Principal& principal);
  // The caller's tenant's session `session_id` (SessionRegistry::Find's statuses: NOT_FOUND, or
  // ABORTED session-lost), refused with INVALID_ARGUMENT when the call's x-hotfire-run-id
  // names another run, or is missing while `routing_key_required` and require_routing_key.
  absl::StatusOr<std::shared_ptr<server::Session>> FindForCall(const grpc::CallbackServerContext* context,
                                                               const CallInfo& call, const std::string& session_id,
                                                               bool routing_key_required = false) const;
  // x-hotfire-run-id against the run the call concerns (`what` names the call's subject).
  absl::Status CheckRoutingKey(const grpc::CallbackServerContext* context, std::string_view run_id,
                               std::string_view what, bool routing_key_required) const;
  server::SessionRegistry* registry() const { return registry_; }
  StructuredLog* log() const { return log_; }
  const ServiceOptions& options() const { return options_; }
  std::atomic<int>& open_streams_counter() { return open_streams_; }
  DelayedCalls& delayed_calls() { return delayed_calls_; }
  // Where the streams' batch slices run (one queued per stream at most).
  BlockingWork& slice_work() { return *slice_work_; }

 private:
  // The archive's answers, on archive_work_'s threads; each finishes `reactor`.
  // GetSession/ExportSession: `not_held` is the registry's answer, returned when the archive does
  // not hold the run either.
  grpc::ServerUnaryReactor* GetFromArchive(grpc::CallbackServerContext* context, const CallInfo& call,
                                           const std::string& session_id, absl::Status not_held,
                                           v1::Session* session, v1::RunExport* bundle);
  // CreateSession's work after the cheap checks, on create_work_'s threads: the registry's
  // create (the engine, the journal), the response and the log line.
  absl::Status BuildSession(const CallInfo& call, const v1::CreateSessionRequest& request,
                            v1::CreateSessionResponse* response);
  grpc::ServerUnaryReactor* ListArchive(grpc::CallbackServerContext* context, const CallInfo& call,
                                        const v1::ListSessionsRequest& request, v1::ListSessionsResponse* response);

  const ServiceOptions options_;
  server::SessionRegistry* const registry_;
  server::TenantRegistry* const tenants_;
  StructuredLog* const log_;
  const absl::Time start_time_;
  std::atomic<bool> draining_{false};
  std::atomic<int> open_streams_{0};
  DelayedCalls delayed_calls_;
  std::unique_ptr<BlockingWork> archive_work_;  // null without an archive
  std::unique_ptr<BlockingWork> slice_work_;
  std::unique_ptr<BlockingWork> create_work_;  // CreateSession's builds
  absl::Mutex buckets_mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<server::TokenBucket>> buckets_ ABSL_GUARDED_BY(buckets_mu_);
};

// absl::Status -> grpc::Status (the codes have the same numbers).
grpc::Status ToGrpc(const absl::Status& status);
// The same, and the status's reason (protocol/include/hotfire/protocol/status_reason.h), if any, added to the call's
// trailing metadata as `hotfire-reason`. Call before the call is finished.
grpc::Status ToGrpc(grpc::CallbackServerContext* context, const absl::Status& status);

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_HOTFIRE_SERVICE_H_
