// Admission: the one place that decides whether a new session or a new watcher may start,
// against every quota that bounds what is open at once on this server.
//
// Sessions (Reserve), in this order, each RESOURCE_EXHAUSTED with a message naming the quota:
//   - detectors in the run <= the tenant's max_detectors_per_session
//       "detectors: 9 exceeds the limit of 8 (max_detectors_per_session of tenant 'acme')"
//   - the tenant's open sessions < its max_open_sessions
//       "open sessions: tenant 'acme' has 3 open, the limit is 3 (max_open_sessions)"
//   - the server's open sessions < max_sessions_total
//       "open sessions: the server has 5 open, the limit is 5 (max_sessions_total)"
//   - the tenant's declared samples per second (RunConfig.sample_rate_hz summed over its open
//     sessions) plus this run's <= its max_samples_per_second
//       "samples per second: tenant 'acme' has 2000 declared by its open sessions, this run
//        declares 1000, the limit is 2500 (max_samples_per_second)"
// A session being built holds a reservation from Reserve until Release (the registry releases
// it once the session is in its maps, where it counts as open, or once the build failed), and a
// reservation counts against every quota as an open session does: two creates that are both
// being built cannot both take the last place. The messages then say so ("has 1 open and 2 being
// created"). A declared rate that is not finite and > 0 is INVALID_ARGUMENT (it would poison the
// sums).
//
// Watchers (AdmitWatcher): at most max_watchers_total over all sessions, "watchers: the
// server's limit of 1000 is reached (max_watchers_total)". The per-session limit
// (max_watchers_per_session) is the session's own (watcher_set.h), checked under its lock with
// the insertion.
//
// Not here, and why: the shape of one request (channels, detectors <= max_detectors, windows <=
// max_theta_samples, arming commands, strings) is checked by create_request_validation.h; it
// depends on nothing else that is open, so it cannot race. What grows during one run (alarm
// events, controls, the replay ring: max_events_per_session, max_controls_per_session,
// replay_buffer_samples) is bounded by the session itself, under its own lock. The samples a
// stream actually sends per second are held to the tenant's rate by a token bucket
// (token_bucket.h) through backpressure, not refused.
//
// What is open is counted by the caller (the registry walks its sessions) and passed in as
// OpenLoad; Admission adds its own reservations. Thread-compatible: the registry calls it under
// its lock, which makes a decision and the insertion it allows one atomic step.
#ifndef HOTFIRE_SERVER_ADMISSION_H_
#define HOTFIRE_SERVER_ADMISSION_H_

#include <cstdint>
#include <limits>
#include <string>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire::server {

// What a tenant may have open now (its quotas from the tenants file, capped by the server's
// limits: tenants.h).
struct TenantAllowance {
  int32_t max_open_sessions = 100;
  int32_t max_detectors_per_session = 32;
  // The declared sample rates (RunConfig.sample_rate_hz) of the tenant's open sessions, this one
  // included, must not exceed this; samples per second.
  double max_samples_per_second = std::numeric_limits<double>::infinity();
};

class Admission {
 public:
  // Server-wide limits: open sessions over all tenants, watchers over all sessions.
  Admission(int32_t max_sessions_total, int32_t max_watchers_total);

  // One new session, as the tenant asks for it.
  struct Demand {
    std::string tenant;
    TenantAllowance allowance;
    int32_t detectors = 0;
    double samples_per_second = 0;  // the run's declared rate, Hz
  };
  // What the sessions already open (committed, not reservations) hold now.
  struct OpenLoad {
    int32_t total = 0;                     // open sessions, all tenants
    int32_t tenant = 0;                    // open sessions of the demand's tenant
    double tenant_samples_per_second = 0;  // their declared rates, summed
  };
  using Reservation = uint64_t;
  // Admits `demand` against every session quota above, counting `open` and the reservations
  // held; on success the new reservation (ids from 1, never reused) counts until Release.
  absl::StatusOr<Reservation> Reserve(const Demand& demand, const OpenLoad& open);
  // The reservation stops counting. Unknown or already released ids are ignored.
  void Release(Reservation reservation);
  int32_t reservations() const { return static_cast<int32_t>(reserved_.size()); }

  // One new watcher: RESOURCE_EXHAUSTED at max_watchers_total; else it counts until
  // ReleaseWatcher.
  absl::Status AdmitWatcher();
  void ReleaseWatcher();
  int32_t watchers() const { return watchers_; }

 private:
  struct Held {
    std::string tenant;
    double samples_per_second = 0;
  };
  // The reservations of `tenant`: how many, and their declared rates summed.
  void Reserved(const std::string& tenant, int32_t* count, double* samples_per_second) const;

  const int32_t max_sessions_total_;
  const int32_t max_watchers_total_;
  absl::flat_hash_map<Reservation, Held> reserved_;
  Reservation next_ = 1;
  int32_t watchers_ = 0;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_ADMISSION_H_
