// ClientLimits: how much of the dashboard's HTTP server one client address may hold, so that one
// browser, script or scanner cannot take the workers every other viewer needs.
//
// civetweb serves each connection on a worker thread of a fixed pool from accept to close (the
// dashboard turns keep-alive off, so one request per connection), and a live view (SSE) holds its
// worker for as long as it is watched. Two counts per client address, and one in all, bound that:
//   - connections: at most `max_connections_per_address` open at once from one address (page,
//     API and SSE requests alike, and connections that have sent nothing yet);
//   - live views: at most `max_sse_per_address` from one address and `max_sse` in all.
// The server sizes its pool above `max_sse` (dashboard_server.h), so page and API requests
// always find workers whatever the live views hold. Addresses are compared as text (what
// civetweb reports: "127.0.0.1", "::1"); a connection from a trusted proxy is not counted per
// address (the proxy bounds its clients itself) and its live views count under the address the
// proxy names (DashboardServer reads X-Real-IP).
//
// Refusals are counted (for the periodic log line) with the address that was refused last.
// Thread-safe: civetweb calls in from its worker threads.
#ifndef HOTFIRE_DASHBOARD_CLIENT_LIMITS_H_
#define HOTFIRE_DASHBOARD_CLIENT_LIMITS_H_

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace hotfire::dashboard {

struct ClientLimitOptions {
  int max_connections_per_address = 16;
  int max_sse_per_address = 8;
  int max_sse = 32;
};

// What a client address holds now, and the limits (for GET /api/me and the refusal messages).
struct ClientUsage {
  int connections = 0;
  int sse = 0;      // live views of this address
  int sse_all = 0;  // live views of every address
};

class ClientLimits {
 public:
  // Checks the limits: each >= 1, and max_connections_per_address > max_sse_per_address (an
  // address holding all its live views can still load the page).
  static absl::Status Validate(const ClientLimitOptions& options);
  explicit ClientLimits(ClientLimitOptions options);

  // A new connection from `address`: true (and counted) if the address holds fewer than
  // max_connections_per_address; false (not counted, a refusal recorded) otherwise.
  bool AdmitConnection(std::string_view address);
  // The end of a connection AdmitConnection admitted.
  void ReleaseConnection(std::string_view address);

  // A live view for `address`: OK (and counted), or RESOURCE_EXHAUSTED when the address already
  // holds max_sse_per_address, or UNAVAILABLE when the dashboard holds max_sse in all; the
  // message names the limit, its flag and what to do.
  absl::Status AcquireSse(std::string_view address);
  void ReleaseSse(std::string_view address);

  ClientUsage Usage(std::string_view address) const;
  const ClientLimitOptions& options() const { return options_; }

  // Refused connections and live views since the last call, and the address refused last; resets
  // the counts.
  struct Refusals {
    uint64_t connections = 0;
    uint64_t sse = 0;
    std::string last_address;
  };
  Refusals TakeRefusals();

 private:
  struct Held {
    int connections = 0;
    int sse = 0;
  };
  void EraseIfIdle(std::map<std::string, Held, std::less<>>::iterator it) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const ClientLimitOptions options_;
  mutable absl::Mutex mu_;
  std::map<std::string, Held, std::less<>> held_ ABSL_GUARDED_BY(mu_);  // only addresses holding something
  int sse_all_ ABSL_GUARDED_BY(mu_) = 0;
  Refusals refusals_ ABSL_GUARDED_BY(mu_);
};

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_CLIENT_LIMITS_H_
