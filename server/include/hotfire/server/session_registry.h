// SessionRegistry: every session of the server, by tenant. Creates them idempotently on run_id,
// finds them for their own tenant only, pages lists, closes, expires idle ones and forgets closed
// ones after their retention. No gRPC here.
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
};

// What a tenant may have open now (from its quotas, capped by the server's limits).
struct TenantAllowance {
  int32_t max_open_sessions = 100;
  int32_t max_detectors_per_session = 32;
  // The declared sample rates (RunConfig.sample_rate_hz) of the tenant's open sessions, this one
  // included, must not exceed this; samples per second.
  double max_samples_per_second = std::numeric_limits<double>::infinity();
};

class SessionRegistry {
 public:
  SessionRegistry(RegistryOptions options, SessionLimits limits);

  struct CreateResult {
    std::shared_ptr<Session> session;
    bool created = false;
  };
  // Same tenant + run_id + same request: the existing session (created = false), also when it is
  // closed. Different request: ALREADY_EXISTS naming the run_id. Past the tenant's or the
  // server's open-session limit, or the tenant's sample-rate allowance: RESOURCE_EXHAUSTED naming
  // the limit and its value. Every quota is checked here, under the registry's lock, so two
  // concurrent creates cannot both pass one. While
  // draining: UNAVAILABLE. Validation errors from Session::Create.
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

  // Draining: Create refused with UNAVAILABLE; every open session is notified.
  void StartDraining(absl::Time deadline);
  bool draining() const;
  // Closes every open session with state ABANDONED (at the end of a shutdown). Returns them.
  std::vector<std::shared_ptr<Session>> AbandonAll(absl::Time now);

  int32_t open_sessions() const;
  int32_t open_sessions(const std::string& tenant) const;
  // Every session, open or kept (for metrics).
  void ForEach(const std::function<void(const std::shared_ptr<Session>&)>& fn) const;

  const SessionLimits& limits() const { return limits_; }
  uint32_t boot_id() const { return boot_id_; }
  // Session ids are "s-<boot id, 8 hex digits>-<16 random hex digits>". The boot id of `id`, or
  // nullopt when `id` does not have that form.
  static std::optional<uint32_t> BootIdOf(std::string_view session_id);
  const RegistryOptions& options() const { return options_; }

 private:
  struct Entry;
  void AddLocked(std::shared_ptr<Session> session) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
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
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t next_id_ ABSL_GUARDED_BY(mu_) = 1;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_REGISTRY_H_
