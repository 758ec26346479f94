// SessionRegistry: every session of the server, by tenant. Creates them idempotently on run_id,
// finds them for their own tenant only, pages lists, closes, expires idle ones and forgets closed
// ones after their retention. No gRPC here.
//
// Admission (admission.h) is decided here, under the registry's lock, for every quota on what is
// open at once (sessions per tenant and in total, declared samples per second, detectors per
// session, watchers in total). A create is three steps: (1) under the lock, the quotas admit it
// and a reservation holds its place; (2) without the lock, the session is built (RunMonitor::Create
// can take seconds for tuned detectors) and its journal opened; (3) under the lock again, the
// session is inserted, or the reservation released if building failed. A reservation counts
// against the quotas as an open session does, so concurrent creates cannot overrun a quota, and
// no Find, List or other create waits for a build.
//
// Thread-safe (one mutex for the maps; sessions have their own). Lock order: registry, then
// session; a session is never locked while calling back into the registry.
#ifndef HOTFIRE_SERVER_SESSION_REGISTRY_H_
#define HOTFIRE_SERVER_SESSION_REGISTRY_H_

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/server/admission.h"
#include "hotfire/server/session.h"
#include "hotfire/server/session_journal.h"
#include "hotfire/server/session_limits.h"
#include "hotfire/server/session_observer.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

struct RegistryOptions {
  absl::Duration idle_timeout = absl::Minutes(30);      // open session with no activity: EXPIRED
  absl::Duration closed_retention = absl::Hours(24);    // summaries of closed sessions kept
  int32_t max_sessions_total = 10'000;                  // open sessions, all tenants
  int32_t max_watchers_total = 1'000;                   // watchers, all sessions
  int32_t max_page_size = 500;
  int32_t default_page_size = 50;
  // Monitoring: every new session gets an observer from here (null: none). Not owned; outlives
  // the registry.
  SessionObserverFactory* observers = nullptr;
  // This instance, for scaling past one machine (docs/scaling.md). instance_name is reported in
  // every Session (clients route later calls by it). boot_id tells this life of the instance
  // from others: every session id carries it, so that an id issued elsewhere or before a
  // restart is answered "session lost" rather than NOT_FOUND. 0: chosen at random at
  // construction (what hotfired does).
  std::string instance_name;
  uint32_t boot_id = 0;
  // Durability (hotfired --data_dir): every new session's journal comes from here, and a
  // forgotten session's journal is dropped (null: sessions live in memory only). Not owned;
  // outlives the registry.
  SessionStore* store = nullptr;
  // With a run archive (docs/archive.md): a closed session is forgotten, and its journal
  // dropped, only once the archive holds it, so a run is always in one place or the other.
  bool forget_only_archived = false;
  // Builds a new session (null: Session::Create). A seam for tests, which hold a build to show
  // that nothing else waits for it; called without the registry's lock.
  using SessionFactory = std::function<absl::StatusOr<std::unique_ptr<Session>>(
      std::string session_id, std::string tenant, const v1::CreateSessionRequest& request,
      const SessionLimits& limits, absl::Time now)>;
  SessionFactory session_factory;
};

class SessionRegistry {
 public:
  SessionRegistry(RegistryOptions options, SessionLimits limits);

  struct CreateResult {
    std::shared_ptr<Session> session;
    bool created = false;
  };
  // The request is validated first (create_request_validation.h: INVALID_ARGUMENT, or
  // RESOURCE_EXHAUSTED for its shape), without the lock. Same tenant + run_id + same request: the
  // existing session (created = false), also when it is closed; while another create of that run
  // is being built, this one waits for its outcome and answers as if it came after it. Different
  // request: ALREADY_EXISTS naming the run_id. While draining: UNAVAILABLE. Then admission
  // (admission.h): RESOURCE_EXHAUSTED naming the quota and its value. Then the engine's errors
  // (RunMonitor::Create) and the journal's (--data_dir).
  absl::StatusOr<CreateResult> Create(const std::string& tenant, const TenantAllowance& allowance,
                                      const v1::CreateSessionRequest& request, absl::Time now);

  // A session rebuilt from its journal at start (Session::Recover), kept under its own id with
  // its journal already set, as if created now (newest in lists: adopt in creation order).
  // ALREADY_EXISTS if its id or its tenant's run_id is already held.
  absl::Status Adopt(std::shared_ptr<Session> session);

  // The session if it exists and belongs to `tenant`. Otherwise: for a well-formed id carrying
  // another boot id than this registry's, ABORTED with the session-lost reason
  // (status_reason.h), naming both; else NOT_FOUND ("session <id> not found"), the same message
  // whether it does not exist or is another tenant's.
  absl::StatusOr<std::shared_ptr<Session>> Find(const std::string& tenant, const std::string& session_id) const;

  // Newest first, those passing the request's filter (SessionFilter; open ones only unless
  // include_closed). page_token is opaque (encodes the position); a bad one: INVALID_ARGUMENT.
  // page_size 0: default; above the maximum: the maximum (PageSize). `archived` is
  // not the registry's: the service answers it from the run archive.
  absl::StatusOr<v1::ListSessionsResponse> List(const std::string& tenant, const v1::ListSessionsRequest& request) const;
  // A ListSessions page_size as the registry (and the run archive's listing) applies it: 0 is
  // default_page_size; above max_page_size is max_page_size (clamped, as AIP-158 asks: the client
  // follows next_page_token either way); negative is INVALID_ARGUMENT.
  absl::StatusOr<int32_t> PageSize(int32_t requested) const;

  absl::StatusOr<v1::RunSummary> Close(const std::string& tenant, const std::string& session_id,
                                       const std::string& reason, absl::Time now);

  // Housekeeping, called periodically: expires sessions idle longer than idle_timeout (state
  // EXPIRED, summary kept) and forgets closed ones older than closed_retention (with
  // forget_only_archived, only those the run archive holds: Session::archived). Returns the
  // sessions it expired (for the log and metrics).
  std::vector<std::shared_ptr<Session>> Sweep(absl::Time now);

  // Draining: Create refused with UNAVAILABLE; every open session is notified. Only the first
  // call notifies: draining again changes nothing.
  void StartDraining(absl::Time deadline);
  bool draining() const;
  // Closes every open session with state ABANDONED (at the end of a shutdown). Returns them.
  std::vector<std::shared_ptr<Session>> AbandonAll(absl::Time now);

  int32_t open_sessions() const;
  int32_t open_sessions(const std::string& tenant) const;
  // Creates admitted and being built now, and creates waiting for a build of their run.
  int32_t creates_building() const;
  int32_t creates_waiting() const;

  // Watchers over all sessions (RegistryOptions::max_watchers_total): RESOURCE_EXHAUSTED at the
  // limit (admission.h), else the watcher counts until ReleaseWatcher. Call before
  // Session::AddWatcher, and release if that refuses.
  absl::Status AdmitWatcher();
  void ReleaseWatcher();
  int32_t watchers() const;
  // Every session, open or kept (for metrics).
  void ForEach(const std::function<void(const std::shared_ptr<Session>&)>& fn) const;

  const SessionLimits& limits() const { return limits_; }
  uint32_t boot_id() const { return boot_id_; }
  // Session ids are "s-<boot id, 8 hex digits>-<16 random hex digits>". The boot id of `id`, or
  // nullopt when `id` does not have that form.
  static std::optional<uint32_t> BootIdOf(std::string_view session_id);
  const RegistryOptions& options() const { return options_; }

 private:
  void AddLocked(std::shared_ptr<Session> session) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // What the open sessions hold, for admission.
  Admission::OpenLoad OpenLoadLocked(const std::string& tenant) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::string NewSessionIdLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Step 2 of Create, without the lock: the session, its journal opened.
  absl::StatusOr<std::shared_ptr<Session>> Build(const std::string& id, const std::string& tenant,
                                                 const TenantAllowance& allowance,
                                                 const v1::CreateSessionRequest& request, absl::Time now) const;
  const RegistryOptions options_;
  const SessionLimits limits_;
  const uint32_t boot_id_;
  mutable absl::Mutex mu_;
  // ... maps chosen by the implementation (by session id; by tenant and run id; creation order)
  absl::flat_hash_map<std::string, std::shared_ptr<Session>> by_id_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, std::string> by_tenant_run_ ABSL_GUARDED_BY(mu_);  // tenant+'\0'+run_id
  std::vector<std::shared_ptr<Session>> order_ ABSL_GUARDED_BY(mu_);  // creation order
  // Session id -> creation number (from 1, never reused): the position page tokens encode.
  absl::flat_hash_map<std::string, uint64_t> creation_ ABSL_GUARDED_BY(mu_);
  Admission admission_ ABSL_GUARDED_BY(mu_);
  // Creates being built: tenant+'\0'+run_id -> the session id reserved for it.
  absl::flat_hash_map<std::string, std::string> building_ ABSL_GUARDED_BY(mu_);
  int32_t waiting_ ABSL_GUARDED_BY(mu_) = 0;
  absl::CondVar build_settled_;  // signalled whenever a build ends (inserted or released)
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t next_id_ ABSL_GUARDED_BY(mu_) = 1;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_REGISTRY_H_
