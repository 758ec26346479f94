// BrowserSessions: who is logged in to the dashboard. A login maps a random session id (the
// HttpOnly, SameSite=Strict cookie; 128 bits from OpenSSL's RAND_bytes) to the hotfired token the
// person typed, held only in memory, so the token is never in a URL, a log or the page's script.
// hotfired checks the token on every call the dashboard makes for that browser: tenant isolation
// and roles stay hotfired's.
//
// Bounds: at most `max_sessions` logins (the oldest-used is evicted for a new one, so a flood of
// logins cannot lock people out for long, only log the idlest out); each expires after
// `idle_timeout` without use and after `max_lifetime` in any case. Times are passed in, so tests
// need no clock.
//
// Thread-safe.
#ifndef HOTFIRE_DASHBOARD_BROWSER_SESSIONS_H_
#define HOTFIRE_DASHBOARD_BROWSER_SESSIONS_H_

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace hotfire::dashboard {

struct BrowserSession {
  std::string id;      // the cookie's value: 32 lowercase hex digits
  std::string token;   // the hotfired bearer token; never logged
  std::string tenant;  // as hotfired's GetServerInfo named them at login
  std::string role;
  absl::Time created;
  absl::Time last_used;
};

class BrowserSessions {
 public:
  BrowserSessions(size_t max_sessions, absl::Duration idle_timeout, absl::Duration max_lifetime);

  // A new login. INTERNAL if the random generator fails.
  absl::StatusOr<BrowserSession> Create(std::string token, std::string tenant, std::string role, absl::Time now);
  // The live session with this id, touched (last_used = now); nullopt if unknown or expired
  // (an expired one is removed).
  std::optional<BrowserSession> Find(std::string_view id, absl::Time now);
  bool Remove(std::string_view id);
  // Whether the id is held (expired or not), without touching it.
  bool Contains(std::string_view id) const;
  // Drops every expired session; returns how many.
  size_t Sweep(absl::Time now);
  size_t size() const;

 private:
  bool ExpiredLocked(const BrowserSession& s, absl::Time now) const;

  const size_t max_sessions_;
  const absl::Duration idle_timeout_;
  const absl::Duration max_lifetime_;
  mutable absl::Mutex mu_;
  std::map<std::string, BrowserSession, std::less<>> sessions_ ABSL_GUARDED_BY(mu_);
};

// 16 random bytes as 32 hex digits (OpenSSL RAND_bytes); INTERNAL if it fails.
absl::StatusOr<std::string> RandomSessionId();

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_BROWSER_SESSIONS_H_
