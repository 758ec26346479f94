// Tenants: who may call hotfired, with which role, within which quotas; loaded from the tenants
// file (proto/hotfire/v1/tenants.proto, JSON) at start and on SIGHUP.
//
// Tokens are never held: only their SHA-256 (hotfire::auth::HashToken), compared in constant
// time; the `authorization` value they arrive in is read by hotfire::protocol::BearerToken. Thread-safe: Reload
// swaps an immutable table under a mutex; lookups take a shared reference to the current table.
#ifndef HOTFIRE_SERVER_TENANTS_H_
#define HOTFIRE_SERVER_TENANTS_H_

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "hotfire/v1/tenants.pb.h"

namespace hotfire::server {

enum class Role { kViewer = 1, kOperator = 2, kWriter = 3 };  // each may do what the lower ones do
std::string_view RoleName(Role role);                        // "viewer", "operator", "writer"

struct Quotas {  // resolved: the tenant's quotas capped by the server's limits
  int32_t max_open_sessions = 0;
  double max_samples_per_second = 0;
  double burst_s = 0;
  int32_t max_detectors_per_session = 0;
};

struct Principal {
  std::string tenant;
  Role role = Role::kViewer;
  std::string label;  // the token's label (never the token)
  Quotas quotas;
};

// The server's caps and defaults for quotas a tenant leaves unset.
struct QuotaDefaults {
  int32_t max_open_sessions = 100;
  double max_samples_per_second = 2'000'000;
  double burst_s = 1.0;
  int32_t max_detectors_per_session = 32;
};

// Parses and validates a tenants file's JSON: names unique and well-formed, every token hash 64
// lowercase hex digits and unique across tenants, roles set, quotas positive. Errors are
// INVALID_ARGUMENT naming the field ("tenants[1].tokens[0].sha256: ...").
absl::StatusOr<v1::TenantsFile> ParseTenantsJson(std::string_view json);

class TenantRegistry {
 public:
  explicit TenantRegistry(QuotaDefaults defaults);

  // Reads and validates the file; on success replaces the table, on error keeps the previous one
  // and returns the error (with the path).
  absl::Status Load(const std::string& path);
  absl::Status LoadFromProto(const v1::TenantsFile& file);

  // The principal whose token this is, or UNAUTHENTICATED ("unknown token"). Constant time in
  // the token's content.
  absl::StatusOr<Principal> Authenticate(std::string_view token) const;

  // The resolved quotas of a tenant (for limits in ServerInfo), or nullopt if unknown.
  std::optional<Quotas> TenantQuotas(const std::string& tenant) const;
  int tenant_count() const;

 private:
  struct Table;
  const QuotaDefaults defaults_;
  mutable absl::Mutex mu_;
  std::shared_ptr<const Table> table_ ABSL_GUARDED_BY(mu_);
};

// Whether a gRPC peer string ("ipv4:127.0.0.1:5000", "ipv6:[::1]:5000", "unix:...") is this
// machine: loopback addresses and unix sockets. Tokens over plaintext are accepted only then.
bool IsLoopbackPeer(std::string_view peer);

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_TENANTS_H_
